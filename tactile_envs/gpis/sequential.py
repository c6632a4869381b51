"""Sequential Gaussian process regression of Section 3.4 and Appendix A (Eq. 3.26, 3.29, 3.30).

Adding the n-th sample ``x_n`` to ``X_{n-1}`` changes the conditional mean and variance at any
query point ``q`` by a rank-one correction that needs only quantities of the previous step:

* ``c(q) = Sigma(q, x_n | X_{n-1}) = k(q, x_n) - k(q, X_{n-1}) Sigma^-1 k(X_{n-1}, x_n)``,
* ``v_n = V(x_n | X_{n-1})`` (the denominator, "computed on the last step"),
* ``r_n = y_n - mu(x_n | X_{n-1})``;

``mu(q | X_n) = mu(q | X_{n-1}) + c(q) r_n / v_n``          (Eq. 3.26)
``V(q | X_n) = V(q | X_{n-1}) - c(q)^2 / v_n``               (Eq. 3.29)

Reading of Eq. (3.26): as printed it joins the two fractions with "+"; the derivation
(``E[x~_{n+1|n-1} | x~_{n|n-1}]`` for jointly Gaussian residuals) gives their *product*,
``c(q) / v_n * r_n``, which is what is implemented (and tested equal to the batch Eq. 3.7).

:class:`SequentialGPR` follows the thesis literally: it keeps ``Sigma_{X X}^-1`` and grows it by the
block (Schur-complement) inverse of Eq. (3.30), O(n^2) per sample. The Cholesky-append posterior
:class:`~tactile_envs.gpis.posterior.GPISPosterior` is the efficient, numerically stable form of the
same recursion: its new row of ``L^-1 K(X, grid)`` is ``c(q) / sqrt(v_n)`` and its new entry of
``w`` is ``r_n / sqrt(v_n)``, so it applies exactly these two updates.
"""

from __future__ import annotations

import numpy as np

from ..validation import finite_float, point_array, points_array
from .kernel import SquaredExponentialKernel

__all__ = ["SequentialGPR", "sequential_mean_update", "sequential_variance_update"]


def sequential_mean_update(
    mean_prev: np.ndarray, cov_new: np.ndarray, var_new: float, residual: float
) -> np.ndarray:
    """Eq. (3.26): ``mu(q|X_n) = mu(q|X_{n-1}) + Sigma(q, x_n|X_{n-1}) r_n / V(x_n|X_{n-1})``."""
    return mean_prev + cov_new * (residual / var_new)


def sequential_variance_update(
    var_prev: np.ndarray, cov_new: np.ndarray, var_new: float
) -> np.ndarray:
    """Eq. (3.29): ``V(q|X_n) = V(q|X_{n-1}) - Sigma(q, x_n|X_{n-1})^2 / V(x_n|X_{n-1})``."""
    return var_prev - cov_new * cov_new / var_new


class SequentialGPR:
    """Sequential GPR (Section 3.4) at fixed query points, zero prior mean as in Eq. (3.24).

    ``add(x, y)`` conditions on one noisy measurement (Eq. 3.3) and updates :attr:`mean` and
    :attr:`variance` (latent, Eq. 3.8) at ``query_points`` by Eq. (3.26) and (3.29); the inverse
    ``Sigma_XX^-1`` grows by the block inverse (Eq. 3.30), so no step refactorises.
    """

    def __init__(self, kernel: SquaredExponentialKernel, query_points: np.ndarray) -> None:
        if not isinstance(kernel, SquaredExponentialKernel):
            raise TypeError(
                f"kernel must be a SquaredExponentialKernel, got {type(kernel).__name__}"
            )
        self.kernel = kernel
        self.query_points = points_array(query_points, "query_points")
        m = len(self.query_points)
        self.mean = np.zeros(m)
        self.variance = np.full(m, kernel.signal_var)
        self.x = np.zeros((0, 3))
        self.y = np.zeros(0)
        self.k_inv = np.zeros((0, 0))
        self._k_qx = np.zeros((m, 0))
        self.denominators: list[float] = []

    @property
    def n_observations(self) -> int:
        """Number of samples conditioned on."""
        return len(self.y)

    def conditional(self, x: np.ndarray) -> tuple[float, float]:
        """Conditional mean and latent variance at ``x`` given the samples (Eq. 3.24/3.25)."""
        x = point_array(x, "x")[None, :]
        k_xx = self.kernel(x, self.x)[0]
        mu = float(k_xx @ (self.k_inv @ self.y))
        var = self.kernel.signal_var - float(k_xx @ self.k_inv @ k_xx)
        return mu, var

    def add(self, x: np.ndarray, y: float) -> None:
        """Condition on ``y = f(x) + eps``: Eq. (3.26), (3.29) and the Eq. (3.30) inverse update."""
        x = point_array(x, "x")
        y = finite_float(y, "y")
        kern = self.kernel
        k_xn = kern(self.x, x[None, :])[:, 0]  # k(X_{n-1}, x_n)
        b = self.k_inv @ k_xn  # Sigma^-1 k(X_{n-1}, x_n)
        # Denominator of Eq. (3.29): V(x_n | X_{n-1}) of the noisy measurement.
        v_n = kern.signal_var + kern.noise_var - float(k_xn @ b)
        r_n = y - float(b @ self.y)
        k_qn = kern(self.query_points, x[None, :])[:, 0]
        cov = k_qn - self._k_qx @ b  # Sigma(q, x_n | X_{n-1})
        self.mean = sequential_mean_update(self.mean, cov, v_n, r_n)
        self.variance = sequential_variance_update(self.variance, cov, v_n)
        # Eq. (3.30): grow the inverse by the Schur complement v_n (block inverse, O(n^2)).
        n = len(self.y)
        k_inv = np.empty((n + 1, n + 1))
        k_inv[:n, :n] = self.k_inv + np.outer(b, b) / v_n
        k_inv[:n, n] = -b / v_n
        k_inv[n, :n] = -b / v_n
        k_inv[n, n] = 1.0 / v_n
        self.k_inv = k_inv
        self.x = np.vstack([self.x, x[None, :]])
        self.y = np.append(self.y, y)
        self._k_qx = np.column_stack([self._k_qx, k_qn])
        self.denominators.append(v_n)
