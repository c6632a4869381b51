"""Samples of the GPIS posterior by pathwise conditioning (Matheron's rule).

A sample of the posterior is a sample of the prior, corrected by the data (Wilson et al.,
"Efficiently sampling functions from Gaussian process posteriors", ICML 2020):

    f_s(x) = mu(x) + g_s(x) - k(x, X) Sigma_XX^-1 (g_s(X) + eps_s)

where ``mu`` is the posterior mean (Eq. 3.7, prior mean included), ``g_s`` a sample of the
zero-mean prior GP, ``g_s(X)`` its values at the observed rows (its gradient for a row that
observes a contact normal), ``eps_s ~ N(0, diag(noise))`` the observation noise and
``Sigma_XX = K(X, X) + diag(noise)`` the posterior's own factorised matrix (Eq. 3.4). ``f_s`` is
then a draw of the posterior exactly when ``g_s`` is a draw of the prior.

The prior sample is ``D`` random Fourier features of the SE kernel (Rahimi & Recht 2007):
``g_s(x) = sigma_0 sqrt(2 / D) sum_d cos(w_d . x + b_d)``, ``w_d ~ N(0, I / sigma_l^2)``,
``b_d ~ U(0, 2 pi)``; its covariance tends to the SE kernel as ``D`` grows (error of order
``D^-1/2``), its gradient is analytic. On the posterior's regular grid the features are separable,
``e^{i w . x} = e^{i w_x x} e^{i w_y y} e^{i w_z z}``, so a sample's R^3 values are one complex
``(Rx Ry, D) @ (D, Rz)`` product; the data term is one GEMM of the posterior's stored per-axis
kernel factors, as for the mean.

Each sample is a complete, shape-like hypothesis of the surface consistent with every touch so
far (its zero level set): a teacher that sees only the posterior can touch it in place of the
true object (:class:`policies.PosteriorLookahead`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..validation import points_array, positive_float, positive_int
from .kernel import VALUE, SquaredExponentialKernel
from .posterior import GPISPosterior

__all__ = ["PosteriorSamples"]


class PosteriorSamples:
    """``n_samples`` functions drawn from a :class:`GPISPosterior` (see the module docstring).

    The draw is fixed at construction (the posterior's queued adds are applied first); later
    updates of the posterior do not change it. All randomness comes from ``rng``.

    Parameters
    ----------
    posterior:
        The posterior to sample (its coordinates: normalised for an env's estimator).
    n_samples:
        Number of sample functions S.
    rng:
        ``numpy.random.Generator`` for the features, phases and noise.
    n_features:
        Random Fourier features per sample D (default 512).
    spread:
        Scale of each sample's deviation from the mean, ``f_s = mu + spread (f_s - mu)`` (default
        1, the posterior itself). It is the posterior of the same GP with its signal variance
        ``sigma_0^2`` and noise both scaled by ``spread^2``: the mean (Eq. 3.7) is unchanged and
        the covariance (Eq. 3.8) scales by ``spread^2``. A value calibrated on training objects
        corrects a posterior that is too wide or too narrow about where the surface is.
    """

    def __init__(
        self,
        posterior: GPISPosterior,
        n_samples: int,
        rng: np.random.Generator,
        *,
        n_features: int = 512,
        spread: float = 1.0,
    ) -> None:
        if not isinstance(posterior, GPISPosterior):
            raise TypeError(f"posterior must be a GPISPosterior, got {type(posterior).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.n_samples = positive_int(n_samples, "n_samples")
        self.n_features = positive_int(n_features, "n_features")
        self.spread = positive_float(spread, "spread")
        kern = posterior.kernel
        if type(kern) is not SquaredExponentialKernel:
            raise TypeError(
                "posterior samples are random Fourier features of the squared-exponential "
                f"kernel; the posterior's kernel is {type(kern).__name__}"
            )
        posterior.flush()
        self.posterior = posterior
        s, d = self.n_samples, self.n_features
        self.omega = rng.normal(size=(s, d, 3)) / kern.sigma_l  # (S, D, 3)
        self.phase = rng.uniform(0.0, 2.0 * np.pi, size=(s, d))  # (S, D)
        self.amplitude = kern.sigma_0 * np.sqrt(2.0 / d)
        n = posterior.n_observations
        self._n = n
        if n:
            xs, kinds = posterior._x[:n], posterior._kind[:n]
            g_rows = self._prior_rows(xs, kinds)  # (S, n)
            var = posterior._noise[:n] + posterior._jitter[:n]
            eps = rng.normal(size=(s, n)) * np.sqrt(var)[None, :]
            chol = posterior._chol[:n, :n]
            self._xs, self._kinds = xs.copy(), kinds.copy()
            self._beta = scipy.linalg.cho_solve(
                (chol, True), (g_rows + eps).T, check_finite=False
            )  # (n, S): Sigma^-1 (g_s(X) + eps_s)
        else:
            self._xs, self._kinds = np.zeros((0, 3)), np.zeros(0, dtype=np.int8)
            self._beta = np.zeros((0, s))
        self._prior = posterior.prior_mean
        self._alpha = posterior._dual_coef_vec().copy() if n else np.zeros(0)
        self._mean_grid = posterior.mean_grid() if posterior.grid is not None else None
        self._correction_grid: np.ndarray | None = None

    # ------------------------------------------------------------------ the prior sample
    def _prior_rows(self, xs: np.ndarray, kinds: np.ndarray) -> np.ndarray:
        """``g_s`` observed by each row: its value (kind 0) or gradient component (kind c+1)."""
        arg = np.matmul(self.omega, xs.T).transpose(0, 2, 1) + self.phase[:, None, :]  # (S, n, D)
        out = np.empty((self.n_samples, len(xs)))
        value = kinds == VALUE
        if np.any(value):
            out[:, value] = self.amplitude * np.cos(arg[:, value]).sum(axis=2)
        for c in (1, 2, 3):
            rows = kinds == c
            if np.any(rows):
                w = self.omega[:, None, :, c - 1]  # (S, 1, D)
                out[:, rows] = -self.amplitude * (w * np.sin(arg[:, rows])).sum(axis=2)
        return out

    def prior_at(self, points: np.ndarray) -> np.ndarray:
        """The prior samples ``g_s`` at ``points`` (p, 3): (S, p)."""
        pts = points_array(points, "points")
        arg = np.matmul(self.omega, pts.T).transpose(0, 2, 1) + self.phase[:, None, :]
        return self.amplitude * np.cos(arg).sum(axis=2)

    def prior_grid(self, samples: np.ndarray | None = None) -> np.ndarray:
        """The prior samples on the posterior's grid, (len(samples), G) in grid order."""
        grid = self._require_grid()
        idx = np.arange(self.n_samples) if samples is None else np.asarray(samples, np.int64)
        ax, ay, az = grid.axes
        om, ph = self.omega[idx], self.phase[idx]  # (s, D, 3), (s, D)
        ex = np.exp(1j * om[:, :, 0, None] * ax[None, None, :])  # (s, D, Rx)
        ey = np.exp(1j * om[:, :, 1, None] * ay[None, None, :])  # (s, D, Ry)
        ez = np.exp(1j * om[:, :, 2, None] * az[None, None, :])  # (s, D, Rz)
        exy = np.exp(1j * ph)[:, :, None, None] * ex[:, :, :, None] * ey[:, :, None, :]
        exy = exy.reshape(len(idx), self.n_features, -1)  # (s, D, Rx Ry)
        prod = np.matmul(exy.transpose(0, 2, 1), ez)  # (s, Rx Ry, Rz)
        return self.amplitude * prod.real.reshape(len(idx), -1)

    # ------------------------------------------------------------------ the samples
    def at(self, points: np.ndarray) -> np.ndarray:
        """The sample functions at ``points`` (p, 3): (S, p), with the posterior's own mean."""
        pts = points_array(points, "points")
        dev = self.prior_at(pts)
        mean = np.asarray(self._prior(pts), dtype=np.float64)
        if self._n:
            k = self.posterior._cov(pts, np.zeros(len(pts), np.int8), self._xs, self._kinds)
            mean = mean + k @ self._alpha
            dev -= (k @ self._beta).T
        return mean[None, :] + self.spread * dev

    def grid(self, samples: np.ndarray | None = None) -> np.ndarray:
        """The sample functions on the posterior's grid, (len(samples), G) in grid order
        (default every sample; ask for a few at a time to bound the memory)."""
        grid = self._require_grid()
        idx = np.arange(self.n_samples) if samples is None else np.asarray(samples, np.int64)
        dev = self.prior_grid(idx)
        if self._n:
            dev -= self._correction(idx)
        return (self._mean_grid.reshape(1, -1) + self.spread * dev).reshape(len(idx), grid.size)

    def _correction(self, idx: np.ndarray) -> np.ndarray:
        """``k(grid, X) beta_s`` for the samples ``idx``: one GEMM of the stored factors."""
        # Later rows appended to the posterior leave the factors of its first n rows as they are.
        return self.posterior._grid_combination(self._beta[:, idx], self._n)

    def _require_grid(self):
        grid = self.posterior.grid
        if grid is None:
            raise ValueError("PosteriorSamples.grid needs a posterior with a grid; use at(points)")
        return grid
