"""Grasp-selection baselines with the codebook's ``select`` interface.

- :class:`KMeansCodebook`: a flat (one-step) k-means codebook over the whole record
  (scikit-learn ``KMeans``). ``init`` may be an array or ``"gaussian_kernel"``, which passes the
  proposed Table 4.1 initial neurons to ``KMeans`` as an array: a like-for-like baseline for the
  Gaussian-kernel initialisation and the multi-step structure.
- :class:`NearestNeighbourGrasp`: the training record of the same task whose object dims (and
  approach, when given) are nearest; no clustering at all.
- :class:`RandomCodebookGrasp`: a uniformly random grasp of the requested task from a pool (the
  training records or a codebook's representative grasps), seeded.

All rank by the same distance as :meth:`GraspCodebook.select`: the standardised psi^O distance
(field-group standardisation of :class:`~policies.som.records.StepScaler`), plus the chord between
approach directions when an approach is given (the flat baselines have no direction level). All
are scikit-learn estimators (``get_params`` / ``set_params`` / ``clone``); ``fit`` sets the
trailing-underscore attributes, among them the pool ``select`` ranks.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator
from sklearn.cluster import KMeans

from tactile_envs.validation import positive_int

from ._params import store_params
from .initialization import gaussian_kernel_init_indices
from .multistep import (
    GraspCandidate,
    GraspCodebook,
    check_approach,
    check_dims,
    query_task_code,
)
from .records import (
    DEFAULT_TASK_NAMES,
    FIELD_SLICES,
    GRASP_RECORD_DIM,
    STEP_FIELDS,
    GraspDataset,
    StepScaler,
    canonical_quaternion,
    check_records,
    field_columns,
)


def _records_of(records: object) -> np.ndarray:
    if isinstance(records, GraspDataset):
        return records.records
    if isinstance(records, GraspCodebook):
        return records.leaf_records
    return check_records(records)


class _FlatSelector(BaseEstimator):
    """Task filter + dims/approach ranking and ``select`` shared by the flat baselines.

    A subclass names the fitted pool of grasps it selects from (``_pool_attr``) and may override
    :meth:`_pick` (default: the nearest first).
    """

    _pool_attr: str = ""

    def select(
        self,
        task: object,
        object_dims: object,
        approach: object = None,
        n_candidates: int = 5,
    ) -> list[GraspCandidate]:
        """Grasps of the task from the fitted pool, ranked by dims distance (+ approach chord when
        given); ``distance`` is that value and ``leaf_index`` the pool row."""
        pool = getattr(self, self._pool_attr, None)
        if pool is None:
            raise ValueError(f"this {type(self).__name__} is not fitted yet; call fit first")
        n = positive_int(n_candidates, "n_candidates")
        kt, rows, dist = self._rank(pool, task, object_dims, approach)
        return [
            GraspCandidate(pool[rows[i]].copy(), float(dist[i]), kt, -1, int(rows[i]))
            for i in self._pick(dist, n)
        ]

    def _pick(self, dist: np.ndarray, n: int) -> np.ndarray:
        """Indices (into ``dist``) of the ``n`` candidates to return, in order."""
        return np.argsort(dist, kind="stable")[:n]

    def _fit_scaler(self, R: np.ndarray) -> None:
        self.dims_scaler_ = StepScaler(("object_dims",)).fit(R)

    def _rank(
        self,
        pool: np.ndarray,
        task: object,
        object_dims: object,
        approach: object,
    ) -> tuple[int, np.ndarray, np.ndarray]:
        code = query_task_code(task, self.task_names)
        dims = check_dims(object_dims)
        a = check_approach(approach)
        kt = int(np.argmax(code))
        rows = np.flatnonzero(np.argmax(pool[:, FIELD_SLICES["task"]], axis=1) == kt)
        if rows.size == 0:
            raise ValueError(f"no grasp of task {self.task_names[kt]!r} in this planner")
        rec_dims = self.dims_scaler_.transform(pool[rows])
        q = (dims - self.dims_scaler_.mean_) / self.dims_scaler_.scale_
        dist = np.linalg.norm(rec_dims - q, axis=1)
        if a is not None:
            dist = dist + cdist(a[None], pool[rows][:, FIELD_SLICES["approach"]])[0]
        return kt, rows, dist


class KMeansCodebook(_FlatSelector):
    """Flat k-means codebook of grasps (scikit-learn ``KMeans`` on the whole record).

    Features: task code and approach raw, psi^O/psi^R standardised per field group (as step 3 of
    the multi-step SOM). ``init``: ``"k-means++"``, ``"random"``, an array ``(n_clusters,
    n_features)`` in that feature space (see :meth:`features`), or ``"gaussian_kernel"`` (Table 4.1
    neurons with ``sigma_k``, passed to ``KMeans`` as an array).

    Attributes: ``cluster_centers_`` (feature space), ``leaf_records_`` (the centroids as grasp
    records: task rounded to one-hot, approach and quaternion renormalised), ``labels_``,
    ``n_iter_``, ``inertia_``. ``select`` ranks the centroids.
    """

    _pool_attr = "leaf_records_"

    def __init__(
        self,
        n_clusters: int = 16,
        *,
        init: str | np.ndarray = "k-means++",
        sigma_k: float = 1.0,
        n_init: int = 1,
        max_iter: int = 300,
        task_names: Sequence[str] = DEFAULT_TASK_NAMES,
        random_state: int | None = None,
    ) -> None:
        store_params(self, locals())

    def features(self, records: object) -> np.ndarray:
        """Feature rows of ``records`` (after ``fit``): task, approach, standardised psi^O/psi^R."""
        R = _records_of(records)
        return np.hstack(
            [
                R[:, FIELD_SLICES["task"]],
                R[:, FIELD_SLICES["approach"]],
                self.scaler_.transform(R),
            ]
        )

    def fit(self, records: object, y: object = None) -> KMeansCodebook:
        """Cluster the records with ``KMeans``."""
        R = _records_of(records)
        k = positive_int(self.n_clusters, "n_clusters")
        if k > R.shape[0]:
            raise ValueError(f"n_clusters={k} exceeds the number of records ({R.shape[0]})")
        self.scaler_ = StepScaler(STEP_FIELDS["object_kinematics"]).fit(R)
        self._fit_scaler(R)
        F = self.features(R)
        init = self.init
        n_init = self.n_init
        if isinstance(init, str) and init == "gaussian_kernel":
            init = F[gaussian_kernel_init_indices(F, k, self.sigma_k)]
        if not isinstance(init, str):
            init = np.asarray(init, dtype=np.float64)
            if init.shape != (k, F.shape[1]):
                raise ValueError(
                    f"init array must have shape (n_clusters, n_features) = {(k, F.shape[1])}, "
                    f"got {init.shape}"
                )
            n_init = 1
        elif init not in ("k-means++", "random"):
            raise ValueError(
                f"init must be 'k-means++', 'random', 'gaussian_kernel' or an array, got {init!r}"
            )
        km = KMeans(
            k, init=init, n_init=n_init, max_iter=self.max_iter, random_state=self.random_state
        ).fit(F)
        self.cluster_centers_ = km.cluster_centers_
        self.labels_ = km.labels_
        self.n_iter_ = int(km.n_iter_)
        self.inertia_ = float(km.inertia_)
        self.leaf_records_ = self._centroid_records(km.cluster_centers_)
        return self

    def _centroid_records(self, C: np.ndarray) -> np.ndarray:
        out = np.zeros((C.shape[0], GRASP_RECORD_DIM))
        nt = FIELD_SLICES["task"].stop
        code = np.zeros((C.shape[0], nt))
        code[np.arange(C.shape[0]), np.argmax(C[:, :nt], axis=1)] = 1.0
        out[:, FIELD_SLICES["task"]] = code
        a = C[:, nt : nt + 3]
        out[:, FIELD_SLICES["approach"]] = a / np.maximum(
            np.linalg.norm(a, axis=1, keepdims=True), 1e-12
        )
        out[:, field_columns(STEP_FIELDS["object_kinematics"])] = self.scaler_.inverse_transform(
            C[:, nt + 3 :]
        )
        q = FIELD_SLICES["hand_quaternion"]
        out[:, q] = canonical_quaternion(out[:, q])
        return out

    def predict(self, records: object) -> np.ndarray:
        """Nearest centroid of every record."""
        if not hasattr(self, "cluster_centers_"):
            raise ValueError("this KMeansCodebook is not fitted yet; call fit(records) first")
        return np.argmin(cdist(self.features(records), self.cluster_centers_), axis=1)


class NearestNeighbourGrasp(_FlatSelector):
    """Nearest-neighbour grasp over the raw training set (no clustering).

    ``select`` returns the training records of the requested task ranked by standardised dims
    distance (+ approach chord when given); ``leaf_index`` is the training row.
    """

    _pool_attr = "records_"

    def __init__(self, *, task_names: Sequence[str] = DEFAULT_TASK_NAMES) -> None:
        self.task_names = task_names

    def fit(self, records: object, y: object = None) -> NearestNeighbourGrasp:
        """Store the training records."""
        self.records_ = _records_of(records).copy()
        self._fit_scaler(self.records_)
        return self


class RandomCodebookGrasp(_FlatSelector):
    """Uniformly random grasps of the requested task from a pool, seeded.

    ``fit`` takes training records, a :class:`GraspDataset` or a :class:`GraspCodebook` (then the
    pool is its representative grasps). Each ``select`` call draws from the estimator's Generator,
    so a sequence of calls is reproducible under ``random_state``; ``distance`` is the dims
    distance of the drawn grasp.
    """

    _pool_attr = "pool_"

    def __init__(
        self,
        *,
        task_names: Sequence[str] = DEFAULT_TASK_NAMES,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.task_names = task_names
        self.random_state = random_state

    def fit(self, pool: object, y: object = None) -> RandomCodebookGrasp:
        """Set the pool of grasps and (re)seed the Generator."""
        self.pool_ = _records_of(pool).copy()
        self._fit_scaler(self.pool_)
        self.rng_ = np.random.default_rng(self.random_state)
        return self

    def reseed(self, key: int) -> None:
        """Draw the next grasps from a Generator of ``(random_state, key)``: e.g. one per trial,
        so the grasp drawn for a trial does not depend on the order or the process in which the
        trials are planned."""
        base = self.random_state if isinstance(self.random_state, int | np.integer) else 0
        self.rng_ = np.random.default_rng([int(base), int(key)])

    def _pick(self, dist: np.ndarray, n: int) -> np.ndarray:
        """``n`` distinct random candidates (all of them if fewer)."""
        return self.rng_.permutation(dist.size)[: min(n, dist.size)]
