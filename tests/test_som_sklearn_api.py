"""The SOM estimators and the flat baselines are scikit-learn estimators: get/set_params, clone."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import BaseEstimator, clone

from policies.som import (
    AutoGrowingSOM,
    BatchSOM,
    DensityGrowingSOM,
    KMeansCodebook,
    MultiStepSOM,
    NearestNeighbourGrasp,
    RandomCodebookGrasp,
    synthetic_grasp_dataset,
)

# (estimator, a hyperparameter to change, its new value, fitted attribute, what to fit on)
CASES = [
    (BatchSOM(3, max_iter=5), "n_neurons", 4, "weights_", "points"),
    (AutoGrowingSOM(0.1, 0.5, max_iter=5), "iota_high", 0.6, "weights_", "points"),
    (DensityGrowingSOM(5, sigma_h0=0.2), "removal_fraction", 0.5, "weights_", "points"),
    (MultiStepSOM(growing=False, max_iter=5), "representative", "medoid", "codebook_", "grasps"),
    (KMeansCodebook(4, random_state=0), "n_clusters", 5, "leaf_records_", "grasps"),
    (NearestNeighbourGrasp(), "task_names", ("delivery", "transportation"), "records_", "grasps"),
    (RandomCodebookGrasp(random_state=1), "random_state", 2, "pool_", "grasps"),
]


def _data(kind: str) -> object:
    rng = np.random.default_rng(0)
    if kind == "points":
        return rng.standard_normal((40, 2))
    return synthetic_grasp_dataset(rng, 4)


@pytest.mark.parametrize(("est", "name", "value", "fitted_attr", "kind"), CASES)
def test_clone_is_unfitted_with_equal_params_and_set_params_changes_one(
    est, name, value, fitted_attr, kind
):
    assert isinstance(est, BaseEstimator)
    est.fit(_data(kind))
    assert hasattr(est, fitted_attr)
    twin = clone(est)
    assert type(twin) is type(est) and not hasattr(twin, fitted_attr)
    p, q = est.get_params(), twin.get_params()
    assert p.keys() == q.keys()
    for key in p:
        assert repr(p[key]) == repr(q[key]), key
    assert twin.set_params(**{name: value}) is twin
    assert twin.get_params()[name] == value and getattr(twin, name) == value
    assert est.get_params()[name] != value  # the original is untouched
    with pytest.raises(ValueError, match="Invalid parameter"):
        twin.set_params(no_such_parameter=1)
