"""Sampling criteria: MI gain (Eq. 3.14), posterior variance, alpha (Eq. 3.22), Eq. 3.19/3.20.

Policies compose the thesis objective from these: ``T = alpha Phi + (1 - alpha) Gamma`` (Eq. 3.21)
maximised over candidates with ``Phi >= 0.5`` (Eq. 3.23), where
``Phi = normalise_criterion(phi)``, ``Gamma = normalise_criterion(gamma)`` and
``alpha = multi_fidelity_weight(posterior.mean_variance(), kernel.sigma_0)``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

from ..validation import points_array, positive_float
from .kernel import SquaredExponentialKernel
from .posterior import GPISPosterior, robust_cholesky

__all__ = [
    "mi_denominators",
    "multi_fidelity_weight",
    "mutual_information_gain",
    "normalise_criterion",
    "posterior_variance_criterion",
]


def mi_denominators(
    candidates: np.ndarray,
    kernel: SquaredExponentialKernel,
    *,
    noise_var: float | None = None,
) -> np.ndarray:
    """Denominators of Eq. (3.14), ``V(x_i | X_bar)``, for all m candidates at once.

    ``X_bar`` = the *other* candidates, with their *prior* covariance (Krause's ``H(y | A_bar)``;
    the reading of Eq. 3.14 taken here), not the touches. With ``K = K(C, C) + noise_var I`` (the
    Kronecker-delta noise of Eq. 3.4 on the diagonal),
    ``V(x_i | X_bar) = K_ii - K_i,-i K_-i,-i^-1 K_-i,i = 1 / (K^-1)_ii`` (GPML Section 5.4.2): one
    Cholesky ``K = L L^T`` and the column norms of ``L^-1`` give all m values in O(m^3 / 1.5)
    instead of m solves of size m - 1. Jitter is added
    only if the factorisation fails (e.g. duplicate candidates with a tiny ``noise_var``).
    """
    c = points_array(candidates, "candidates")
    if not isinstance(kernel, SquaredExponentialKernel):
        raise TypeError(f"kernel must be a SquaredExponentialKernel, got {type(kernel).__name__}")
    nv = kernel.noise_var if noise_var is None else positive_float(noise_var, "noise_var")
    m = c.shape[0]
    if m == 0:
        return np.zeros(0)
    if m == 1:
        return np.array([kernel.signal_var + nv])
    k = kernel(c)
    k[np.diag_indices(m)] += nv
    chol, _ = robust_cholesky(k, scale=kernel.signal_var)
    inv, info = lapack.dtrtri(chol, lower=1)
    if info != 0:  # pragma: no cover - dtrtri fails only on a singular factor
        inv = scipy.linalg.solve_triangular(chol, np.eye(m), lower=True)
    inv = np.tril(inv)
    prec_diag = np.einsum("ij,ij->j", inv, inv)
    return 1.0 / prec_diag


def mutual_information_gain(
    posterior: GPISPosterior,
    candidates: np.ndarray,
    *,
    denominators: np.ndarray | None = None,
    noise_var: float | None = None,
) -> np.ndarray:
    """MI gain ``phi(x_i) = 1/2 log(V(x_i | X_sn) / V(x_i | X_bar))`` of every candidate (Eq. 3.14).

    Numerator: the posterior variance given the touches (Eq. 3.8) of the candidate's noisy
    measurement, ``V_f(x_i | X_sn) + sigma_eps^2`` (``Sigma_xx`` of Eq. 3.4 carries the delta noise
    term). Denominator: :func:`mi_denominators` (pass precomputed ``denominators`` to reuse them).
    Both include the same noise, so ``phi`` is finite for every candidate.
    """
    c = points_array(candidates, "candidates")
    nv = posterior.kernel.noise_var if noise_var is None else positive_float(noise_var, "noise_var")
    if denominators is None:
        den = mi_denominators(c, posterior.kernel, noise_var=nv)
    else:
        den = np.asarray(denominators, dtype=np.float64)
        if den.shape != (c.shape[0],):
            raise ValueError(f"denominators must have shape ({c.shape[0]},), got {den.shape}")
        if np.any(~np.isfinite(den)) or np.any(den <= 0):
            raise ValueError("denominators must be finite and > 0")
    if c.shape[0] == 0:
        return np.zeros(0)
    _, var = posterior.predict(c)
    return 0.5 * np.log((var + nv) / den)


def posterior_variance_criterion(posterior: GPISPosterior, candidates: np.ndarray) -> np.ndarray:
    """The plain "highest uncertainty" criterion: posterior latent variance (Eq. 3.8)."""
    c = points_array(candidates, "candidates")
    _, var = posterior.predict(c)
    return var


def multi_fidelity_weight(mean_variance: float, sigma_0: float = 1.0) -> float:
    """Weighting factor ``alpha_{n+1} = log(sqrt(nu_n) + 1) / log 2`` of Eq. (3.22).

    ``nu_n`` (``mean_variance``, e.g. ``posterior.mean_variance()``) is divided by ``sigma_0^2``
    first, so that ``alpha`` stays in [0, 1] for any signal variance; the result is
    clipped to [0, 1] against rounding.
    """
    nu = float(mean_variance)
    if not np.isfinite(nu) or nu < 0:
        raise ValueError(f"mean_variance must be a finite number >= 0, got {mean_variance!r}")
    s0 = positive_float(sigma_0, "sigma_0")
    alpha = np.log(np.sqrt(nu / s0**2) + 1.0) / np.log(2.0)
    return float(np.clip(alpha, 0.0, 1.0))


def normalise_criterion(values: np.ndarray, *, constant_value: float = 1.0) -> np.ndarray:
    """Min-max normalisation of Eq. (3.19) (``Phi``) and Eq. (3.20) (``Gamma``) to [0, 1].

    ``(v - min v) / (max v - min v)`` over the candidates. When all values are equal the criterion
    does not discriminate; every entry becomes ``constant_value`` (default 1, so the ``Phi >= 0.5``
    filter of Eq. 3.23 keeps all candidates).
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 1:
        raise ValueError(f"values must be one-dimensional, got shape {v.shape}")
    if v.size == 0:
        return v.copy()
    if not np.all(np.isfinite(v)):
        i = int(np.argwhere(~np.isfinite(v))[0, 0])
        raise ValueError(f"values must be finite; entry {i} is {v[i]!r}")
    lo, hi = float(v.min()), float(v.max())
    if hi - lo <= 1e-300:
        return np.full(v.shape, float(constant_value))
    return (v - lo) / (hi - lo)
