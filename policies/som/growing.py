"""Growing batch SOMs: the proposed auto-growing algorithm (thesis Section 4.5.3, Table 4.2) and
the density-based growing method it is compared with in Section 4.7.2.

Both run the same outer loop. One *growing iteration* = ``n_batch_iter`` batch-SOM updates
(Eq. 4.1-4.4; "the selected centroids are refined by running through batch learning 3 times in each
iteration", Section 4.7.2) followed by at most the insertions/removals of the method's rule.

Proposed rule (Table 4.2), with ``d_i = ||psi_i - omega_{beta_i}||^2`` and ``J_j`` of Eq. 4.12:

- insert: a cluster with any ``d_i > iota_high`` gets its worst member ``psi_insert`` as a new
  neuron.
- remove: Table 4.2 line 5 as written removes a neuron whose members are all within ``iota_high``
  *and* ``J_j > iota_low``, i.e. the neurons that fit well but carry many points: that takes the
  growing away from the thresholds and never settles. Readings offered (``removal=``):

  * ``"redundant"`` (default): remove a neuron whose cluster is empty, or tight (``J_j < iota_low``)
    and redundant: each of its members is within ``iota_high`` of another neuron, so removing it
    cannot create a new insertion. Growing then terminates with every ``d_i <= iota_high``
    (tests/test_som_growing.py checks it).
  * ``"tight"``: remove a neuron whose cluster is empty or has ``J_j < iota_low``; it can
    oscillate (removal, then re-insertion) and stops at ``max_iter``.
  * ``"as_written"``: Table 4.2 literally.
  * ``"none"``: insert only.

Insertions per iteration (``insert=``): Section 4.7.2 reports 126 centroids after 128 iterations
and 51 after 57 from one starting neuron, i.e. about one insertion per iteration; inserting for
every violating cluster at once (the literal loop) would double the map each iteration. ``"one"``
(default): only the globally worst point is inserted; ``"all"``: one per violating cluster.
At most one removal happens per iteration in both modes (two redundant neurons may cover each
other).

Threshold metric (``threshold_metric=``): Table 4.2 writes the ``iota_high`` test on the squared
distance, but Table 4.4 reports a mean maximum distance of 0.1866 for ``iota_high = 0.2`` after 50
iterations of a run that converges in 57, and Table 4.3 0.3919 for ``iota_high = 0.3`` in a run that
needs 128: both fit a test on the Euclidean distance (below the threshold once converged, above it
before); a squared test would allow up to ``sqrt(0.2) = 0.447``. ``"euclidean"`` (default) tests
``||psi_i - omega_j|| > iota_high``; ``"squared"`` is Table 4.2 literally. ``iota_low`` is always
compared with ``J_j`` of Eq. 4.12 (a sum of squared distances).

Density-based rule (Section 2.4's [135], as Section 4.7.2 describes it: "insert a centroid in the
region with relative high data density and remove a centroid from the region with relative low data
density"): each iteration the neuron with the most members is split (a new neuron one standard
deviation along that cluster's principal axis), and the neuron with the fewest members is removed if
it holds fewer than ``removal_fraction`` x the mean cluster size. It has no accuracy target and runs
``max_iter`` iterations.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator

from tactile_envs.validation import check_choice, check_data, positive_float, positive_int

from ._params import store_params
from .initialization import INIT_METHODS, initial_neurons
from .som import (
    NeuronMapMixin,
    batch_som_update,
    best_matching_units,
    cluster_distortions,
    sigma_h_schedule,
)

REMOVAL_RULES: tuple[str, ...] = ("redundant", "tight", "as_written", "none")
INSERT_RULES: tuple[str, ...] = ("one", "all")
THRESHOLD_METRICS: tuple[str, ...] = ("euclidean", "squared")


class _GrowingBase(NeuronMapMixin, BaseEstimator):
    """Shared outer loop of the two growing SOMs (scikit-learn estimators: the constructor only
    stores the hyperparameters, ``fit`` sets the trailing-underscore attributes)."""

    def _refine(self, X: np.ndarray, w: np.ndarray, sigma0: float, n_batch: int) -> np.ndarray:
        for t in range(1, n_batch + 1):
            w, _ = batch_som_update(X, w, sigma_h_schedule(sigma0, t, n_batch))
        return w

    def _start(self, X: np.ndarray) -> np.ndarray:
        k0 = positive_int(self.n_initial, "n_initial")
        if isinstance(self.init, str):
            check_choice(self.init, "init", INIT_METHODS)
            if k0 > X.shape[0]:
                raise ValueError(f"n_initial={k0} exceeds the number of samples ({X.shape[0]})")
            return initial_neurons(
                X, k0, self.init, sigma_k=self.sigma_k, random_state=self.random_state
            )
        w = np.asarray(self.init, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != X.shape[1] or w.shape[0] < 1:
            raise ValueError(f"init array must have shape (n_neurons, {X.shape[1]}), got {w.shape}")
        return w.copy()

    def _finish(self, X: np.ndarray, w: np.ndarray) -> None:
        labels, d2 = best_matching_units(X, w)
        self.weights_ = w
        self.cluster_centers_ = w
        self.labels_ = labels
        self.n_neurons_ = w.shape[0]
        self.distortions_ = cluster_distortions(X, w, labels)
        self.inertia_ = float(self.distortions_.sum())
        self.max_distance_ = float(np.sqrt(d2.max()))
        self.n_features_in_ = X.shape[1]

    def _record(self, X: np.ndarray, w: np.ndarray, hist: dict[str, list[float]]) -> None:
        labels, d2 = best_matching_units(X, w)
        hist["n"].append(float(w.shape[0]))
        hist["J"].append(float(np.mean(cluster_distortions(X, w, labels))))
        hist["max"].append(float(np.sqrt(d2.max())))

    def _store_history(self, hist: dict[str, list[float]]) -> None:
        self.n_neurons_history_ = np.asarray(hist["n"], dtype=np.intp)
        self.mean_distortion_history_ = np.asarray(hist["J"])
        self.max_distance_history_ = np.asarray(hist["max"])


class AutoGrowingSOM(_GrowingBase):
    """Proposed auto-growing batch SOM (thesis Table 4.2; growing loop of Section 4.7.2).

    Parameters
    ----------
    iota_low, iota_high:
        Thresholds ``underline-iota`` (on ``J_j``, Eq. 4.12) and ``bar-iota`` (on every member's
        distance to its neuron, see ``threshold_metric``) of Table 4.2.
    max_iter:
        Maximum growing iterations; growing stops earlier when an iteration neither inserts nor
        removes (``converged_ = True``).
    n_batch_iter:
        Batch-SOM updates per growing iteration (3 in Section 4.7.2), each a full Eq. 4.3 schedule.
    sigma_h0:
        ``sigma_h(0)`` of Eq. 4.3 (weight-space neighbourhood, Eq. 4.2). ``None``: a quarter of the
        largest allowed distance, so that neighbouring neurons barely pull each other.
    n_initial:
        Neurons to start from (1 in the thesis), chosen by ``init``.
    init, sigma_k, random_state:
        Initialisation (default the Gaussian-kernel method, Table 4.1) or an initial weight array.
    removal, insert, threshold_metric:
        Readings of Table 4.2, see the module docstring.

    Attributes
    ----------
    cluster_centers_/weights_, labels_, n_neurons_, n_iter_, converged_, distortions_ (``J_j``),
    inertia_, max_distance_ (max Euclidean distance to the winning neuron), n_inserted_,
    n_removed_, and per-iteration ``n_neurons_history_``, ``mean_distortion_history_``,
    ``max_distance_history_`` (after each iteration's refinement, before its insert/remove).
    """

    def __init__(
        self,
        iota_low: float = 0.2,
        iota_high: float = 0.3,
        *,
        max_iter: int = 200,
        n_batch_iter: int = 3,
        sigma_h0: float | None = None,
        n_initial: int = 1,
        init: str | np.ndarray = "gaussian_kernel",
        sigma_k: float = 1.0,
        removal: str = "redundant",
        insert: str = "one",
        threshold_metric: str = "euclidean",
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        store_params(self, locals())

    def fit(self, X: object, y: object = None) -> AutoGrowingSOM:
        """Grow from ``n_initial`` neurons until Table 4.2 neither inserts nor removes."""
        X = check_data(X)
        lo = positive_float(self.iota_low, "iota_low", allow_zero=True)
        hi = positive_float(self.iota_high, "iota_high")
        max_iter = positive_int(self.max_iter, "max_iter")
        n_batch = positive_int(self.n_batch_iter, "n_batch_iter")
        removal = check_choice(self.removal, "removal", REMOVAL_RULES)
        insert = check_choice(self.insert, "insert", INSERT_RULES)
        metric = check_choice(self.threshold_metric, "threshold_metric", THRESHOLD_METRICS)
        hi = hi * hi if metric == "euclidean" else hi  # compare squared distances below
        sigma0 = (
            np.sqrt(hi) / 4.0
            if self.sigma_h0 is None
            else positive_float(self.sigma_h0, "sigma_h0")
        )
        w = self._start(X)
        hist: dict[str, list[float]] = {"n": [], "J": [], "max": []}
        converged = False
        n_ins = n_rem = 0
        it = 0
        while it < max_iter:
            it += 1
            w = self._refine(X, w, sigma0, n_batch)
            self._record(X, w, hist)
            w, ins, rem = self._grow_step(X, w, lo, hi, removal, insert)
            n_ins += ins
            n_rem += rem
            if ins == 0 and rem == 0:
                converged = True
                break
        self.sigma_h0_ = float(sigma0)
        self.n_iter_ = it
        self.converged_ = converged
        self.n_inserted_ = n_ins
        self.n_removed_ = n_rem
        self._store_history(hist)
        self._finish(X, w)
        return self

    @staticmethod
    def _grow_step(
        X: np.ndarray, w: np.ndarray, lo: float, hi: float, removal: str, insert: str
    ) -> tuple[np.ndarray, int, int]:
        """One application of Table 4.2; returns ``(weights, n_inserted, n_removed)``."""
        k = w.shape[0]
        d2all = cdist(X, w, "sqeuclidean")
        labels = np.argmin(d2all, axis=1)
        d2 = d2all[np.arange(X.shape[0]), labels]
        J = np.bincount(labels, weights=d2, minlength=k)
        counts = np.bincount(labels, minlength=k)
        worst = np.full(k, -np.inf)
        np.maximum.at(worst, labels, d2)
        violating = worst > hi
        new_rows: list[np.ndarray] = []
        if insert == "one":
            if violating.any():
                new_rows.append(X[int(np.argmax(d2))])
        else:
            for j in np.flatnonzero(violating):
                members = np.flatnonzero(labels == j)
                new_rows.append(X[members[int(np.argmax(d2[members]))]])
        # removal candidates among the non-violating clusters (the elseif of Table 4.2)
        remove = -1
        if removal != "none" and k > 1:
            empty = counts == 0
            if removal == "as_written":
                cand = ~violating & ~empty & (J > lo)
            elif removal == "tight":
                cand = ~violating & (empty | (J < lo))
            else:  # redundant
                second = d2all.copy()
                second[np.arange(X.shape[0]), labels] = np.inf
                second_best = second.min(axis=1)
                covered = np.ones(k, dtype=bool)
                np.logical_and.at(covered, labels, second_best <= hi)
                cand = ~violating & (empty | ((J < lo) & covered))
            if cand.any():
                # the emptiest / tightest candidate first
                idx = np.flatnonzero(cand)
                remove = int(idx[np.lexsort((J[idx], counts[idx]))[0]])
        if remove >= 0:
            w = np.delete(w, remove, axis=0)
        if new_rows:
            w = np.vstack([w, np.asarray(new_rows)])
        return w, len(new_rows), int(remove >= 0)


class DensityGrowingSOM(_GrowingBase):
    """Density-based growing batch SOM, the comparison method of thesis Section 4.7.2.

    Each growing iteration: ``n_batch_iter`` batch updates, then the neuron with the most members is
    split (a new neuron at ``omega_j + s_1 v_1``, ``v_1`` and ``s_1^2`` the leading principal axis
    and variance of its members), and the neuron with the fewest members is removed when it holds
    fewer than ``removal_fraction`` x the mean number of members per neuron. Runs ``max_iter``
    iterations (it has no accuracy target). Parameters and attributes as :class:`AutoGrowingSOM`.
    """

    def __init__(
        self,
        max_iter: int = 50,
        *,
        n_batch_iter: int = 3,
        sigma_h0: float = 0.1,
        removal_fraction: float = 0.25,
        n_initial: int = 1,
        init: str | np.ndarray = "gaussian_kernel",
        sigma_k: float = 1.0,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        store_params(self, locals())

    def fit(self, X: object, y: object = None) -> DensityGrowingSOM:
        """Grow for ``max_iter`` iterations by the density rule."""
        X = check_data(X)
        max_iter = positive_int(self.max_iter, "max_iter")
        n_batch = positive_int(self.n_batch_iter, "n_batch_iter")
        sigma0 = positive_float(self.sigma_h0, "sigma_h0")
        frac = positive_float(self.removal_fraction, "removal_fraction", allow_zero=True)
        w = self._start(X)
        hist: dict[str, list[float]] = {"n": [], "J": [], "max": []}
        n_ins = n_rem = 0
        for _ in range(max_iter):
            w = self._refine(X, w, sigma0, n_batch)
            self._record(X, w, hist)
            labels, _ = best_matching_units(X, w)
            counts = np.bincount(labels, minlength=w.shape[0])
            new_row = None
            dense = int(np.argmax(counts))
            members = X[labels == dense]
            if members.shape[0] >= 2:
                centred = members - members.mean(axis=0)
                _, s, vt = np.linalg.svd(centred, full_matrices=False)
                spread = s[0] / np.sqrt(members.shape[0])
                if spread > 0.0:
                    new_row = w[dense] + spread * vt[0]
            if w.shape[0] > 1:
                sparse = int(np.argmin(counts))
                if sparse != dense and counts[sparse] < frac * counts.mean():
                    w = np.delete(w, sparse, axis=0)
                    n_rem += 1
            if new_row is not None:
                w = np.vstack([w, new_row])
                n_ins += 1
        self.sigma_h0_ = sigma0
        self.n_iter_ = max_iter
        self.converged_ = False
        self.n_inserted_ = n_ins
        self.n_removed_ = n_rem
        self._store_history(hist)
        self._finish(X, w)
        return self
