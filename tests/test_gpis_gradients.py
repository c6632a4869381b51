"""GPIS with gradient (surface-normal) observations: closed forms, incremental vs batch."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from tactile_envs.gpis import (
    GPISPosterior,
    RegularGrid,
    SphereMean,
    SquaredExponentialKernel,
    mi_denominators,
    mutual_information_gain,
)

KERNEL = SquaredExponentialKernel(1.0, 0.3, 0.02)


@pytest.fixture
def grid():
    return RegularGrid([-1, -1, -1], [1, 1, 1], (11, 9, 7))


def sphere_points(rng, n, r=0.6):
    d = rng.normal(size=(n, 3))
    u = d / np.linalg.norm(d, axis=1)[:, None]
    return r * u, u


def fd_kernel_blocks(kernel, a, b, h=1e-5):
    """cov(f, f), cov(f, df/db), cov(df/da, f), cov(df/da, df/db) by central differences of k."""

    def k(p, q):
        return kernel(p[None, :], q[None, :])[0, 0]

    e = np.eye(3)
    kfg = np.array([(k(a, b + h * e[d]) - k(a, b - h * e[d])) / (2 * h) for d in range(3)])
    kgf = np.array([(k(a + h * e[c], b) - k(a - h * e[c], b)) / (2 * h) for c in range(3)])
    kgg = np.array(
        [
            [
                (
                    k(a + h * e[c], b + h * e[d])
                    - k(a + h * e[c], b - h * e[d])
                    - k(a - h * e[c], b + h * e[d])
                    + k(a - h * e[c], b - h * e[d])
                )
                / (4 * h * h)
                for d in range(3)
            ]
            for c in range(3)
        ]
    )
    return k(a, b), kfg, kgf, kgg


def test_joint_kernel_closed_forms_match_finite_differences():
    rng = np.random.default_rng(1)
    kinds = np.array([0, 1, 2, 3], dtype=np.int8)
    for _ in range(5):
        a, b = rng.uniform(-0.5, 0.5, (2, 3))
        kj = KERNEL.joint_cross(np.repeat(a[None], 4, 0), kinds, np.repeat(b[None], 4, 0), kinds)
        kff, kfg, kgf, kgg = fd_kernel_blocks(KERNEL, a, b)
        assert kj[0, 0] == pytest.approx(kff, abs=1e-12)
        np.testing.assert_allclose(kj[0, 1:], kfg, atol=1e-7)
        np.testing.assert_allclose(kj[1:, 0], kgf, atol=1e-7)
        np.testing.assert_allclose(kj[1:, 1:], kgg, atol=1e-4)
    # A gradient component's prior variance is sigma_0^2 / sigma_l^2; the matrix is symmetric.
    x = rng.uniform(-0.5, 0.5, (6, 3))
    kx = rng.integers(0, 4, 6).astype(np.int8)
    full = KERNEL.joint_cross(x, kx, x, kx)
    np.testing.assert_allclose(full, full.T, atol=1e-14)
    diag = np.where(kx > 0, KERNEL.signal_var / KERNEL.sigma_l**2, KERNEL.signal_var)
    np.testing.assert_allclose(np.diag(full), diag)
    # All-value rows are the plain kernel, bit for bit.
    z = np.zeros(6, dtype=np.int8)
    np.testing.assert_array_equal(KERNEL.joint_cross(x, z, x, z), KERNEL.cross(x, x))


def batch_joint(post):
    """Eq. (3.7)/(3.8) of the joint value/gradient system by one dense solve."""
    x, y = post.observations
    kinds = post.observation_kinds
    kern = post.kernel
    prior = post.prior_mean
    k = kern.joint_cross(x, kinds, x, kinds) + np.diag(post.noise_variances + post.jitter)
    m = prior(x).copy()
    g = kinds > 0
    m[g] = prior.gradient(x[g])[np.arange(g.sum()), kinds[g] - 1]
    q = post.grid.points
    kq = kern.joint_cross(q, np.zeros(len(q), np.int8), x, kinds)
    mean = prior(q) + kq @ np.linalg.solve(k, y - m)
    var = kern.signal_var - np.einsum("ij,ji->i", kq, np.linalg.solve(k, kq.T))
    return mean, var, k


@pytest.mark.parametrize("prior_mean", [0.0, "sphere", SphereMean([0.05, 0.0, 0.0], 0.5)])
def test_incremental_equals_batch_with_duplicate_touches(grid, prior_mean):
    rng = np.random.default_rng(2)
    post = GPISPosterior(KERNEL, grid, prior_mean=prior_mean)
    pts, nrm = sphere_points(rng, 10)
    for i in range(len(pts)):
        post.add_surface_normals(pts[i : i + 1], nrm[i : i + 1])
        post.add_exterior_points(pts[i : i + 1] * 1.4)
        if i % 3 == 0:  # flush at varying points of the sequence
            post.mean_grid()
    # The same touch twice more, with equal normals; a point-only touch between them.
    post.add_surface_normals(pts[:1], nrm[:1])
    post.add_surface_point(pts[1])
    post.add_surface_normals(pts[:1], nrm[:1], normal_noise_var=0.05)
    mean, var, k = batch_joint(post)
    assert post.n_gradient_observations == 3 * 12
    assert np.all(post.jitter == 0.0)
    np.testing.assert_allclose(post.mean_grid().ravel(), mean, atol=1e-8, rtol=0)
    np.testing.assert_allclose(post.variance_grid().ravel(), np.maximum(var, 0), atol=1e-8)
    chol = post.cholesky_factor
    np.testing.assert_allclose(chol @ chol.T, k, atol=1e-10)
    pm, pv = post.predict(grid.points[::7])
    np.testing.assert_allclose(pm, mean[::7], atol=1e-8)
    np.testing.assert_allclose(pv, np.maximum(var[::7], 0), atol=1e-8)


def test_mean_gradient_matches_finite_differences_and_observed_normals(grid):
    rng = np.random.default_rng(3)
    pts, nrm = sphere_points(rng, 14)
    post = GPISPosterior(KERNEL, grid)
    post.add_surface_normals(pts, nrm, normal_noise_var=1e-3)
    q = np.vstack([rng.uniform(-0.8, 0.8, (6, 3)), pts[:4]])
    h = 1e-5
    fd = np.stack(
        [
            (post.predict(q + h * e, return_var=False) - post.predict(q - h * e, return_var=False))
            / (2 * h)
            for e in np.eye(3)
        ],
        axis=1,
    )
    np.testing.assert_allclose(post.predict_gradient(q), fd, atol=1e-6)

    # The observed gradient is reproduced at the touches, the better the less noise it has.
    errs = []
    for nv in (1e-1, 1e-2, 1e-4):
        p = GPISPosterior(KERNEL, grid)
        p.add_surface_normals(pts, nrm, normal_noise_var=nv)
        errs.append(np.abs(p.predict_gradient(pts) - p.gradient_scale * nrm).max())
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.05


def test_gradient_scale_sets_the_observed_slope(grid):
    rng = np.random.default_rng(4)
    pts, nrm = sphere_points(rng, 8)
    slopes = []
    for scale in (0.5, 2.0):
        post = GPISPosterior(KERNEL, grid, prior_mean=0.0, anchors=None, gradient_scale=scale)
        post.add_surface_normals(pts, nrm, normal_noise_var=1e-4)
        slopes.append(np.einsum("ij,ij->i", post.predict_gradient(pts), nrm).mean())
    assert slopes[0] == pytest.approx(0.5, abs=0.05)
    assert slopes[1] == pytest.approx(2.0, abs=0.1)


def test_normals_improve_the_posterior_between_touches(grid):
    """With normals the mean at points half-way between touches is nearer the true sphere."""
    rng = np.random.default_rng(5)
    pts, nrm = sphere_points(rng, 12)
    probe, _ = sphere_points(rng, 200)
    errs = []
    for with_normals in (False, True):
        post = GPISPosterior(KERNEL, grid, prior_mean=0.0)
        if with_normals:
            post.add_surface_normals(pts, nrm)
        else:
            post.add_surface_points(pts)
        errs.append(np.abs(post.predict(probe, return_var=False)).mean())
    assert errs[1] < errs[0]


def test_mi_numerator_uses_the_joint_posterior_denominator_unchanged(grid):
    rng = np.random.default_rng(6)
    pts, nrm = sphere_points(rng, 6)
    post = GPISPosterior(KERNEL, grid)
    post.add_surface_normals(pts, nrm)
    cand, _ = sphere_points(rng, 20, r=0.55)
    x, _ = post.observations
    kinds = post.observation_kinds
    k = KERNEL.joint_cross(x, kinds, x, kinds) + np.diag(post.noise_variances)
    kc = KERNEL.joint_cross(cand, np.zeros(20, np.int8), x, kinds)
    var = KERNEL.signal_var - np.einsum("ij,ji->i", kc, np.linalg.solve(k, kc.T))
    den = mi_denominators(cand, KERNEL)
    expected = 0.5 * np.log((var + KERNEL.noise_var) / den)
    np.testing.assert_allclose(mutual_information_gain(post, cand), expected, atol=1e-10)
    # The denominator is the candidates' prior conditional variance, as for point touches.
    kk = KERNEL(cand) + KERNEL.noise_var * np.eye(20)
    i = 3
    rest = np.delete(np.arange(20), i)
    direct = kk[i, i] - kk[i, rest] @ np.linalg.solve(kk[np.ix_(rest, rest)], kk[rest, i])
    assert den[i] == pytest.approx(direct, rel=1e-10)


def test_copy_and_pickle_keep_gradient_rows(grid):
    rng = np.random.default_rng(7)
    pts, nrm = sphere_points(rng, 5)
    post = GPISPosterior(KERNEL, grid)
    post.add_surface_normals(pts, nrm)
    for other in (post.copy(), pickle.loads(pickle.dumps(post))):
        np.testing.assert_array_equal(other.observation_kinds, post.observation_kinds)
        np.testing.assert_allclose(other.mean_grid(), post.mean_grid())
        other.add_surface_normals(pts[:1], -nrm[:1])
        assert other.n_gradient_observations == post.n_gradient_observations + 3
    # Only value rows are surface points; a gradient component of 0 is not a touch.
    assert len(post.contact_points) == 5


def test_float32_grid_is_close_to_float64(grid):
    rng = np.random.default_rng(8)
    pts, nrm = sphere_points(rng, 9)
    out = []
    for dtype in (np.float64, np.float32):
        post = GPISPosterior(KERNEL, grid, grid_dtype=dtype)
        post.add_surface_normals(pts, nrm)
        out.append(post.mean_grid())
    np.testing.assert_allclose(out[0], out[1], atol=1e-4)


@pytest.mark.parametrize(
    "normal, match",
    [
        ([np.nan, 0.0, 1.0], "finite and non-zero"),
        ([0.0, 0.0, 0.0], "finite and non-zero"),
        ([np.inf, 0.0, 0.0], "finite and non-zero"),
    ],
)
def test_bad_normals_are_refused(grid, normal, match):
    post = GPISPosterior(KERNEL, grid)
    with pytest.raises(ValueError, match=match):
        post.add_surface_normals([[0.1, 0.2, 0.3]], [normal])
    assert post.n_observations == 27  # the anchors only


def test_bad_shapes_and_noise_are_refused(grid):
    post = GPISPosterior(KERNEL, grid)
    with pytest.raises(ValueError, match="normals must have shape"):
        post.add_surface_normals([[0.1, 0.2, 0.3]], [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="normal_noise_var"):
        post.add_surface_normals([[0.1, 0.2, 0.3]], [[0.0, 0.0, 1.0]], normal_noise_var=0.0)
    with pytest.raises(ValueError, match="gradient_scale"):
        GPISPosterior(KERNEL, grid, gradient_scale=0.0)
