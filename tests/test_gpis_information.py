"""MI gain (Eq. 3.14), its denominators via the precision diagonal, alpha (Eq. 3.22), Eq. 3.19."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_envs.gpis import (
    GPISPosterior,
    RegularGrid,
    SquaredExponentialKernel,
    mi_denominators,
    multi_fidelity_weight,
    mutual_information_gain,
    normalise_criterion,
    posterior_variance_criterion,
)

KERNEL = SquaredExponentialKernel(1.0, 0.25, 0.05)


def per_candidate_denominators(c, kernel, nv):
    out = np.empty(len(c))
    for i in range(len(c)):
        rest = np.delete(np.arange(len(c)), i)
        k_rr = kernel(c[rest]) + nv * np.eye(len(rest))
        k_ir = kernel(c[i : i + 1], c[rest])[0]
        out[i] = kernel.signal_var + nv - k_ir @ np.linalg.solve(k_rr, k_ir)
    return out


@pytest.mark.parametrize("nv", [0.05, 0.01, 1e-6])
def test_precision_diagonal_equals_per_candidate_solves(nv):
    rng = np.random.default_rng(0)
    c = rng.uniform(-1, 1, (60, 3))
    den = mi_denominators(c, KERNEL, noise_var=nv)
    np.testing.assert_allclose(den, per_candidate_denominators(c, KERNEL, nv), rtol=1e-7)
    assert np.all(den >= nv * (1 - 1e-9))


def test_duplicate_candidates_do_not_break_the_factorisation():
    c = np.repeat(np.array([[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]]), 3, axis=0)
    den = mi_denominators(c, SquaredExponentialKernel(1.0, 0.3, 1e-12))
    assert np.all(np.isfinite(den)) and np.all(den > 0)


def test_mi_gain_formula_and_ordering():
    rng = np.random.default_rng(1)
    post = GPISPosterior(KERNEL, RegularGrid([-1] * 3, [1] * 3, 9), prior_mean=0.0)
    touched = rng.uniform(-0.5, 0.5, (10, 3))
    post.add_surface_points(touched)
    c = np.vstack([touched[:3] + 1e-3, rng.uniform(-1, 1, (40, 3))])
    phi = mutual_information_gain(post, c)
    _, var = post.predict(c)
    den = per_candidate_denominators(c, KERNEL, KERNEL.noise_var)
    np.testing.assert_allclose(phi, 0.5 * np.log((var + KERNEL.noise_var) / den), rtol=1e-7)
    np.testing.assert_allclose(posterior_variance_criterion(post, c), var)
    # A candidate next to a touch is worth less than the best untouched one.
    assert phi[:3].max() < phi[3:].max()
    np.testing.assert_allclose(
        mutual_information_gain(post, c, denominators=mi_denominators(c, KERNEL)), phi
    )
    with pytest.raises(ValueError, match="denominators"):
        mutual_information_gain(post, c, denominators=np.ones(3))


def test_multi_fidelity_weight_eq_3_22():
    assert multi_fidelity_weight(1.0) == pytest.approx(1.0)
    assert multi_fidelity_weight(0.0) == 0.0
    assert multi_fidelity_weight(0.25) == pytest.approx(np.log(1.5) / np.log(2))
    # nu is normalised by sigma_0^2, so alpha stays in [0, 1] for any signal variance.
    assert multi_fidelity_weight(4.0, sigma_0=2.0) == pytest.approx(1.0)
    assert multi_fidelity_weight(1.0, sigma_0=2.0) == pytest.approx(np.log(1.5) / np.log(2))
    with pytest.raises(ValueError, match="mean_variance"):
        multi_fidelity_weight(-0.1)


def test_normalise_criterion_eq_3_19():
    np.testing.assert_allclose(normalise_criterion(np.array([2.0, 4.0, 3.0])), [0.0, 1.0, 0.5])
    np.testing.assert_allclose(normalise_criterion(np.array([3.0, 3.0])), [1.0, 1.0])
    assert normalise_criterion(np.zeros(0)).shape == (0,)
    with pytest.raises(ValueError, match="finite"):
        normalise_criterion(np.array([1.0, np.nan]))
