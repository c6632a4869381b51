"""Kernel (Eq. 3.4), log marginal likelihood (Eq. 3.5) and the hyperparameter fit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from tactile_envs.gpis import SquaredExponentialKernel, fit_hyperparameters, log_marginal_likelihood


def test_kernel_matches_eq_3_4():
    k = SquaredExponentialKernel(sigma_0=1.3, sigma_l=0.27, noise_var=0.02)
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-1, 1, (5, 3)), rng.uniform(-1, 1, (4, 3))
    d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)
    np.testing.assert_allclose(k(a, b), 1.3**2 * np.exp(-d2 / (2 * 0.27**2)), rtol=1e-13)
    g = k.gram(a)
    np.testing.assert_allclose(np.diag(g), 1.3**2 + 0.02, rtol=1e-14)
    np.testing.assert_allclose(g - np.diag(np.diag(g)), k(a) - np.diag(np.diag(k(a))), atol=0)
    np.testing.assert_allclose(SquaredExponentialKernel.from_theta(k.theta).sigma_l, 0.27)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sigma_0": 0.0}, "sigma_0"),
        ({"sigma_l": -0.1}, "sigma_l"),
        ({"noise_var": float("nan")}, "noise_var"),
        ({"noise_var": 0.0}, "noise_var"),
    ],
)
def test_kernel_rejects_non_positive_hyperparameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SquaredExponentialKernel(**kwargs)


def test_kernel_rejects_non_numbers():
    with pytest.raises(TypeError, match="sigma_l"):
        SquaredExponentialKernel(sigma_l="0.2")


def test_log_marginal_likelihood_matches_gaussian_logpdf_and_gradient():
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, (25, 3))
    y = rng.normal(size=25)
    k = SquaredExponentialKernel(0.9, 0.4, 0.03)
    lml, grad = log_marginal_likelihood(k, x, y, prior_mean=0.2, return_gradient=True)
    expected = multivariate_normal(mean=np.full(25, 0.2), cov=k.gram(x)).logpdf(y)
    assert lml == pytest.approx(expected, rel=1e-10)
    eps = 1e-6
    for j in range(3):
        tp, tm = k.theta.copy(), k.theta.copy()
        tp[j] += eps
        tm[j] -= eps
        fd = (
            log_marginal_likelihood(SquaredExponentialKernel.from_theta(tp), x, y, prior_mean=0.2)
            - log_marginal_likelihood(SquaredExponentialKernel.from_theta(tm), x, y, prior_mean=0.2)
        ) / (2 * eps)
        assert grad[j] == pytest.approx(fd, rel=1e-5, abs=1e-6)


def test_fit_recovers_length_scale_of_gp_sample():
    rng = np.random.default_rng(2)
    true = SquaredExponentialKernel(1.0, 0.3, 0.01)
    x = rng.uniform(-1, 1, (300, 3))
    y = rng.multivariate_normal(np.zeros(300), true.gram(x))
    start = SquaredExponentialKernel(1.0, 0.8, 0.1)
    fitted, info = fit_hyperparameters(x, y, start, fixed=("sigma_0",))
    assert info["success"]
    assert fitted.sigma_0 == 1.0
    assert fitted.sigma_l == pytest.approx(0.3, rel=0.15)
    assert fitted.noise_var == pytest.approx(0.01, rel=0.6)
    assert info["lml"] >= log_marginal_likelihood(true, x, y) - 1e-6
    # A badly wrong length-scale has a clearly lower likelihood than the fitted one.
    assert info["lml"] > log_marginal_likelihood(start, x, y) + 10


def test_fit_with_restarts_is_deterministic_under_seed():
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, (60, 3))
    y = np.sin(3 * x[:, 0]) + 0.1 * rng.normal(size=60)
    a, _ = fit_hyperparameters(x, y, n_restarts=2, rng=np.random.default_rng(7))
    b, _ = fit_hyperparameters(x, y, n_restarts=2, rng=np.random.default_rng(7))
    assert a == b


def test_fit_rejects_bad_names_and_shapes():
    x = np.zeros((4, 3))
    with pytest.raises(ValueError, match="fixed"):
        fit_hyperparameters(x, np.zeros(4), fixed=("sigma",))
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        fit_hyperparameters(x, np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        fit_hyperparameters(np.array([[0.0, np.nan, 0.0]]), [0.0])
