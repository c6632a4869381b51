"""Incremental GPIS posterior (Eq. 3.7/3.8) against a direct batch solve; Region and RegularGrid."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tactile_envs.gpis import (
    GPISPosterior,
    Region,
    RegularGrid,
    SphereMean,
    SquaredExponentialKernel,
    fit_sphere,
)

KERNEL = SquaredExponentialKernel(1.0, 0.25, 0.05)


def batch_posterior(kernel, x, y, noise, query, prior=None):
    """Eq. (3.7)/(3.8) by np.linalg.solve on the full kernel matrix."""
    m_x = np.zeros(len(x)) if prior is None else prior(x)
    m_q = np.zeros(len(query)) if prior is None else prior(query)
    k = kernel(x) + np.diag(noise)
    kq = kernel(query, x)
    mean = m_q + kq @ np.linalg.solve(k, y - m_x)
    var = kernel.signal_var - np.einsum("ij,ji->i", kq, np.linalg.solve(k, kq.T))
    return mean, var


def sphere_points(rng, n, r=0.6, centre=(0.0, 0.0, 0.0)):
    d = rng.normal(size=(n, 3))
    return np.asarray(centre) + r * d / np.linalg.norm(d, axis=1)[:, None]


@pytest.fixture
def grid():
    return RegularGrid([-1, -1, -1], [1, 1, 1], (13, 11, 9))


def check_against_batch(post, atol=1e-8, prior=None):
    x, y = post.observations
    mean, var = batch_posterior(post.kernel, x, y, post.noise_variances, post.grid.points, prior)
    np.testing.assert_allclose(post.mean_grid().reshape(-1), mean, atol=atol, rtol=0)
    np.testing.assert_allclose(
        post.variance_grid().reshape(-1), np.maximum(var, 0), atol=atol, rtol=0
    )


def test_incremental_equals_batch_after_every_append_with_duplicates(grid):
    rng = np.random.default_rng(0)
    post = GPISPosterior(KERNEL, grid, prior_mean=0.0)
    pts = sphere_points(rng, 12)
    for i, p in enumerate(pts):
        post.add_surface_point(p)
        post.add_surface_point(p)  # exact duplicate
        post.add_surface_point(p + 1e-13 * rng.normal(size=3))  # near-duplicate
        if i % 3 == 0:
            post.add_exterior_points(p[None, :] * 1.4)
        check_against_batch(post)
    assert post.n_observations == 1 + 26 + 36 + 4
    assert np.all(post.jitter == 0.0)


def test_batched_append_and_per_point_noise_equal_batch(grid):
    rng = np.random.default_rng(1)
    post = GPISPosterior(KERNEL, grid, prior_mean=0.0, anchors=None)
    pts = sphere_points(rng, 20)
    post.add_observations(pts[:7], np.zeros(7), noise_var=np.linspace(0.01, 0.05, 7))
    post.add_observations(np.vstack([pts[7:], pts[:3]]), rng.normal(size=16), noise_var=0.02)
    check_against_batch(post)
    # A batch larger than one block append (32) is applied in chunks; still exact.
    many = rng.uniform(-1, 1, (75, 3))
    post.add_observations(many, rng.choice([-1.0, 0.0, 1.0], 75))
    assert post.n_observations == 98
    check_against_batch(post)


def test_tiny_noise_duplicates_need_jitter_but_do_not_fail(grid):
    kernel = SquaredExponentialKernel(1.0, 0.3, 1e-14)
    post = GPISPosterior(kernel, grid, prior_mean=0.0, anchors=None)
    p = np.array([0.1, 0.2, 0.3])
    for _ in range(5):
        post.add_surface_point(p)
    assert post.n_observations == 5
    assert np.all(np.isfinite(post.mean_grid())) and np.all(post.variance_grid() >= 0)
    assert post.jitter.max() > 0


def test_float32_storage_within_1e_4(grid):
    rng = np.random.default_rng(2)
    a = GPISPosterior(KERNEL, grid, prior_mean=0.0)
    b = GPISPosterior(KERNEL, grid, prior_mean=0.0, grid_dtype=np.float32)
    for p in sphere_points(rng, 40):
        a.add_surface_point(p)
        b.add_surface_point(p)
    assert np.abs(a.mean_grid() - b.mean_grid()).max() < 1e-4
    assert np.abs(a.variance_grid() - b.variance_grid()).max() < 1e-4


def test_predict_and_mean_variance_match_batch(grid):
    rng = np.random.default_rng(3)
    post = GPISPosterior(KERNEL, grid, prior_mean=0.0)
    post.add_surface_points(sphere_points(rng, 25))
    q = rng.uniform(-1.2, 1.2, (500, 3))
    x, y = post.observations
    mean, var = batch_posterior(KERNEL, x, y, post.noise_variances, q)
    m2, v2 = post.predict(q, chunk_size=77)
    np.testing.assert_allclose(m2, mean, atol=1e-10)
    np.testing.assert_allclose(v2, var, atol=1e-10)
    _, vg = batch_posterior(KERNEL, x, y, post.noise_variances, grid.points)
    assert post.mean_variance() == pytest.approx(vg.mean(), abs=1e-10)


def test_prior_mean_sphere_equals_batch_with_mean_and_refits(grid):
    rng = np.random.default_rng(4)
    post = GPISPosterior(KERNEL, grid)  # default: auto-fitted sphere prior
    pts = sphere_points(rng, 15, r=0.5, centre=(0.1, 0.0, -0.1))
    for i, p in enumerate(pts):
        post.add_surface_point(p)
        if i % 4 == 3:  # refits happen at these flushes, fused with the append pass
            check_against_batch(post, prior=post.prior_mean)
    assert isinstance(post.prior_mean, SphereMean)
    expected = fit_sphere(pts, radius_scale=0.8)
    np.testing.assert_allclose(post.prior_mean.centre, expected.centre, atol=0.01)
    np.testing.assert_allclose(post.prior_mean.centre, [0.1, 0.0, -0.1], atol=1e-9)
    assert post.prior_mean.radius == pytest.approx(0.4, abs=0.01)
    check_against_batch(post, prior=post.prior_mean)


def test_gradient_matches_finite_differences(grid):
    rng = np.random.default_rng(5)
    post = GPISPosterior(KERNEL, grid)
    post.add_surface_points(sphere_points(rng, 20))
    q = rng.uniform(-0.8, 0.8, (10, 3))
    g = post.predict_gradient(q)
    eps = 1e-6
    for j in range(3):
        e = np.zeros(3)
        e[j] = eps
        fd = (post.predict(q + e, return_var=False) - post.predict(q - e, return_var=False)) / (
            2 * eps
        )
        np.testing.assert_allclose(g[:, j], fd, atol=1e-6)


def test_copy_is_independent_and_pickle_roundtrips(grid):
    rng = np.random.default_rng(6)
    post = GPISPosterior(KERNEL, grid)
    post.add_surface_points(sphere_points(rng, 13))
    before = post.mean_grid()
    c = post.copy()
    np.testing.assert_array_equal(c.mean_grid(), before)
    extra = sphere_points(rng, 5)
    for p in extra:
        c.add_surface_point(p)
    np.testing.assert_array_equal(post.mean_grid(), before)  # original untouched
    for p in extra:
        post.add_surface_point(p)  # the same appends on the original give the same state
    np.testing.assert_allclose(post.mean_grid(), c.mean_grid(), atol=1e-12)
    check_against_batch(c, prior=c.prior_mean)
    check_against_batch(post, prior=post.prior_mean)
    q = rng.uniform(-1, 1, (50, 3))
    for other in (pickle.loads(pickle.dumps(post)), copy.deepcopy(post)):
        np.testing.assert_array_equal(other.mean_grid(), post.mean_grid())
        np.testing.assert_array_equal(other.variance_grid(), post.variance_grid())
        for a, b in zip(other.predict(q), post.predict(q)):
            np.testing.assert_array_equal(a, b)
        other.add_surface_point([0.0, 0.1, 0.2])
        post2 = post.copy()
        post2.add_surface_point([0.0, 0.1, 0.2])
        np.testing.assert_allclose(other.mean_grid(), post2.mean_grid(), atol=1e-12)


def test_grid_free_posterior_predicts_like_grid_one(grid):
    rng = np.random.default_rng(7)
    a = GPISPosterior(KERNEL, grid, prior_mean=0.0, anchors=None)
    b = GPISPosterior(KERNEL, None, prior_mean=0.0, anchors=None)
    pts = sphere_points(rng, 10)
    a.add_surface_points(pts)
    b.add_surface_points(pts)
    np.testing.assert_allclose(b.predict(grid.points)[0], a.mean_grid().reshape(-1), atol=1e-12)
    with pytest.raises(ValueError, match="grid=None"):
        b.mean_grid()


@pytest.mark.parametrize(
    ("call", "exc", "match"),
    [
        (lambda p: p.add_surface_point([0.0, np.nan, 0.0]), ValueError, "nan"),
        (lambda p: p.add_surface_point([0.0, 0.0]), ValueError, r"shape"),
        (lambda p: p.add_observation([0.0, 0.0, 0.0], float("inf")), ValueError, "finite"),
        (lambda p: p.add_surface_point([0, 0, 0], noise_var=-1.0), ValueError, "noise_var"),
        (lambda p: p.add_interior_point([0, 0, 0], value=0.5), ValueError, "interior value"),
        (lambda p: p.add_exterior_point([0, 0, 0], value=-1), ValueError, "exterior value"),
        (lambda p: p.predict(np.zeros((3, 2))), ValueError, r"shape"),
    ],
)
def test_bad_observations_raise_clear_errors(grid, call, exc, match):
    post = GPISPosterior(KERNEL, grid)
    with pytest.raises(exc, match=match):
        call(post)


def test_bad_constructor_arguments(grid):
    with pytest.raises(ValueError, match="grid_dtype"):
        GPISPosterior(KERNEL, grid, grid_dtype=np.int32)
    with pytest.raises(ValueError, match="prior_mean"):
        GPISPosterior(KERNEL, grid, prior_mean="cube")
    with pytest.raises(TypeError, match="kernel"):
        GPISPosterior("se", grid)
    with pytest.raises(ValueError, match="resolution"):
        RegularGrid([-1, -1, -1], [1, 1, 1], 1)
    with pytest.raises(TypeError, match="resolution"):
        RegularGrid([-1, -1, -1], [1, 1, 1], 2.5)
    with pytest.raises(ValueError, match="hi > lo"):
        Region([0, 0, 0], [1, 0, 1])


def test_region_normalises_isotropically():
    region = Region([0.2, -0.1, 0.0], [0.6, 0.1, 0.1])  # longest side 0.4 m
    assert region.scale == pytest.approx(5.0)
    np.testing.assert_allclose(region.normalised_lo, [-1.0, -0.5, -0.25])
    np.testing.assert_allclose(region.normalised_hi, [1.0, 0.5, 0.25])
    x = np.array([[0.3, 0.05, 0.02], [0.6, 0.1, 0.1]])
    np.testing.assert_allclose(region.to_world(region.to_normalised(x)), x, atol=1e-15)
    assert region.length_to_world(1.0) == pytest.approx(0.2)
    grid = region.grid(5)
    assert grid.shape == (5, 5, 5)
    np.testing.assert_allclose(grid.points[0], [-1.0, -0.5, -0.25])
    field = np.arange(grid.size).reshape(grid.shape)
    # C order: points[i] is the point of field.reshape(-1)[i].
    i, j, k = 2, 3, 4
    np.testing.assert_allclose(
        grid.points[field[i, j, k]], [g[v] for g, v in zip(grid.axes, (i, j, k))]
    )
    assert len(grid.boundary_points(3)) == 26
    assert len(grid.boundary_points(2)) == 8


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-1, 1, allow_nan=False),
            st.floats(-1, 1, allow_nan=False),
            st.floats(-1, 1, allow_nan=False),
            st.sampled_from([-1.0, 0.0, 0.0, 1.0]),
        ),
        min_size=1,
        max_size=30,
    ),
    st.sampled_from([1e-6, 0.01, 0.05]),
)
def test_random_touch_sequences_stay_valid(obs, noise_var):
    grid = RegularGrid([-1, -1, -1], [1, 1, 1], 7)
    post = GPISPosterior(SquaredExponentialKernel(1.0, 0.25, noise_var), grid)
    for x, y, z, v in obs:
        post.add_observation([x, y, z], v)
    mean, var = post.mean_grid(), post.variance_grid()
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(var))
    assert np.all(var >= 0) and np.all(var <= 1.0 + 1e-12)
    assert np.all(np.isfinite(np.diag(post.cholesky_factor)))
    assert np.all(np.diag(post.cholesky_factor) > 0)
    m, v = post.predict(np.array([[0.0, 0.0, 0.0], [0.5, -0.5, 0.9]]))
    assert np.all(np.isfinite(m)) and np.all(v >= 0)


# ---------------------------------------------------------------- transactional updates
def _state(post: GPISPosterior) -> dict:
    """Everything observable about a posterior (flushes it)."""
    x, y = post.observations
    return {
        "x": x,
        "y": y,
        "noise": post.noise_variances,
        "jitter": post.jitter,
        "chol": post.cholesky_factor,
        "mean": post.mean_grid(),
        "var": post.variance_grid(),
        "w": post._w[: post._n].copy(),
        "pred": np.asarray(post.predict(np.array([[0.1, -0.2, 0.3]]), return_var=False)),
        "prior": repr(post.prior_mean),
        "n": post.n_observations,
    }


def _assert_same_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], np.ndarray):
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        else:
            assert a[key] == b[key], key


def test_identical_touches_with_the_sphere_prior_keep_every_observation() -> None:
    """Four touches at one point do not determine a sphere: the zero mean stays, nothing is lost."""
    post = GPISPosterior(KERNEL, RegularGrid([-1, -1, -1], [1, 1, 1], 12))
    n_anchors = post.n_observations
    for _ in range(4):
        post.add_surface_point([0.2, 0.1, 0.0])
    mean = post.mean_grid()
    assert np.all(np.isfinite(mean))
    assert post.n_observations == n_anchors + 4
    assert len(post.contact_points) == 4
    assert not isinstance(post.prior_mean, SphereMean)
    # A fifth, distinct touch set later still fits the sphere once the points spread out.
    post.add_surface_points(sphere_points(np.random.default_rng(0), 6, r=0.5))
    post.mean_grid()
    assert isinstance(post.prior_mean, SphereMean)


def test_identical_touches_keep_the_estimator_consistent() -> None:
    from tactile_envs.estimation import EstimatorConfig, ShapeEstimator

    est = ShapeEstimator(Region([-1, -1, -1], [1, 1, 1]), EstimatorConfig(resolution=10))
    n0 = est.posterior.n_observations
    for _ in range(4):
        est.add_touch(np.array([0.3, 0.0, 0.0]))
    est.mean_grid()
    est.mean_grid()
    assert est.n_touches == 4
    assert est.posterior.n_observations == n0 + 4
    assert len(est.posterior.contact_points) == 4


def test_a_bad_free_space_argument_adds_no_touch() -> None:
    from tactile_envs.estimation import EstimatorConfig, ShapeEstimator

    est = ShapeEstimator(Region([-1, -1, -1], [1, 1, 1]), EstimatorConfig(resolution=10))
    n0 = est.posterior.n_observations
    with pytest.raises(ValueError, match="free-space"):
        est.add_touch(np.array([0.3, 0.0, 0.0]), free_space=np.array([np.nan, 0.0, 0.0]))
    assert est.n_touches == 0
    assert est.posterior.n_observations == n0


@pytest.mark.parametrize("where", ["cholesky", "sphere_fit", "second_chunk"])
def test_a_failed_update_leaves_the_posterior_exactly_as_before(monkeypatch, where) -> None:
    import tactile_envs.gpis.posterior as posterior_module

    rng = np.random.default_rng(3)
    post = GPISPosterior(KERNEL, RegularGrid([-1, -1, -1], [1, 1, 1], 10))
    post.add_surface_points(sphere_points(rng, 8, r=0.5))
    before = _state(post)
    calls = {"n": 0}

    if where == "sphere_fit":

        def fail(*args, **kwargs):
            raise ValueError("forced sphere-fit failure")

        monkeypatch.setattr(posterior_module, "fit_sphere", fail)
        new = sphere_points(rng, 3, r=0.4)
    else:
        real = posterior_module.robust_cholesky

        def fail(*args, **kwargs):
            calls["n"] += 1
            # "second_chunk": the first 32-point chunk commits, the second one fails.
            if where == "cholesky" or calls["n"] >= 2:
                raise np.linalg.LinAlgError("forced factorisation failure")
            return real(*args, **kwargs)

        monkeypatch.setattr(posterior_module, "robust_cholesky", fail)
        new = sphere_points(rng, 40 if where == "second_chunk" else 3, r=0.4)
    post.add_surface_points(new)
    post.add_exterior_points(np.array([[0.9, 0.9, 0.9]]))
    n_queued = post.n_observations
    with pytest.raises((ValueError, np.linalg.LinAlgError), match="forced"):
        post.mean_grid()
    # Still queued, the error repeats, and the applied state is untouched.
    assert post.n_observations == n_queued
    with pytest.raises((ValueError, np.linalg.LinAlgError), match="forced"):
        post.mean_grid()
    assert post.discard_pending() == len(new) + 1
    _assert_same_state(before, _state(post))
    # Without the fault the same observations apply as if nothing had happened.
    monkeypatch.undo()
    ref = GPISPosterior(KERNEL, RegularGrid([-1, -1, -1], [1, 1, 1], 10))
    ref.add_surface_points(before["x"][before["y"] == 0.0])
    ref.mean_grid()
    post.add_surface_points(new)
    ref.add_surface_points(new)
    np.testing.assert_allclose(post.mean_grid(), ref.mean_grid(), atol=1e-10)


def test_set_prior_mean_failure_changes_nothing(monkeypatch) -> None:
    post = GPISPosterior(KERNEL, RegularGrid([-1, -1, -1], [1, 1, 1], 10), prior_mean=0.0)
    post.add_surface_points(sphere_points(np.random.default_rng(1), 6, r=0.5))
    before = _state(post)

    class Broken(SphereMean):
        def __call__(self, x):
            raise RuntimeError("broken prior")

    with pytest.raises(RuntimeError, match="broken prior"):
        post.set_prior_mean(Broken([0, 0, 0], 0.5))
    _assert_same_state(before, _state(post))
