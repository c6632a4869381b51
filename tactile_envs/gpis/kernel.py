"""Squared-exponential covariance (Eq. 3.4), log marginal likelihood (Eq. 3.5) and its L-BFGS fit.

All lengths are in the coordinates the points are given in; the GPIS core works in the normalised
coordinates of a :class:`~tactile_envs.gpis.region.Region` so that the thesis hyperparameters
(``sigma_l`` 0.2-0.3, ``sigma_eps^2`` 0.01-0.05, ``sigma_0 = 1``) carry over.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize

from ..validation import points_array, positive_float, positive_int, values_array

__all__ = [
    "GRADIENT_KINDS",
    "VALUE",
    "SquaredExponentialKernel",
    "fit_hyperparameters",
    "log_marginal_likelihood",
    "squared_distances",
]

_LOG_2PI = float(np.log(2.0 * np.pi))

VALUE = 0
"""Observation kind of a function value ``f(x)``."""
GRADIENT_KINDS = (1, 2, 3)
"""Observation kinds of the gradient components ``df/dx``, ``df/dy``, ``df/dz``."""


def squared_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise squared Euclidean distances ``||a_i - b_j||^2`` of (n, d) and (m, d) arrays.

    Uses the expansion ``|a|^2 + |b|^2 - 2 a.b`` (one matrix product), clamped at 0; in normalised
    coordinates (|x| <~ 2) its rounding error is ~1e-15, far below any length-scale of interest.
    """
    aa = np.einsum("ij,ij->i", a, a)
    bb = np.einsum("ij,ij->i", b, b)
    d2 = aa[:, None] + bb[None, :] - 2.0 * (a @ b.T)
    np.maximum(d2, 0.0, out=d2)
    return d2


@dataclass(frozen=True)
class SquaredExponentialKernel:
    """Isotropic squared-exponential covariance of Eq. (3.4).

    ``k(x_i, x_j) = sigma_0^2 exp(-||x_i - x_j||^2 / (2 sigma_l^2)) + delta_ij sigma_eps^2``

    Parameters
    ----------
    sigma_0:
        Signal standard deviation; ``sigma_0^2`` is the signal variance (the thesis uses 1).
    sigma_l:
        Characteristic length-scale (thesis: 0.2-0.3 in its scalar-field units).
    noise_var:
        Noise *variance* ``sigma_eps^2`` of Eq. (3.3) (the thesis quotes 0.01-0.05). Named as a
        variance on purpose: the thesis writes both ``sigma_eps`` and ``sigma_eps^2`` for it.

    Calling the kernel, ``kernel(a, b)``, gives the noise-free cross-covariance; the Kronecker-delta
    noise term belongs to observations and is added by :meth:`gram` (and by the posterior).
    """

    sigma_0: float = 1.0
    sigma_l: float = 0.25
    noise_var: float = 0.05
    _inv_two_l2: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma_0", positive_float(self.sigma_0, "sigma_0"))
        object.__setattr__(self, "sigma_l", positive_float(self.sigma_l, "sigma_l"))
        object.__setattr__(self, "noise_var", positive_float(self.noise_var, "noise_var"))
        object.__setattr__(self, "_inv_two_l2", 0.5 / self.sigma_l**2)

    @property
    def signal_var(self) -> float:
        """``sigma_0^2``, the prior variance ``k(x, x)`` of the latent function."""
        return self.sigma_0**2

    @property
    def theta(self) -> np.ndarray:
        """Log-parameters ``[log sigma_0, log sigma_l, log noise_var]`` (the fit's search space)."""
        return np.log([self.sigma_0, self.sigma_l, self.noise_var])

    @classmethod
    def from_theta(cls, theta: np.ndarray) -> SquaredExponentialKernel:
        """Inverse of :attr:`theta`."""
        s0, sl, nv = np.exp(np.asarray(theta, dtype=np.float64))
        return cls(float(s0), float(sl), float(nv))

    def replace(self, **changes: float) -> SquaredExponentialKernel:
        """A copy with some of ``sigma_0``, ``sigma_l``, ``noise_var`` changed."""
        params = {"sigma_0": self.sigma_0, "sigma_l": self.sigma_l, "noise_var": self.noise_var}
        unknown = set(changes) - set(params)
        if unknown:
            raise ValueError(
                f"unknown kernel parameter(s) {sorted(unknown)}; allowed: {sorted(params)}"
            )
        params.update(changes)
        return SquaredExponentialKernel(**params)

    def __call__(self, a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
        """Noise-free covariance matrix ``sigma_0^2 exp(-||a_i - b_j||^2 / (2 sigma_l^2))``."""
        a = points_array(a, "a", dim=np.shape(a)[-1] if np.ndim(a) else 3)
        b = a if b is None else points_array(b, "b", dim=a.shape[1])
        return self.signal_var * np.exp(-self._inv_two_l2 * squared_distances(a, b))

    def cross(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``K(a, b)`` for already-validated float64 (n, d), (m, d) arrays (no input checks)."""
        return self.signal_var * np.exp(-self._inv_two_l2 * squared_distances(a, b))

    def joint_cross(
        self,
        a: np.ndarray,
        kinds_a: np.ndarray,
        b: np.ndarray,
        kinds_b: np.ndarray,
    ) -> np.ndarray:
        """Joint covariance of value and gradient observations (no input checks, float64 arrays).

        Row ``i`` observes ``f(a_i)`` (kind 0, :data:`VALUE`) or ``df/dx_c (a_i)`` (kind
        ``c + 1``, :data:`GRADIENT_KINDS`); column ``j`` likewise at ``b_j``. With
        ``r = a_i - b_j`` and ``k = k(a_i, b_j)`` the SE kernel's closed forms are

        * ``cov(f(a), f(b)) = k``;
        * ``cov(f(a), df(b)/db_d) = k r_d / sigma_l^2``, ``cov(df(a)/da_c, f(b)) = -k r_c /
          sigma_l^2``;
        * ``cov(df(a)/da_c, df(b)/db_d) = k (delta_cd / sigma_l^2 - r_c r_d / sigma_l^4)``.

        So a gradient component has prior variance ``sigma_0^2 / sigma_l^2``.
        """
        k = self.cross(a, b)
        ka = np.asarray(kinds_a)
        kb = np.asarray(kinds_b)
        ga = ka > 0
        gb = kb > 0
        if not (ga.any() or gb.any()):
            return k
        inv_l2 = 1.0 / self.sigma_l**2
        ca = np.where(ga, ka - 1, 0)
        cb = np.where(gb, kb - 1, 0)
        # r_c (n, m) for row i's axis and r_d for column j's axis.
        rc = a[np.arange(len(a)), ca][:, None] - b.T[ca, :]
        rd = a[:, cb] - b[np.arange(len(b)), cb][None, :]
        fac = np.ones_like(k)
        both = ga[:, None] & gb[None, :]
        only_a = ga[:, None] & ~gb[None, :]
        only_b = ~ga[:, None] & gb[None, :]
        same = (ca[:, None] == cb[None, :]).astype(np.float64)
        fac = np.where(both, inv_l2 * same - inv_l2 * inv_l2 * rc * rd, fac)
        fac = np.where(only_a, -inv_l2 * rc, fac)
        fac = np.where(only_b, inv_l2 * rd, fac)
        return k * fac

    def gram(self, x: np.ndarray, noise_var: float | np.ndarray | None = None) -> np.ndarray:
        """Covariance of noisy observations, ``K(x, x) + diag(noise_var)`` (Eq. 3.4 with delta)."""
        k = self(x)
        nv = self.noise_var if noise_var is None else noise_var
        k[np.diag_indices_from(k)] += nv
        return k

    def axis_factors(self, axis: np.ndarray, coordinate: float) -> np.ndarray:
        """1-D factor ``exp(-(axis - c)^2 / (2 sigma_l^2))`` of the separable kernel on a grid."""
        d = axis - coordinate
        return np.exp(-self._inv_two_l2 * d * d)


def _as_training(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = points_array(x, "x", dim=np.shape(x)[-1] if np.ndim(x) > 1 else 3, allow_empty=False)
    y = values_array(y, x.shape[0], "y")
    return x, y


def log_marginal_likelihood(
    kernel: SquaredExponentialKernel,
    x: np.ndarray,
    y: np.ndarray,
    *,
    prior_mean: np.ndarray | float | None = None,
    return_gradient: bool = False,
) -> float | tuple[float, np.ndarray]:
    """Log marginal likelihood of Eq. (3.5), ``log p(Y | X, theta)``.

    ``-1/2 log|Sigma_XX| - 1/2 (Y - m)^T Sigma_XX^-1 (Y - m) - n/2 log 2 pi`` with
    ``Sigma_XX = K(X, X) + sigma_eps^2 I``, via one Cholesky factorisation.

    With ``return_gradient`` also returns the analytic gradient with respect to the log-parameters
    ``kernel.theta = [log sigma_0, log sigma_l, log noise_var]`` (GPML Eq. 5.9):
    ``d/d theta_j = 1/2 tr((a a^T - Sigma^-1) dSigma/d theta_j)``, ``a = Sigma^-1 (Y - m)``.

    ``prior_mean`` is the prior mean ``m(X)`` at the training inputs (a scalar or an (n,) array).
    """
    x, y = _as_training(x, y)
    n = x.shape[0]
    if prior_mean is not None:
        y = y - values_array(prior_mean, n, "prior_mean")
    d2 = squared_distances(x, x)
    kf = kernel.signal_var * np.exp(-d2 / (2.0 * kernel.sigma_l**2))
    k = kf.copy()
    k[np.diag_indices(n)] += kernel.noise_var
    try:
        chol = scipy.linalg.cholesky(k, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        value = -np.inf
        return (value, np.zeros(3)) if return_gradient else value
    a = scipy.linalg.cho_solve((chol, True), y, check_finite=False)
    lml = -0.5 * float(y @ a) - float(np.log(np.diag(chol)).sum()) - 0.5 * n * _LOG_2PI
    if not return_gradient:
        return lml
    k_inv = scipy.linalg.cho_solve((chol, True), np.eye(n), check_finite=False)
    inner = np.outer(a, a) - k_inv
    grads = np.array(
        [
            0.5 * np.sum(inner * (2.0 * kf)),
            0.5 * np.sum(inner * (kf * d2 / kernel.sigma_l**2)),
            0.5 * kernel.noise_var * np.trace(inner),
        ]
    )
    return lml, grads


_PARAM_NAMES = ("sigma_0", "sigma_l", "noise_var")


def fit_hyperparameters(
    x: np.ndarray,
    y: np.ndarray,
    kernel: SquaredExponentialKernel | None = None,
    *,
    prior_mean: np.ndarray | float | None = None,
    fixed: tuple[str, ...] | list[str] = (),
    bounds: dict[str, tuple[float, float]] | None = None,
    n_restarts: int = 0,
    rng: np.random.Generator | None = None,
) -> tuple[SquaredExponentialKernel, dict[str, Any]]:
    """Maximise the log marginal likelihood (Eq. 3.5) over the kernel's hyperparameters.

    L-BFGS-B (``scipy.optimize.minimize``) on the log-parameters with the analytic gradient of
    :func:`log_marginal_likelihood`. ``kernel`` is the starting point (default thesis values
    1, 0.25, 0.05); names in ``fixed`` (e.g. ``("sigma_0",)``, as the thesis fixes ``sigma_0 = 1``)
    are held at their starting values. ``bounds`` maps a name to (low, high) in natural units
    (defaults: sigma_0 1e-2..1e2, sigma_l 1e-3..1e2, noise_var 1e-8..1e1). ``n_restarts`` extra
    starts are drawn log-uniformly within the bounds from ``rng``.

    Returns the fitted kernel and an info dict (``lml``, ``n_iter``, ``success``, ``message``).
    """
    x, y = _as_training(x, y)
    kernel = SquaredExponentialKernel() if kernel is None else kernel
    fixed = tuple(fixed)
    for name in fixed:
        if name not in _PARAM_NAMES:
            raise ValueError(f"fixed names must be among {_PARAM_NAMES}, got {name!r}")
    n_restarts = positive_int(n_restarts, "n_restarts", minimum=0)
    default_bounds = {"sigma_0": (1e-2, 1e2), "sigma_l": (1e-3, 1e2), "noise_var": (1e-8, 1e1)}
    if bounds:
        for name, bd in bounds.items():
            if name not in _PARAM_NAMES:
                raise ValueError(f"bounds keys must be among {_PARAM_NAMES}, got {name!r}")
            lo, hi = (positive_float(v, f"bounds[{name!r}]") for v in bd)
            if lo >= hi:
                raise ValueError(f"bounds[{name!r}] must have low < high, got {bd!r}")
            default_bounds[name] = (lo, hi)
    free = [i for i, name in enumerate(_PARAM_NAMES) if name not in fixed]
    theta0 = kernel.theta
    if not free:
        lml = log_marginal_likelihood(kernel, x, y, prior_mean=prior_mean)
        return kernel, {"lml": lml, "n_iter": 0, "success": True, "message": "all fixed"}
    log_bounds = [tuple(np.log(default_bounds[_PARAM_NAMES[i]])) for i in free]
    n = x.shape[0]

    def objective(z: np.ndarray) -> tuple[float, np.ndarray]:
        theta = theta0.copy()
        theta[free] = z
        lml, grad = log_marginal_likelihood(
            SquaredExponentialKernel.from_theta(theta),
            x,
            y,
            prior_mean=prior_mean,
            return_gradient=True,
        )
        if not np.isfinite(lml):
            return 1e300, np.zeros(len(free))
        # Per-observation scale keeps L-BFGS's first step from jumping to a bound.
        return -lml / n, -grad[free] / n

    starts = [np.clip(theta0[free], [b[0] for b in log_bounds], [b[1] for b in log_bounds])]
    if n_restarts:
        rng = np.random.default_rng() if rng is None else rng
        lo = np.array([b[0] for b in log_bounds])
        hi = np.array([b[1] for b in log_bounds])
        starts += [rng.uniform(lo, hi) for _ in range(n_restarts)]
    best = None
    for z0 in starts:
        res = scipy.optimize.minimize(objective, z0, jac=True, method="L-BFGS-B", bounds=log_bounds)
        if best is None or res.fun < best.fun:
            best = res
    theta = theta0.copy()
    theta[free] = best.x
    fitted = SquaredExponentialKernel.from_theta(theta)
    info = {
        "lml": -float(best.fun) * n,
        "n_iter": int(best.nit),
        "success": bool(best.success),
        "message": str(best.message),
    }
    return fitted, info
