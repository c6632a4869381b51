"""ShapeEstimator / ReferenceSurface: agreement with the GPIS functions they compose."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_envs.estimation import (
    EstimatorConfig,
    ReferenceSurface,
    ShapeEstimator,
    farthest_point_sampling,
)
from tactile_envs.gpis import (
    Region,
    mutual_information_gain,
    shape_metrics,
    surface_variation,
)


def _sphere_points(n: int, r: float, rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return r * v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def estimator() -> ShapeEstimator:
    rng = np.random.default_rng(0)
    region = Region([-0.1, -0.1, -0.1], [0.1, 0.1, 0.1])
    est = ShapeEstimator(region, EstimatorConfig(resolution=20))
    for p in _sphere_points(25, 0.06, rng):
        est.add_touch(p, free_space=p * 1.5)
    return est


def test_reference_surface_matches_shape_metrics(estimator: ShapeEstimator) -> None:
    rng = np.random.default_rng(1)
    ref_pts = _sphere_points(1500, 0.06, rng)
    ref = ReferenceSurface(ref_pts)
    fast = estimator.metrics(ref)
    slow = shape_metrics(ref_pts, estimator.surface_points)
    for key, value in slow.items():
        assert fast[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key


def test_sphere_from_25_touches_is_close(estimator: ShapeEstimator) -> None:
    err = np.abs(np.linalg.norm(estimator.surface_points, axis=1) - 0.06)
    assert np.median(err) < 0.001 and err.max() < 0.1 * 0.12  # 10% of the diameter


def test_candidate_features_agree_with_gpis_functions(estimator: ShapeEstimator) -> None:
    idx = estimator.candidate_indices(40)
    pts = estimator.surface_points[idx]
    feats = estimator.candidate_features(pts)
    u = estimator.region.to_normalised(pts)
    np.testing.assert_allclose(
        feats["mi_gain"], mutual_information_gain(estimator.posterior, u), rtol=1e-9
    )
    gamma = surface_variation(estimator.surface.vertices, 16, query_points=u)
    np.testing.assert_allclose(feats["surface_variation"], gamma, rtol=1e-12)
    _, var = estimator.posterior.predict(u)
    np.testing.assert_allclose(feats["variance"], np.maximum(var, 0), rtol=1e-12)


def test_copy_is_independent(estimator: ShapeEstimator) -> None:
    clone = estimator.copy()
    before = estimator.mean_grid().copy()
    clone.add_touch(np.array([0.0, 0.0, 0.09]))
    assert clone.n_touches == estimator.n_touches + 1
    np.testing.assert_array_equal(estimator.mean_grid(), before)
    assert not np.array_equal(clone.mean_grid(), before)


def test_alpha_is_eq_3_22(estimator: ShapeEstimator) -> None:
    nu = float(np.mean(estimator.variance_grid()))
    assert estimator.mean_variance() == pytest.approx(nu, rel=1e-6)
    assert estimator.alpha() == pytest.approx(np.log(np.sqrt(nu) + 1) / np.log(2), rel=1e-6)


def test_farthest_point_sampling_is_the_greedy_max_min() -> None:
    rng = np.random.default_rng(2)
    pts = rng.uniform(size=(300, 3))
    idx = farthest_point_sampling(pts, 20, start=5)
    assert idx[0] == 5 and len(set(idx.tolist())) == 20
    for i in range(1, 20):  # each pick maximises the distance to those before it
        d = np.min(np.linalg.norm(pts[:, None] - pts[idx[:i]][None], axis=2), axis=1)
        assert d[idx[i]] == pytest.approx(d.max())
    assert len(farthest_point_sampling(pts, 1000)) == 300


def test_bad_inputs_are_rejected() -> None:
    region = Region([0, 0, 0], [1, 1, 1])
    with pytest.raises(TypeError, match="Region"):
        ShapeEstimator((0, 1))  # type: ignore[arg-type]
    est = ShapeEstimator(region, EstimatorConfig(resolution=8))
    with pytest.raises(ValueError, match="finite 3-vector"):
        est.add_touch(np.array([np.nan, 0, 0]))
    with pytest.raises(ValueError, match="reference points"):
        ReferenceSurface(np.zeros((5, 2)))


def test_farthest_point_sampling_is_one_function_with_a_dtype() -> None:
    """The objects' reference points and the candidates use the same FPS (float32 or float64)."""
    from tactile_envs import sampling

    assert farthest_point_sampling is sampling.farthest_point_sampling
    pts = np.random.default_rng(4).normal(size=(500, 3))
    idx64 = farthest_point_sampling(pts, 40, start=3)
    idx32 = farthest_point_sampling(pts, 40, start=3, dtype=np.float32)
    assert idx64[0] == 3 and len(set(idx64.tolist())) == 40
    np.testing.assert_array_equal(idx64, idx32)  # well separated points: same picks
    # each pick is the point farthest from those chosen before it
    for i in range(1, 40):
        d = np.linalg.norm(pts[:, None] - pts[idx64[:i]][None], axis=2).min(axis=1)
        assert d[idx64[i]] == d.max()
    assert len(farthest_point_sampling(np.zeros((0, 3)), 5)) == 0
