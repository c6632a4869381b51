"""Multi-step clustering of grasp records into a codebook (thesis Sections 4.5.2-4.6, Fig. 4.3-4.4).

Three connected batch SOMs (Fig. 4.3):

1. task: the records' task codes psi^T into ``K_t`` neurons, ``K_t`` = number of distinct tasks;
2. approach direction: each task group's psi^D into ``K_d`` neurons, first ``K_d = ceil(log2 N_kt)``
   by the 2^K rule (Eq. 4.9/4.10; the thesis writes ``log``, but ``2^K >= N`` needs base 2), then
   adjusted by auto-growing (Table 4.2, :class:`~policies.som.growing.AutoGrowingSOM`);
3. object dims + hand kinematics: each direction group's (psi^O, psi^R), standardised per field
   group (:class:`~policies.som.records.StepScaler`), again ``ceil(log2 N)`` neurons, then
   auto-growing.

Every leaf is a centroid of connected neurons ``(omega^T_kt, omega^D_kt,kd, omega^OR_kt,kd,kor)``
(Eq. 4.11); :class:`GraspCodebook` holds them with their parent links and one representative grasp
record per leaf. Initial neurons come from the Gaussian-kernel method (Table 4.1). ``K`` is capped
by the number of distinct rows (a SOM cannot place more neurons than there are distinct data).

Selection for a novel object (Section 4.6.1, Fig. 4.4): the nearest task neuron, then the nearest
approach-direction neuron(s) (all of them when no approach is given), then the leaves ranked by the
distance of their psi^O part to the novel dims ("omega^O will be used as a decision to determine a
suitable grasp", Section 4.5.2).

Update (Section 4.6.2): :meth:`MultiStepSOM.update` adds the executed record on success, or the
record a caller-supplied demonstrator returns on failure, and refits only the task branch the record
belongs to, warm-started from its current neurons.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator

from tactile_envs.io import GRASP_CODEBOOK_KIND
from tactile_envs.validation import check_choice, positive_float, positive_int

from ._io import atomic_save_npz, load_versioned_npz
from ._params import store_params
from .growing import AutoGrowingSOM
from .initialization import gaussian_kernel_init_indices
from .records import (
    DEFAULT_TASK_NAMES,
    FIELD_SLICES,
    GRASP_RECORD_DIM,
    GRASP_RECORD_FIELDS,
    STEP_FIELDS,
    GraspDataset,
    StepScaler,
    canonical_quaternion,
    check_records,
    field_columns,
    task_one_hot,
)
from .som import BatchSOM

CODEBOOK_KIND = GRASP_CODEBOOK_KIND
CODEBOOK_VERSION = 1
REPRESENTATIVES: tuple[str, ...] = ("centroid", "medoid")


def two_k_rule(n: int) -> int:
    """Clusters by the 2^K rule (Eq. 4.9/4.10): the least ``K >= 1`` with ``2^K >= n``."""
    n = positive_int(n, "n")
    return max(1, math.ceil(math.log2(n)))


def _n_distinct(X: np.ndarray, decimals: int = 9) -> int:
    return int(np.unique(np.round(X, decimals), axis=0).shape[0])


@dataclass(frozen=True)
class GraspCandidate:
    """One ranked grasp from a codebook or baseline ``select``.

    ``record`` is the representative grasp psi (25 numbers, :data:`GRASP_RECORD_FIELDS`);
    ``distance`` the ranking distance (lower is better); ``task_index`` / ``direction_index`` /
    ``leaf_index`` locate it in the planner (-1 where the planner has no such level).
    """

    record: np.ndarray
    distance: float
    task_index: int
    direction_index: int
    leaf_index: int

    def fields(self) -> dict[str, np.ndarray]:
        """The record split into named fields."""
        return {name: self.record[FIELD_SLICES[name]].copy() for name, _ in GRASP_RECORD_FIELDS}


def query_task_code(task: object, task_names: Sequence[str]) -> np.ndarray:
    """One-hot code for a task index, name or one-hot vector."""
    if isinstance(task, str | int | np.integer) and not isinstance(task, bool):
        return task_one_hot(task, task_names)
    code = np.asarray(task, dtype=np.float64).reshape(-1)
    if code.shape != (len(task_names),) or not np.all(np.isfinite(code)):
        raise ValueError(
            f"task must be an index, a name in {tuple(task_names)} or a one-hot vector of length "
            f"{len(task_names)}, got {task!r}"
        )
    return code


def check_dims(object_dims: object) -> np.ndarray:
    """Novel-object dims (length, width, height) in metres as a positive 3-vector."""
    try:
        d = np.asarray(object_dims, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError(f"object_dims must be 3 numbers (metres), got {object_dims!r}") from None
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.any(d <= 0.0):
        raise ValueError(f"object_dims must be 3 positive lengths in metres, got {object_dims!r}")
    return d


def check_approach(approach: object) -> np.ndarray | None:
    """A unit approach direction, or None."""
    if approach is None:
        return None
    a = np.asarray(approach, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise ValueError(f"approach must be a non-zero 3-vector or None, got {approach!r}")
    return a / np.linalg.norm(a)


class GraspCodebook:
    """Codebook of connected neurons (Eq. 4.11) with representative grasps, built by MultiStepSOM.

    Attributes (``K_t`` tasks, ``K_d`` directions over all tasks, ``K_l`` leaves over all
    directions): ``task_weights`` ``(K_t, 2)``; ``direction_weights`` ``(K_d, 3)`` with
    ``direction_parent`` (task index); ``leaf_weights`` ``(K_l, F)`` in the standardised step-3
    space of ``scaler`` with ``leaf_parent`` (direction index); ``leaf_records`` ``(K_l, 25)``, the
    representative grasp psi of every leaf; ``leaf_counts`` (training records per leaf);
    ``training_records`` and ``training_leaf`` (the data and their leaf), ``task_names``,
    ``params`` (the MultiStepSOM hyperparameters).
    """

    def __init__(
        self,
        *,
        task_weights: np.ndarray,
        direction_weights: np.ndarray,
        direction_parent: np.ndarray,
        leaf_weights: np.ndarray,
        leaf_parent: np.ndarray,
        leaf_records: np.ndarray,
        leaf_counts: np.ndarray,
        scaler: StepScaler,
        training_records: np.ndarray,
        training_leaf: np.ndarray,
        task_names: Sequence[str] = DEFAULT_TASK_NAMES,
        params: dict | None = None,
    ) -> None:
        self.task_weights = np.asarray(task_weights, dtype=np.float64)
        self.direction_weights = np.asarray(direction_weights, dtype=np.float64)
        self.direction_parent = np.asarray(direction_parent, dtype=np.intp)
        self.leaf_weights = np.asarray(leaf_weights, dtype=np.float64)
        self.leaf_parent = np.asarray(leaf_parent, dtype=np.intp)
        self.leaf_records = check_records(leaf_records, "leaf_records")
        self.leaf_counts = np.asarray(leaf_counts, dtype=np.intp)
        self.scaler = scaler
        self.training_records = check_records(training_records, "training_records")
        self.training_leaf = np.asarray(training_leaf, dtype=np.intp)
        self.task_names = tuple(str(t) for t in task_names)
        self.params = dict(params or {})
        self._validate()

    def _validate(self) -> None:
        kt, kd, kl = len(self.task_weights), len(self.direction_weights), len(self.leaf_weights)
        problems = []
        if self.task_weights.shape != (kt, 2) or kt < 1:
            problems.append(f"task_weights shape {self.task_weights.shape}, expected (K_t, 2)")
        if self.direction_weights.shape != (kd, 3) or kd < 1:
            problems.append(f"direction_weights shape {self.direction_weights.shape}")
        if self.direction_parent.shape != (kd,) or np.any(
            (self.direction_parent < 0) | (self.direction_parent >= kt)
        ):
            problems.append("direction_parent must index task_weights")
        if self.leaf_parent.shape != (kl,) or np.any(
            (self.leaf_parent < 0) | (self.leaf_parent >= kd)
        ):
            problems.append("leaf_parent must index direction_weights")
        if self.leaf_weights.ndim != 2 or self.leaf_weights.shape[1] != self.scaler.columns_.size:
            problems.append(
                f"leaf_weights shape {self.leaf_weights.shape} does not match the step-3 scaler "
                f"({self.scaler.columns_.size} features)"
            )
        if self.leaf_records.shape[0] != kl or self.leaf_counts.shape != (kl,):
            problems.append("leaf_records / leaf_counts must have one row per leaf")
        if self.training_leaf.shape != (self.training_records.shape[0],) or np.any(
            (self.training_leaf < 0) | (self.training_leaf >= kl)
        ):
            problems.append("training_leaf must index the leaves, one per training record")
        if problems:
            raise ValueError("inconsistent GraspCodebook: " + "; ".join(problems))

    @property
    def n_leaves(self) -> int:
        """Number of representative grasps (leaves)."""
        return int(self.leaf_weights.shape[0])

    def leaf_task(self) -> np.ndarray:
        """Task index of every leaf."""
        return self.direction_parent[self.leaf_parent]

    # -- routing and selection -------------------------------------------------------------
    def task_index(self, code: np.ndarray) -> int:
        """Step 1 of Fig. 4.4: the task neuron of a one-hot code; ValueError if no neuron has it."""
        d = cdist(np.asarray(code, dtype=np.float64)[None], self.task_weights)[0]
        kt = int(np.argmin(d))
        if d[kt] > 0.5:  # distinct one-hot codes are sqrt(2) apart
            raise ValueError(
                f"no grasps for task code {np.asarray(code).tolist()} in this codebook; it "
                f"was trained on {np.round(self.task_weights, 3).tolist()}"
            )
        return kt

    def route(self, record: object) -> tuple[int, int, int]:
        """Descend the three steps with a full record: ``(task, direction, leaf)`` indices."""
        rec = check_records(record, "record")[0]
        kt = int(np.argmin(cdist(rec[None, FIELD_SLICES["task"]], self.task_weights)[0]))
        dirs = np.flatnonzero(self.direction_parent == kt)
        dd = cdist(rec[None, FIELD_SLICES["approach"]], self.direction_weights[dirs])[0]
        kd = int(dirs[np.argmin(dd)])
        leaves = np.flatnonzero(self.leaf_parent == kd)
        f = self.scaler.transform(rec)
        kl = int(leaves[np.argmin(cdist(f, self.leaf_weights[leaves])[0])])
        return kt, kd, kl

    def select(
        self,
        task: object,
        object_dims: object,
        approach: object = None,
        n_candidates: int = 5,
        n_directions: int = 1,
    ) -> list[GraspCandidate]:
        """Ranked candidate grasps for a novel object (Section 4.6.1, Fig. 4.4).

        ``task``: index, name or one-hot; ``object_dims``: (L, W, H) metres; ``approach``: a
        preferred approach direction (the ``n_directions`` nearest direction neurons are searched)
        or None (every direction of the task). Leaves are ranked by the distance of their psi^O
        part to the novel dims in the standardised step-3 space; ``distance`` is that value.
        """
        code = query_task_code(task, self.task_names)
        dims = check_dims(object_dims)
        a = check_approach(approach)
        n_candidates = positive_int(n_candidates, "n_candidates")
        n_directions = positive_int(n_directions, "n_directions")
        kt = self.task_index(code)
        dirs = np.flatnonzero(self.direction_parent == kt)
        if a is not None:
            order = np.argsort(cdist(a[None], self.direction_weights[dirs])[0], kind="stable")
            dirs = dirs[order[:n_directions]]
        leaves = np.flatnonzero(np.isin(self.leaf_parent, dirs))
        dist = self._dims_distance(dims, leaves)
        order = np.argsort(dist, kind="stable")[:n_candidates]
        return [
            GraspCandidate(
                record=self.leaf_records[leaves[i]].copy(),
                distance=float(dist[i]),
                task_index=kt,
                direction_index=int(self.leaf_parent[leaves[i]]),
                leaf_index=int(leaves[i]),
            )
            for i in order
        ]

    def _dims_distance(self, dims: np.ndarray, leaves: np.ndarray) -> np.ndarray:
        sc = self.scaler
        n = FIELD_SLICES["object_dims"].stop - FIELD_SLICES["object_dims"].start
        pos = list(sc.fields).index("object_dims")
        start = sum(FIELD_SLICES[f].stop - FIELD_SLICES[f].start for f in sc.fields[:pos])
        cols = slice(start, start + n)
        q = (dims - sc.mean_[cols]) / sc.scale_[cols] * sc.weight_[cols]
        return np.linalg.norm(self.leaf_weights[leaves][:, cols] - q, axis=1)

    # -- persistence ---------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the codebook atomically to a versioned ``.npz`` (schema ``CODEBOOK_VERSION``)."""
        header = {
            "kind": CODEBOOK_KIND,
            "schema_version": CODEBOOK_VERSION,
            "fields": [list(f) for f in GRASP_RECORD_FIELDS],
            "step3_fields": list(self.scaler.fields),
            "task_names": list(self.task_names),
            "params": self.params,
        }
        arrays = {
            "task_weights": self.task_weights,
            "direction_weights": self.direction_weights,
            "direction_parent": self.direction_parent,
            "leaf_weights": self.leaf_weights,
            "leaf_parent": self.leaf_parent,
            "leaf_records": self.leaf_records,
            "leaf_counts": self.leaf_counts,
            "training_records": self.training_records,
            "training_leaf": self.training_leaf,
            **{f"scaler_{k}": v for k, v in self.scaler.state().items()},
        }
        return atomic_save_npz(path, header, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> GraspCodebook:
        """Read a codebook written by :meth:`save`; errors name the file and the problem."""
        required = (
            "task_weights",
            "direction_weights",
            "direction_parent",
            "leaf_weights",
            "leaf_parent",
            "leaf_records",
            "leaf_counts",
            "training_records",
            "training_leaf",
            "scaler_mean",
            "scaler_scale",
            "scaler_weight",
        )
        header, a = load_versioned_npz(path, CODEBOOK_KIND, CODEBOOK_VERSION, required)
        fields = [tuple(f) for f in header.get("fields", [])]
        if fields != [tuple(f) for f in GRASP_RECORD_FIELDS]:
            raise ValueError(
                f"{str(path)!r}: record fields {fields} differ from this code's "
                f"{GRASP_RECORD_FIELDS}"
            )
        try:
            scaler = StepScaler.from_state(
                tuple(header["step3_fields"]),
                {k: a[f"scaler_{k}"] for k in ("mean", "scale", "weight")},
            )
            return cls(
                task_weights=a["task_weights"],
                direction_weights=a["direction_weights"],
                direction_parent=a["direction_parent"],
                leaf_weights=a["leaf_weights"],
                leaf_parent=a["leaf_parent"],
                leaf_records=a["leaf_records"],
                leaf_counts=a["leaf_counts"],
                scaler=scaler,
                training_records=a["training_records"],
                training_leaf=a["training_leaf"],
                task_names=tuple(header.get("task_names", DEFAULT_TASK_NAMES)),
                params=dict(header.get("params", {})),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{str(path)!r}: malformed grasp codebook ({exc})") from None


@dataclass(frozen=True)
class UpdateResult:
    """What :meth:`MultiStepSOM.update` did: the record added, whether it came from a success or
    the demonstrator, the task branch refitted, and the leaves before and after."""

    added_record: np.ndarray
    success: bool
    task_index: int
    n_leaves_before: int
    n_leaves_after: int


def novel_grasp_record(
    candidate: GraspCandidate | np.ndarray,
    object_dims: object,
    *,
    task: object = None,
    approach: object = None,
    task_names: Sequence[str] = DEFAULT_TASK_NAMES,
) -> np.ndarray:
    """The record of executing ``candidate`` on a novel object: its kinematics psi^R with the novel
    object's dims psi^O (and the query's task / approach when given), i.e. Psi_novel (Eq. 4.13)
    completed with the executed grasp, as Section 4.6.2 stores after a success."""
    rec = candidate.record if isinstance(candidate, GraspCandidate) else candidate
    rec = check_records(rec, "candidate record")[0].copy()
    rec[FIELD_SLICES["object_dims"]] = check_dims(object_dims)
    if task is not None:
        rec[FIELD_SLICES["task"]] = query_task_code(task, task_names)
    a = check_approach(approach)
    if a is not None:
        rec[FIELD_SLICES["approach"]] = a
    return rec


class MultiStepSOM(BaseEstimator):
    """Multi-step batch-SOM clustering of grasp records into a :class:`GraspCodebook`.

    Parameters
    ----------
    sigma_k:
        Kernel width of the Gaussian-kernel initialisation (Eq. 4.6; 1 in Section 4.7.3).
    max_iter:
        Batch iterations ``t_max`` of the step-1 SOM and of the SOMs used when ``growing=False``.
    growing:
        Adjust ``K_d`` and ``K_or`` by auto-growing (Table 4.2) after the 2^K start.
    iota_direction, iota_leaf:
        ``(iota_low, iota_high)`` of Table 4.2 for step 2 (unit approach vectors: 0.35 is a chord of
        about 20 degrees) and step 3 (standardised: each field group has unit total variance;
        (0.1, 0.5) turns the 576 grasps of ``synthetic_grasp_dataset(rng, 36)`` into about 230
        leaves, near the thesis's 200 representative grasps from 576, Section 4.7.3).
    growing_max_iter, n_batch_iter:
        Growing iterations and batch updates per growing iteration.
    sigma_h0:
        ``sigma_h(0)`` for the weight-space neighbourhood (Eq. 4.2, 4.3) in each step's units; None:
        the estimators' defaults (a quarter of ``iota_high`` while growing).
    field_weights:
        Optional per-field weights for step 3 (:class:`~policies.som.records.StepScaler`).
    representative:
        ``"centroid"``: a leaf's grasp is its neurons (task, approach, un-standardised psi^O/psi^R,
        quaternion renormalised), as Eq. 4.11; ``"medoid"``: the training record nearest the leaf
        neuron (an executed grasp).
    task_names:
        Task names in one-hot order.
    random_state:
        Unused by the deterministic Gaussian-kernel method; kept for API symmetry.

    Attributes
    ----------
    codebook_ (:class:`GraspCodebook`), task_names_, labels_ (leaf of each training record),
    task_labels_, direction_labels_, n_leaves_, n_updates_; the state the update refits from:
    records_ (the training records so far), scaler_ (step 3), task_weights_ (step-1 neurons),
    branches_ (per task: its direction neurons and the leaf neurons of each direction).

    A scikit-learn estimator: the constructor only stores the hyperparameters, so
    ``get_params`` / ``set_params`` / ``sklearn.base.clone`` work.
    """

    def __init__(
        self,
        *,
        sigma_k: float = 1.0,
        max_iter: int = 20,
        growing: bool = True,
        iota_direction: tuple[float, float] = (0.05, 0.35),
        iota_leaf: tuple[float, float] = (0.1, 0.5),
        growing_max_iter: int = 200,
        n_batch_iter: int = 3,
        sigma_h0: float | None = None,
        field_weights: dict[str, float] | None = None,
        representative: str = "centroid",
        task_names: Sequence[str] = DEFAULT_TASK_NAMES,
        random_state: int | None = None,
    ) -> None:
        store_params(self, locals())

    # -- fitting -----------------------------------------------------------------------------
    def _check_params(self) -> None:
        positive_float(self.sigma_k, "sigma_k")
        positive_int(self.max_iter, "max_iter")
        positive_int(self.growing_max_iter, "growing_max_iter")
        positive_int(self.n_batch_iter, "n_batch_iter")
        check_choice(self.representative, "representative", REPRESENTATIVES)
        for name in ("iota_direction", "iota_leaf"):
            val = getattr(self, name)
            if not (isinstance(val, tuple | list) and len(val) == 2):
                raise ValueError(f"{name} must be (iota_low, iota_high), got {val!r}")
            positive_float(val[0], f"{name}[0]", allow_zero=True)
            positive_float(val[1], f"{name}[1]")
        if self.sigma_h0 is not None:
            positive_float(self.sigma_h0, "sigma_h0")

    def _cluster(
        self, X: np.ndarray, iota: tuple[float, float], warm: np.ndarray | None
    ) -> np.ndarray:
        """Neurons of one step-2/3 group: 2^K start (or ``warm``), then growing or a batch SOM."""
        n = X.shape[0]
        k = min(two_k_rule(n), _n_distinct(X))
        if warm is not None and warm.shape[0] >= 1:
            init = warm
        else:
            init = X[gaussian_kernel_init_indices(X, k, self.sigma_k)]
        if self.growing:
            som = AutoGrowingSOM(
                iota[0],
                iota[1],
                max_iter=self.growing_max_iter,
                n_batch_iter=self.n_batch_iter,
                sigma_h0=self.sigma_h0,
                init=init,
            ).fit(X)
        else:
            som = BatchSOM(
                init.shape[0],
                init=init,
                max_iter=self.max_iter,
                sigma_h0=self.sigma_h0,
            ).fit(X)
        w = som.weights_
        # drop neurons that won no sample: they carry no grasp
        used = np.unique(som.labels_)
        return w[used]

    def _fit_branch(self, R: np.ndarray, warm: dict | None) -> tuple[np.ndarray, list[np.ndarray]]:
        """Steps 2 and 3 for one task branch: direction neurons and the leaf neurons of each."""
        A = R[:, FIELD_SLICES["approach"]]
        dirs = self._cluster(A, self.iota_direction, None if warm is None else warm["dirs"])
        dlab = np.argmin(cdist(A, dirs), axis=1)
        leaves: list[np.ndarray] = []
        F = self.scaler_.transform(R)
        keep = []
        for d in range(dirs.shape[0]):
            members = dlab == d
            if not members.any():
                continue
            keep.append(d)
            w0 = None
            if warm is not None:
                old = int(np.argmin(cdist(dirs[d][None], warm["dirs"])[0]))
                w0 = warm["leaves"][old]
            leaves.append(self._cluster(F[members], self.iota_leaf, w0))
        return dirs[keep], leaves

    def fit(self, records: object, y: object = None) -> MultiStepSOM:
        """Build the codebook from grasp records ``(n, 25)`` or a :class:`GraspDataset`."""
        self._check_params()
        R = records.records if isinstance(records, GraspDataset) else check_records(records)
        self.task_names_ = (
            records.task_names if isinstance(records, GraspDataset) else tuple(self.task_names)
        )
        T = R[:, FIELD_SLICES["task"]]
        k_t = _n_distinct(T)
        task_som = BatchSOM(
            k_t, init="gaussian_kernel", sigma_k=self.sigma_k, max_iter=self.max_iter, sigma_h0=0.1
        ).fit(T)
        self.scaler_ = StepScaler(
            STEP_FIELDS["object_kinematics"], field_weights=self.field_weights
        ).fit(R)
        self.task_weights_ = task_som.weights_
        tlab = task_som.labels_
        self.branches_ = []
        for kt in range(k_t):
            self.branches_.append(self._fit_branch(R[tlab == kt], None))
        self.records_ = R
        self.n_updates_ = 0
        self._build_codebook()
        return self

    def _build_codebook(self) -> None:
        R = self.records_
        dir_w, dir_p, leaf_w, leaf_p = [], [], [], []
        for kt, (dirs, leaves) in enumerate(self.branches_):
            for d in range(dirs.shape[0]):
                dir_p.append(kt)
                dir_w.append(dirs[d])
                for w in leaves[d]:
                    leaf_w.append(w)
                    leaf_p.append(len(dir_w) - 1)
        dir_w = np.asarray(dir_w)
        dir_p = np.asarray(dir_p, dtype=np.intp)
        leaf_w = np.asarray(leaf_w)
        leaf_p = np.asarray(leaf_p, dtype=np.intp)
        # route every training record down the tree (Fig. 4.4 with the full record)
        tlab = np.argmin(cdist(R[:, FIELD_SLICES["task"]], self.task_weights_), axis=1)
        F = self.scaler_.transform(R)
        A = R[:, FIELD_SLICES["approach"]]
        dlab = np.empty(R.shape[0], dtype=np.intp)
        llab = np.empty(R.shape[0], dtype=np.intp)
        for kt in range(self.task_weights_.shape[0]):
            rows = np.flatnonzero(tlab == kt)
            dirs = np.flatnonzero(dir_p == kt)
            if rows.size == 0:
                continue
            dlab[rows] = dirs[np.argmin(cdist(A[rows], dir_w[dirs]), axis=1)]
        for kd in np.unique(dlab):
            rows = np.flatnonzero(dlab == kd)
            leaves = np.flatnonzero(leaf_p == kd)
            llab[rows] = leaves[np.argmin(cdist(F[rows], leaf_w[leaves]), axis=1)]
        counts = np.bincount(llab, minlength=leaf_w.shape[0])
        leaf_records = np.empty((leaf_w.shape[0], GRASP_RECORD_DIM))
        cols = field_columns(STEP_FIELDS["object_kinematics"])
        q = FIELD_SLICES["hand_quaternion"]
        for j in range(leaf_w.shape[0]):
            if self.representative == "medoid" and counts[j] > 0:
                rows = np.flatnonzero(llab == j)
                best = rows[np.argmin(cdist(leaf_w[j][None], F[rows])[0])]
                leaf_records[j] = R[best]
                continue
            rec = np.zeros(GRASP_RECORD_DIM)
            kd = leaf_p[j]
            rec[FIELD_SLICES["task"]] = np.round(self.task_weights_[dir_p[kd]], 12)
            a = dir_w[kd]
            rec[FIELD_SLICES["approach"]] = a / max(np.linalg.norm(a), 1e-12)
            rec[cols] = self.scaler_.inverse_transform(leaf_w[j])
            rec[q] = canonical_quaternion(rec[q])
            leaf_records[j] = rec
        self.codebook_ = GraspCodebook(
            task_weights=self.task_weights_,
            direction_weights=dir_w,
            direction_parent=dir_p,
            leaf_weights=leaf_w,
            leaf_parent=leaf_p,
            leaf_records=leaf_records,
            leaf_counts=counts,
            scaler=self.scaler_,
            training_records=R,
            training_leaf=llab,
            task_names=self.task_names_,
            params=self._json_params(),
        )
        self.labels_ = llab
        self.task_labels_ = tlab
        self.direction_labels_ = dlab
        self.n_leaves_ = int(leaf_w.shape[0])

    def _json_params(self) -> dict:
        p = self.get_params()
        p["iota_direction"] = list(map(float, p["iota_direction"]))
        p["iota_leaf"] = list(map(float, p["iota_leaf"]))
        p["task_names"] = list(p["task_names"])
        return p

    def _fitted_codebook(self) -> GraspCodebook:
        if not hasattr(self, "codebook_"):
            raise ValueError("this MultiStepSOM is not fitted yet; call fit(records) first")
        return self.codebook_

    def select(self, *args: Any, **kwargs: Any) -> list[GraspCandidate]:
        """:meth:`GraspCodebook.select` (same arguments) on the current fitted codebook."""
        return self._fitted_codebook().select(*args, **kwargs)

    def predict(self, records: object) -> np.ndarray:
        """Leaf index of every record, descending the three steps."""
        self._fitted_codebook()
        R = check_records(records)
        return np.asarray([self.codebook_.route(r)[2] for r in R], dtype=np.intp)

    # -- online update (Section 4.6.2) ----------------------------------------------------------
    def update(
        self,
        executed_record: object,
        success: bool,
        demonstrator: Callable[[np.ndarray], object] | None = None,
    ) -> UpdateResult:
        """Add one grasp experience and refit its task branch (Section 4.6.2).

        ``executed_record``: the grasp as executed on the novel object (see
        :func:`novel_grasp_record`). On ``success`` it is added to the training set; on failure
        ``demonstrator(executed_record)`` must return a correct record (the thesis's human
        assistance; here any callable, e.g. the scripted MuJoCo demonstrator), which is added
        instead. Then steps 2 and 3 of that record's task branch are refitted, warm-started from
        the branch's current neurons; the other branches are not touched.
        """
        self._fitted_codebook()
        if not isinstance(success, bool | np.bool_):
            raise TypeError(f"success must be a bool, got {success!r}")
        rec = check_records(executed_record, "executed_record")[0]
        if not success:
            if demonstrator is None or not callable(demonstrator):
                raise ValueError("a failed grasp needs a callable demonstrator(record) -> record")
            rec = check_records(demonstrator(rec.copy()), "demonstrator's record")[0]
        before = self.n_leaves_
        kt = self.codebook_.task_index(rec[FIELD_SLICES["task"]])
        self.records_ = np.vstack([self.records_, rec])
        tlab = np.argmin(cdist(self.records_[:, FIELD_SLICES["task"]], self.task_weights_), axis=1)
        dirs, leaves = self.branches_[kt]
        warm = {"dirs": dirs, "leaves": leaves}
        self.branches_[kt] = self._fit_branch(self.records_[tlab == kt], warm)
        self.n_updates_ += 1
        self._build_codebook()
        return UpdateResult(rec.copy(), bool(success), kt, before, self.n_leaves_)

    @classmethod
    def from_codebook(cls, codebook: GraspCodebook) -> MultiStepSOM:
        """An estimator that continues from a saved codebook (e.g. to keep updating it)."""
        p = dict(codebook.params)
        for key in ("iota_direction", "iota_leaf", "task_names"):
            if key in p:
                p[key] = tuple(p[key])
        est = cls(**p)
        R = codebook.training_records
        est.task_names_ = codebook.task_names
        est.scaler_ = codebook.scaler
        est.task_weights_ = codebook.task_weights
        est.records_ = R
        est.branches_ = []
        for kt in range(codebook.task_weights.shape[0]):
            dirs = np.flatnonzero(codebook.direction_parent == kt)
            leaves = [codebook.leaf_weights[codebook.leaf_parent == d] for d in dirs]
            est.branches_.append((codebook.direction_weights[dirs], leaves))
        est.n_updates_ = 0
        est._build_codebook()
        return est
