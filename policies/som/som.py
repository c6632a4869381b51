"""Batch-learning self-organising map (thesis Section 4.3, Eq. 4.1-4.4).

One batch iteration at time ``t``:

- competition (Eq. 4.1): ``beta_i = argmin_j ||psi_i - omega_j||``;
- cooperation (Eq. 4.2):
  ``h_{beta_i, j} = exp(-||omega_j - omega_{beta_i}||^2 / (2 sigma_h(t)^2))``;
- adaptation (Eq. 4.4): ``omega_j = sum_i h_{beta_i, j} psi_i / sum_i h_{beta_i, j}``;

with the schedule of Eq. 4.3, ``sigma_h(t) = sigma_h(0) exp(-(t - 1) / t_max)``, ``t = 1..t_max``.

Neighbourhood. Eq. 4.2 as written measures the neighbourhood between the neurons' *weight
vectors*, so the "map" has no lattice: nearby neurons in data space pull on each other and
``sigma_h`` is in data units (``neighbourhood="weights"``, the default). A classic Kohonen SOM
measures it between *lattice positions* (``neighbourhood="lattice"``): the neurons sit on a 1-D
chain or a 2-D grid (``lattice_shape``) and ``sigma_h`` is in grid steps. Both use Eq. 4.3 and 4.4.

Eq. 4.4 only needs, per neuron ``k``, the member count ``n_k`` and member sum ``S_k``:
``omega_j = sum_k h_kj S_k / sum_k h_kj n_k``, so one iteration costs ``O(N K d + K^2 d)``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator

from tactile_envs.validation import check_choice, check_data, positive_float, positive_int

from ._params import store_params
from .initialization import INIT_METHODS, initial_neurons

NEIGHBOURHOODS: tuple[str, ...] = ("weights", "lattice")


def sigma_h_schedule(sigma_h0: float, t: int, t_max: int) -> float:
    """Neighbourhood width of Eq. 4.3, ``sigma_h(t) = sigma_h(0) exp(-(t - 1) / t_max)``."""
    return float(sigma_h0 * np.exp(-(t - 1) / t_max))


def best_matching_units(X: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Winning neuron of every sample (Eq. 4.1) and the squared distance to it."""
    d2 = cdist(X, weights, "sqeuclidean")
    labels = np.argmin(d2, axis=1)
    return labels, d2[np.arange(X.shape[0]), labels]


def lattice_positions(n_neurons: int, lattice_shape: tuple[int, ...] | None) -> np.ndarray:
    """Grid coordinates of the neurons: a 1-D chain by default, or a ``(rows, cols)`` grid."""
    if lattice_shape is None:
        return np.arange(n_neurons, dtype=np.float64)[:, None]
    shape = tuple(int(s) for s in lattice_shape)
    if len(shape) not in (1, 2) or any(s < 1 for s in shape):
        raise ValueError(
            f"lattice_shape must be (n,) or (rows, cols) of positive ints, got {shape}"
        )
    if int(np.prod(shape)) != n_neurons:
        raise ValueError(
            f"lattice_shape {shape} holds {int(np.prod(shape))} neurons, but n_neurons={n_neurons}"
        )
    grids = np.meshgrid(*[np.arange(s) for s in shape], indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1).astype(np.float64)


def batch_som_update(
    X: np.ndarray,
    weights: np.ndarray,
    sigma_h: float,
    positions: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One batch iteration (Eq. 4.1, 4.2, 4.4); returns ``(new_weights, labels)``.

    ``positions`` is ``None`` for the weight-space neighbourhood of Eq. 4.2, else the neurons'
    lattice coordinates. A neuron that no sample reaches through ``h`` (all terms underflow) keeps
    its weight rather than becoming 0/0.
    """
    labels, _ = best_matching_units(X, weights)
    k = weights.shape[0]
    counts = np.bincount(labels, minlength=k).astype(np.float64)
    sums = np.zeros_like(weights)
    np.add.at(sums, labels, X)
    ref = weights if positions is None else positions
    h = np.exp(-cdist(ref, ref, "sqeuclidean") / (2.0 * sigma_h * sigma_h))  # h[k, j]
    num = h.T @ sums
    den = h.T @ counts
    new = weights.copy()
    ok = den > 0.0
    new[ok] = num[ok] / den[ok, None]
    return new, labels


def cluster_distortions(X: np.ndarray, weights: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Distortion of each cluster, Eq. 4.12: ``J_j = sum_i 1{beta_i = j} ||psi_i - omega_j||^2``."""
    d2 = np.sum((X - weights[labels]) ** 2, axis=1)
    return np.bincount(labels, weights=d2, minlength=weights.shape[0])


class NeuronMapMixin:
    """``predict``/``fit_predict``/``transform``/``score`` shared by every map with ``weights_``."""

    weights_: np.ndarray
    n_features_in_: int

    def _check_fitted(self, X: object) -> np.ndarray:
        if not hasattr(self, "weights_"):
            raise ValueError(f"this {type(self).__name__} is not fitted yet; call fit(X) first")
        X = check_data(X)
        if X.shape[1] != self.n_features_in_:
            raise ValueError(
                f"X has {X.shape[1]} features, but {type(self).__name__} was fitted with "
                f"{self.n_features_in_}"
            )
        return X

    def predict(self, X: object) -> np.ndarray:
        """Index of the winning neuron of every sample (Eq. 4.1)."""
        X = self._check_fitted(X)
        return best_matching_units(X, self.weights_)[0]

    def fit_predict(self, X: object, y: object = None) -> np.ndarray:
        """``fit(X)`` then the training labels."""
        return self.fit(X).labels_

    def transform(self, X: object) -> np.ndarray:
        """Euclidean distance of every sample to every neuron, shape ``(n_samples, n_neurons)``."""
        X = self._check_fitted(X)
        return cdist(X, self.weights_)

    def score(self, X: object, y: object = None) -> float:
        """Minus the total distortion (sum of Eq. 4.12 over the neurons), as ``KMeans.score``."""
        X = self._check_fitted(X)
        _, d2 = best_matching_units(X, self.weights_)
        return -float(d2.sum())


class BatchSOM(NeuronMapMixin, BaseEstimator):
    """Batch-learning SOM of thesis Section 4.3 (Eq. 4.1-4.4), a scikit-learn estimator.

    The constructor only stores the hyperparameters (``get_params`` / ``set_params`` /
    ``sklearn.base.clone`` come from ``BaseEstimator``); ``fit`` sets the trailing-underscore
    attributes.

    Parameters
    ----------
    n_neurons:
        Number of neurons ``K`` in the competitive layer.
    sigma_h0:
        Initial neighbourhood width ``sigma_h(0)`` of Eq. 4.3. ``None``: 0.1 x the data's RMS spread
        (``sqrt`` of the total variance) for ``neighbourhood="weights"``, 1 grid step for
        ``"lattice"``. The resolved value is ``sigma_h0_``.
    max_iter:
        ``t_max`` of Eq. 4.3: the number of batch iterations (fewer if converged earlier).
    neighbourhood:
        ``"weights"`` (Eq. 4.2 as written: distance between weight vectors) or ``"lattice"``
        (distance between lattice positions, a classic Kohonen map).
    lattice_shape:
        For ``"lattice"``: ``None`` (a 1-D chain) or ``(rows, cols)``, ``rows * cols ==
        n_neurons``.
    init:
        One of ``INIT_METHODS`` (default the proposed Gaussian-kernel method, Table 4.1) or an
        array of initial weights, shape ``(n_neurons, n_features)``.
    sigma_k:
        Kernel width of Eq. 4.6 for ``init="gaussian_kernel"``.
    tol:
        Stop once no weight moves more than ``tol`` (absolute, data units) in one iteration.
    random_state:
        Seed or Generator for the random initialisations.

    Attributes
    ----------
    cluster_centers_, weights_:
        The neurons' weight vectors ``omega_j``, shape ``(n_neurons, n_features)`` (same array).
    labels_:
        Winning neuron (Eq. 4.1) of every training sample after the last update.
    n_iter_:
        Batch iterations run.
    quantization_errors_:
        Mean quantisation error ``mean_i ||psi_i - omega_{beta_i}||`` after each iteration.
    distortions_:
        ``J_j`` of Eq. 4.12 per neuron at the end; ``inertia_`` is their sum.
    sigma_h0_:
        The ``sigma_h(0)`` used.
    """

    def __init__(
        self,
        n_neurons: int = 8,
        *,
        sigma_h0: float | None = None,
        max_iter: int = 50,
        neighbourhood: str = "weights",
        lattice_shape: tuple[int, ...] | None = None,
        init: str | np.ndarray = "gaussian_kernel",
        sigma_k: float = 1.0,
        tol: float = 1e-10,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        store_params(self, locals())

    def _initial_weights(self, X: np.ndarray, k: int) -> np.ndarray:
        if isinstance(self.init, str):
            check_choice(self.init, "init", INIT_METHODS)
            return initial_neurons(
                X, k, self.init, sigma_k=self.sigma_k, random_state=self.random_state
            )
        w = np.asarray(self.init, dtype=np.float64)
        if w.shape != (k, X.shape[1]):
            raise ValueError(
                f"init array must have shape (n_neurons, n_features) = {(k, X.shape[1])}, "
                f"got {w.shape}"
            )
        if not np.all(np.isfinite(w)):
            raise ValueError("init array contains NaN or infinite values")
        return w.copy()

    def _resolve_sigma(self, X: np.ndarray) -> float:
        if self.sigma_h0 is not None:
            return positive_float(self.sigma_h0, "sigma_h0")
        if self.neighbourhood == "lattice":
            return 1.0
        spread = float(np.sqrt(np.sum(np.var(X, axis=0))))
        return 0.1 * spread if spread > 0.0 else 1.0

    def fit(self, X: object, y: object = None) -> BatchSOM:
        """Initialise the neurons and run up to ``max_iter`` batch iterations (Eq. 4.1-4.4)."""
        X = check_data(X)
        k = positive_int(self.n_neurons, "n_neurons")
        if k > X.shape[0] and isinstance(self.init, str):
            raise ValueError(f"n_neurons={k} exceeds the number of samples ({X.shape[0]})")
        t_max = positive_int(self.max_iter, "max_iter")
        check_choice(self.neighbourhood, "neighbourhood", NEIGHBOURHOODS)
        tol = positive_float(self.tol, "tol", allow_zero=True)
        positions = (
            lattice_positions(k, self.lattice_shape) if self.neighbourhood == "lattice" else None
        )
        sigma0 = self._resolve_sigma(X)
        w = self._initial_weights(X, k)
        qe: list[float] = []
        n_iter = 0
        for t in range(1, t_max + 1):
            new, _ = batch_som_update(X, w, sigma_h_schedule(sigma0, t, t_max), positions)
            shift = float(np.max(np.abs(new - w)))
            w = new
            n_iter = t
            _, d2 = best_matching_units(X, w)
            qe.append(float(np.mean(np.sqrt(d2))))
            if shift <= tol:
                break
        labels, _ = best_matching_units(X, w)
        self.sigma_h0_ = sigma0
        self.weights_ = w
        self.cluster_centers_ = w
        self.labels_ = labels
        self.n_iter_ = n_iter
        self.quantization_errors_ = np.asarray(qe)
        self.distortions_ = cluster_distortions(X, w, labels)
        self.inertia_ = float(self.distortions_.sum())
        self.n_features_in_ = X.shape[1]
        return self
