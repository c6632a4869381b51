"""Auto-growing (Table 4.2) and the density-based growing of Section 4.7.2."""

from __future__ import annotations

import numpy as np
import pytest

from policies.som import AutoGrowingSOM, DensityGrowingSOM
from policies.som.synthetic import concentric_circles, flower


@pytest.fixture(scope="module")
def circles():
    return concentric_circles(np.random.default_rng(0), n_circles=4, n_per_circle=60)


def test_growing_reaches_iota_high_and_converges(circles):
    som = AutoGrowingSOM(0.2, 0.3, max_iter=300).fit(circles)
    assert som.converged_
    assert som.max_distance_ <= 0.3 + 1e-12
    d = np.linalg.norm(circles - som.weights_[som.labels_], axis=1)
    assert d.max() == pytest.approx(som.max_distance_)
    # one insertion per iteration from one start neuron (the "one" reading)
    assert som.n_neurons_ == 1 + som.n_inserted_ - som.n_removed_
    assert som.n_iter_ == som.n_inserted_ + som.n_removed_ + 1
    np.testing.assert_array_equal(som.n_neurons_history_, np.arange(1, som.n_iter_ + 1))


def test_squared_metric_reading(circles):
    som = AutoGrowingSOM(0.2, 0.3, threshold_metric="squared", max_iter=300).fit(circles)
    assert som.converged_
    assert som.max_distance_**2 <= 0.3 + 1e-12
    # a looser test (sqrt(0.3) > 0.3) needs fewer neurons
    assert som.n_neurons_ < AutoGrowingSOM(0.2, 0.3).fit(circles).n_neurons_


@pytest.mark.parametrize("removal", ["redundant", "tight", "none"])
def test_removal_readings_keep_max_distance(removal):
    X = flower(np.random.default_rng(1), n=300, radius=1.0)
    som = AutoGrowingSOM(0.5, 0.25, removal=removal, max_iter=300).fit(X)
    if removal != "tight":
        assert som.converged_ and som.max_distance_ <= 0.25 + 1e-12
    else:
        # removing every tight neuron oscillates (remove, re-insert) and never settles: the
        # reason the default is the "redundant" reading
        assert not som.converged_ and som.n_removed_ > 100
    if removal == "none":
        assert som.n_removed_ == 0


def test_redundant_removal_fires_and_converges():
    # three tight blobs, 6 starting neurons: redundant ones are removed, growth then settles
    rng = np.random.default_rng(2)
    X = np.vstack([c + 0.02 * rng.standard_normal((30, 2)) for c in ((0, 0), (1, 0), (0, 1))])
    som = AutoGrowingSOM(0.1, 0.2, n_initial=6, max_iter=100).fit(X)
    assert som.converged_ and som.n_removed_ >= 1
    assert som.n_neurons_ == 3
    assert som.max_distance_ < 0.2


def test_proposed_beats_density_on_max_distance(circles):
    # Section 4.7.2: same number of iterations, the proposed rule has the smaller max distance
    prop = AutoGrowingSOM(0.2, 0.3, max_iter=30).fit(circles)
    dens = DensityGrowingSOM(30).fit(circles)
    assert prop.n_iter_ == dens.n_iter_ == 30
    assert prop.max_distance_ < 0.8 * dens.max_distance_


def test_density_rule_inserts_in_dense_regions(circles):
    dens = DensityGrowingSOM(40).fit(circles)
    r = np.linalg.norm(dens.weights_, axis=1)
    # inner circles have the same count on a shorter arc: higher density, more neurons per length
    inner = np.sum(r < 0.45 * 2.5) / (2 * np.pi * 0.45 * 3)  # circles 1-2, total length 2 pi r
    outer = np.sum(r >= 0.45 * 2.5) / (2 * np.pi * 0.45 * 7)  # circles 3-4
    assert inner > outer
    assert dens.n_removed_ >= 0 and dens.n_inserted_ == 40


def test_growing_deterministic_and_errors(circles):
    a = AutoGrowingSOM(0.2, 0.3, max_iter=20).fit(circles)
    b = AutoGrowingSOM(0.2, 0.3, max_iter=20).fit(circles)
    np.testing.assert_array_equal(a.weights_, b.weights_)
    with pytest.raises(ValueError, match="removal"):
        AutoGrowingSOM(removal="maybe").fit(circles)
    with pytest.raises(ValueError, match="iota_high"):
        AutoGrowingSOM(0.1, 0.0).fit(circles)
    with pytest.raises(ValueError, match="threshold_metric"):
        AutoGrowingSOM(threshold_metric="l1").fit(circles)
    with pytest.raises(ValueError, match="not fitted"):
        DensityGrowingSOM().predict(circles)
