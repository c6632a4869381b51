"""Posterior samples by pathwise conditioning (Matheron's rule, random Fourier features)."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_envs.gpis import GPISPosterior, PosteriorSamples, RegularGrid, SquaredExponentialKernel

GRID = RegularGrid([-1, -1, -1], [1, 1, 1], 16)


def _posterior(noise_var: float = 0.05, normals: bool = False) -> GPISPosterior:
    post = GPISPosterior(SquaredExponentialKernel(1.0, 0.3, noise_var), GRID)
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(24, 3))
    pts = 0.6 * pts / np.linalg.norm(pts, axis=1)[:, None]
    post.add_surface_points(pts)
    if normals:
        post.add_surface_normals(pts[:4], pts[:4] / 0.6)
    return post


@pytest.mark.parametrize("normals", [False, True])
def test_sample_mean_and_variance_match_the_posterior(normals: bool) -> None:
    """Over 600 samples the Monte-Carlo mean and variance at 12 points agree with Eq. 3.7/3.8:
    the mean within 5 standard errors, the variance within 25% (Monte-Carlo error ~6% at
    S = 600, plus the 1024-feature approximation of the kernel)."""
    post = _posterior(normals=normals)
    q = np.random.default_rng(1).uniform(-0.9, 0.9, size=(12, 3))
    mean, var = post.predict(q)
    f = PosteriorSamples(post, 600, np.random.default_rng(2), n_features=1024).at(q)
    se = np.sqrt(var / 600)
    assert np.all(np.abs(f.mean(axis=0) - mean) < 5 * se + 0.02)
    np.testing.assert_allclose(f.var(axis=0), var, rtol=0.25)
    assert var.min() < 0.5 < var.max()  # the points span near and far from the touches


def test_samples_pass_through_nearly_noise_free_touches() -> None:
    post = _posterior(noise_var=1e-4)
    x, y = post.observations
    surface = x[y == 0.0]
    f = PosteriorSamples(post, 20, np.random.default_rng(3)).at(surface)
    assert np.max(np.abs(f)) < 0.08  # 8 noise standard deviations; the prior spread is 1


def test_grid_values_equal_point_values_and_stay_fixed_after_an_update() -> None:
    post = _posterior(normals=True)
    samples = PosteriorSamples(post, 5, np.random.default_rng(4))
    grid = samples.grid()
    idx = np.arange(0, GRID.size, 37)
    np.testing.assert_allclose(grid[:, idx], samples.at(GRID.points[idx]), rtol=0, atol=1e-10)
    post.add_surface_points(np.array([[0.0, 0.0, 0.95]]))
    post.mean_grid()
    np.testing.assert_allclose(samples.grid(), grid, rtol=0, atol=1e-12)
    again = PosteriorSamples(_posterior(normals=True), 5, np.random.default_rng(4)).grid()
    np.testing.assert_array_equal(again, grid)  # the same generator state, the same draw


def test_bad_arguments() -> None:
    post = _posterior()
    with pytest.raises(TypeError, match="rng"):
        PosteriorSamples(post, 4, 0)
    with pytest.raises(ValueError, match="n_samples"):
        PosteriorSamples(post, 0, np.random.default_rng(0))
    with pytest.raises(TypeError, match="GPISPosterior"):
        PosteriorSamples(object(), 4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="grid"):
        PosteriorSamples(GPISPosterior(), 2, np.random.default_rng(0)).grid()

    class Matern(SquaredExponentialKernel):
        pass

    other = GPISPosterior(Matern(1.0, 0.25, 0.05), prior_mean=0.0, anchors=None)
    with pytest.raises(
        TypeError, match="squared-exponential kernel; the posterior's kernel is Matern"
    ):
        PosteriorSamples(other, 4, np.random.default_rng(0))
