"""Sequential GPR of Appendix A (Eq. 3.26, 3.29) equals the batch formulas (Eq. 3.7, 3.8)."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_envs.gpis import (
    GPISPosterior,
    RegularGrid,
    SequentialGPR,
    SquaredExponentialKernel,
    sequential_mean_update,
    sequential_variance_update,
)


def batch(kernel, x, y, q):
    k = kernel.gram(x)
    kq = kernel(q, x)
    return kq @ np.linalg.solve(k, y), kernel.signal_var - np.einsum(
        "ij,ji->i", kq, np.linalg.solve(k, kq.T)
    )


@pytest.mark.parametrize("hyper", [(1.0, 1.0, 1.0), (1.0, 0.25, 0.05), (1.5, 0.4, 0.01)])
def test_eq_3_26_and_3_29_equal_batch_after_each_sample(hyper):
    rng = np.random.default_rng(0)
    kernel = SquaredExponentialKernel(*hyper)
    q = rng.uniform(-2, 2, (60, 3))
    gpr = SequentialGPR(kernel, q)
    xs = rng.uniform(-2, 2, (15, 3))
    ys = rng.normal(size=15)
    for i, (x, y) in enumerate(zip(xs, ys)):
        mu_prev, var_prev = gpr.conditional(x)
        gpr.add(x, y)
        mean, var = batch(kernel, xs[: i + 1], ys[: i + 1], q)
        np.testing.assert_allclose(gpr.mean, mean, atol=1e-9)
        np.testing.assert_allclose(gpr.variance, var, atol=1e-9)
        # The denominator of Eq. (3.29) is V(x_n | X_{n-1}) of the step before (plus noise).
        assert gpr.denominators[-1] == pytest.approx(var_prev + kernel.noise_var, rel=1e-10)
        np.testing.assert_allclose(gpr.k_inv, np.linalg.inv(kernel.gram(xs[: i + 1])), atol=1e-8)


def test_pure_update_functions():
    out = sequential_variance_update(np.array([1.0, 0.5]), np.array([0.5, 0.1]), 0.25)
    np.testing.assert_allclose(out, [0.0, 0.46])
    out = sequential_mean_update(np.array([0.0, 1.0]), np.array([0.5, 0.1]), 0.25, 2.0)
    np.testing.assert_allclose(out, [4.0, 1.8])


def test_cholesky_posterior_is_the_same_recursion():
    rng = np.random.default_rng(1)
    kernel = SquaredExponentialKernel(1.0, 0.3, 0.02)
    grid = RegularGrid([-1, -1, -1], [1, 1, 1], 6)
    post = GPISPosterior(kernel, grid, prior_mean=0.0, anchors=None)
    gpr = SequentialGPR(kernel, grid.points)
    for x, y in zip(rng.uniform(-1, 1, (12, 3)), rng.normal(size=12)):
        post.add_observation(x, y)
        gpr.add(x, y)
    np.testing.assert_allclose(post.mean_grid().reshape(-1), gpr.mean, atol=1e-10)
    np.testing.assert_allclose(post.variance_grid().reshape(-1), gpr.variance, atol=1e-10)
