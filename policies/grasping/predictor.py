"""Choosing before executing by a learned success predictor: which codebook grasp will hold.

The thesis's planner (Section 4.6.1, Fig. 4.4) executes the first grasp the codebook retrieves for
the query (task, dims, approach direction); it knows nothing of which grasps hold under the arm's
reach, the physics and the unknown friction. :class:`SuccessPredictor` learns that from grasps
executed on mugs the planners are never evaluated on (the mug families' train split;
:mod:`policies.grasping.evaluation.outcomes`, ``scripts/collect_grasp_outcomes.py``): for a
fitted grasp record and what was perceived of the mug (dims psi^O, handle direction) it predicts
the probability that the grasp succeeds, the episode's friction and mass unknown (the training
grasps were executed under friction and mass drawn from the env's ranges, so it is their
average). One gradient-boosted tree classifier per task (scikit-learn's
:class:`~sklearn.ensemble.HistGradientBoostingClassifier`) on :func:`grasp_features`.

:class:`PredictorPlanner` fits every codebook grasp of the task to the perceived mug, scores them
and executes the most probable, ties broken by the SOM's own order (the
:class:`~policies.grasping.oracle.CodebookOracle` ranking, whose first grasp is the SOM planner's
choice). It reads only the perceived dims and handle direction, never the mug, and costs one
batched prediction per plan (milliseconds), against the rehearsal planner's simulated trials.

The predictor's file holds its training table (records, perception, task, outcome), not a pickled
model: the trees are refitted when it is loaded (about a second, deterministic), so the file
does not depend on the scikit-learn version.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial.transform import Rotation

from tactile_envs.grasp_records import FIELD_SLICES, GRASP_RECORD_DIM, TASK_NAMES
from tactile_envs.io import atomic_save_npz, load_versioned_npz

from .oracle import CodebookOracle
from .planner import GraspPlanner, Trial, trial_perception

if TYPE_CHECKING:
    from policies.som import GraspCodebook

__all__ = [
    "FEATURE_NAMES",
    "PREDICTOR_KIND",
    "PredictorChoice",
    "PredictorPlanner",
    "SuccessPredictor",
    "cross_validate",
    "grasp_features",
    "situation_keys",
]

PREDICTOR_KIND = "tactile_envs.grasp_success_predictor"
PREDICTOR_VERSION = 1
_TABLE = ("record", "object_dims", "handle_direction", "task", "success", "reward", "group")

#: The features of :func:`grasp_features`, in column order.
FEATURE_NAMES: tuple[str, ...] = (
    *(f"joint_init_{i}" for i in range(4)),
    *(f"finger_velocity_{i}" for i in range(3)),
    *(f"dims_{c}" for c in "LWH"),
    "handle_azimuth_cos",
    "handle_azimuth_sin",
    "height_share",
    "standoff",
    *(f"{v}_{frame}_{c}" for frame in ("world", "handle") for v in ("position", "palm_normal",
      "palm_x") for c in "xyz"),
)  # fmt: skip


def _rot_z(v: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Rotate (n, 3) vectors by minus the azimuths (c, s = cos, sin) about the vertical."""
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]], axis=1)


def grasp_features(records: Any, object_dims: Any, handle_direction: Any) -> np.ndarray:
    """(n, len(:data:`FEATURE_NAMES`)) features of fitted grasp records and what was perceived.

    ``records`` (n, 25) grasp records psi (Eq. 4.5; only the executable part psi^R is read: the
    initial joints, the closing velocities, the palm position relative to the body centre and the
    palm orientation); ``object_dims`` (n, 3) or (3,) the perceived L, W, H; ``handle_direction``
    (n, 3) or (3,) the perceived world handle direction. The palm position and its normal and x
    axes are given in the world axes (the arm's reach depends on them) and in the handle's frame
    (turned about the vertical so that the handle points along +x: what the grasp does to the
    mug), with the handle's azimuth; ``height_share`` is the palm's height over the body centre
    in body heights H and ``standoff`` the palm's horizontal distance from the body axis less
    the body's half width W / 2 (metres).
    """
    rec = np.atleast_2d(np.asarray(records, dtype=float))
    if rec.ndim != 2 or rec.shape[1] != GRASP_RECORD_DIM or not np.all(np.isfinite(rec)):
        raise ValueError(
            f"records must be a finite (n, {GRASP_RECORD_DIM}) array, got shape {rec.shape}"
        )
    n = len(rec)
    dims, handle = np.asarray(object_dims, dtype=float), np.asarray(handle_direction, dtype=float)
    for name, v in (("object_dims", dims), ("handle_direction", handle)):
        if v.shape not in ((3,), (n, 3)):
            raise ValueError(f"{name} must be (3,) or ({n}, 3), got shape {v.shape}")
    dims, handle = np.broadcast_to(dims, (n, 3)), np.broadcast_to(handle, (n, 3))
    if not (np.all(np.isfinite(dims)) and np.all(np.isfinite(handle))):
        raise ValueError("object_dims and handle_direction must be finite")
    az = np.arctan2(handle[:, 1], handle[:, 0])
    c, s = np.cos(az), np.sin(az)
    quat = rec[:, FIELD_SLICES["hand_quaternion"]]
    if np.any(np.linalg.norm(quat, axis=1) < 1e-9):
        raise ValueError("records must have non-zero hand quaternions")
    rot = Rotation.from_quat(quat, scalar_first=True).as_matrix()  # normalised by scipy
    world = [rec[:, FIELD_SLICES["hand_position"]], rot[:, :, 2], rot[:, :, 0]]
    local = [_rot_z(v, c, s) for v in world]
    return np.column_stack(
        [
            rec[:, FIELD_SLICES["joint_init"]],
            rec[:, FIELD_SLICES["finger_velocity"]],
            dims,
            c,
            s,
            world[0][:, 2] / np.maximum(dims[:, 2], 1e-6),
            np.hypot(world[0][:, 0], world[0][:, 1]) - dims[:, 1] / 2,
            *world,
            *local,
        ]
    )


class SuccessPredictor:
    """P(a fitted grasp succeeds | the grasp, the perceived mug, the task), per task.

    ``target="success"`` (default) fits scikit-learn's
    :class:`~sklearn.ensemble.HistGradientBoostingClassifier` to the outcome and predicts its
    probability; ``"reward"`` fits :class:`~sklearn.ensemble.HistGradientBoostingRegressor` to
    ``TaskGrasp-v0``'s reward (lift, task and upright, pushes resisted: graded where few grasps
    succeed) and predicts it. The other parameters are theirs: ``max_iter`` boosting rounds,
    ``learning_rate``, ``max_leaf_nodes``, ``min_samples_leaf``, ``l2_regularization``,
    ``random_state``. No early stopping, so a fit is a function of the table and these.
    """

    def __init__(
        self,
        target: str = "success",
        max_iter: int = 200,
        learning_rate: float = 0.05,
        max_leaf_nodes: int = 15,
        min_samples_leaf: int = 20,
        l2_regularization: float = 1.0,
        random_state: int = 0,
    ) -> None:
        if target not in ("success", "reward"):
            raise ValueError(f"target must be 'success' or 'reward', got {target!r}")
        self.params = {
            "target": target,
            "max_iter": int(max_iter),
            "learning_rate": float(learning_rate),
            "max_leaf_nodes": int(max_leaf_nodes),
            "min_samples_leaf": int(min_samples_leaf),
            "l2_regularization": float(l2_regularization),
            "random_state": int(random_state),
        }
        self.table: dict[str, np.ndarray] | None = None
        self._models: dict[int, Any] = {}
        self._constant: dict[int, float] = {}

    def fit(self, table: Mapping[str, np.ndarray]) -> SuccessPredictor:
        """Fit on a grasp-outcome table (:func:`~policies.grasping.evaluation.outcomes.
        outcome_table`: ``record``, ``object_dims``, ``handle_direction``, ``task``,
        ``success``; ``reward`` and ``group`` are kept)."""
        from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor

        missing = [k for k in ("record", "object_dims", "handle_direction", "task", "success")
                   if k not in table]  # fmt: skip
        if missing:
            raise ValueError(f"grasp-outcome table is missing {missing}")
        t = {k: np.asarray(v) for k, v in table.items()}
        n = len(t["success"])
        if n == 0 or any(len(t[k]) != n for k in ("record", "object_dims", "task")):
            raise ValueError("grasp-outcome table arrays must be non-empty and of one length")
        x = grasp_features(t["record"], t["object_dims"], t["handle_direction"])
        params = {k: v for k, v in self.params.items() if k != "target"}
        reward = self.params["target"] == "reward"
        if reward and "reward" not in t:
            raise ValueError("grasp-outcome table has no 'reward' for target='reward'")
        y = t["reward"].astype(float) if reward else t["success"].astype(bool)
        self._models, self._constant = {}, {}
        for k in range(len(TASK_NAMES)):
            m = t["task"] == k
            if m.sum() == 0 or np.all(y[m] == y[m][0]):
                # one value (or none): a constant, so the SOM's order decides
                self._constant[k] = float(np.mean(y[m])) if m.any() else 0.0
                continue
            if reward:
                est = HistGradientBoostingRegressor(early_stopping=False, **params)
            else:
                est = HistGradientBoostingClassifier(early_stopping=False, **params)
            self._models[k] = est.fit(x[m], y[m])
        self.table = t
        return self

    def predict_proba(
        self, records: Any, object_dims: Any, handle_direction: Any, task: str | int
    ) -> np.ndarray:
        """(n,) success probabilities (``target="reward"``: expected rewards) of ``records`` of
        ``task`` for the perceived mug."""
        if self.table is None:
            raise RuntimeError("SuccessPredictor is not fitted: call fit() or load()")
        k = TASK_NAMES.index(task) if isinstance(task, str) else int(task)
        if not 0 <= k < len(TASK_NAMES):
            raise ValueError(f"task must be one of {TASK_NAMES} or its index, got {task!r}")
        x = grasp_features(records, object_dims, handle_direction)
        if k in self._constant:
            return np.full(len(x), self._constant[k])
        if self.params["target"] == "reward":
            return self._models[k].predict(x)
        return self._models[k].predict_proba(x)[:, 1]

    # -- persistence ---------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str], source: dict[str, Any] | None = None) -> Path:
        """Write the training table and parameters atomically (``.npz``); ``source``: how the
        table was made (stored in the header)."""
        if self.table is None:
            raise RuntimeError("nothing to save: the predictor is not fitted")
        header = {
            "kind": PREDICTOR_KIND,
            "schema_version": PREDICTOR_VERSION,
            "params": self.params,
            "task_names": list(TASK_NAMES),
            "source": dict(source or {}),
        }
        arrays = {k: np.asarray(self.table[k]) for k in _TABLE if k in self.table}
        if "group" in arrays:
            arrays["group"] = arrays["group"].astype(str)  # no object arrays in the file
        return atomic_save_npz(path, header, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SuccessPredictor:
        """Read a file written by :meth:`save` and refit the trees on its table."""
        header, arrays = load_versioned_npz(
            path, PREDICTOR_KIND, PREDICTOR_VERSION,
            ("record", "object_dims", "handle_direction", "task", "success"),
            label="grasp success predictor",
        )  # fmt: skip
        if list(header.get("task_names", [])) != list(TASK_NAMES):
            raise ValueError(
                f"{str(path)!r}: task names {header.get('task_names')} differ from {TASK_NAMES}"
            )
        try:
            return cls(**header.get("params", {})).fit(arrays)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"{str(path)!r} is not a usable grasp success predictor: {exc}"
            ) from None


class PredictorPlanner(GraspPlanner):
    """Every codebook grasp of the task, fitted to the perceived mug, ranked by a
    :class:`SuccessPredictor`; executes the most probable (ties: the SOM's order)."""

    name = "predictor"

    def __init__(
        self, codebook: GraspCodebook, predictor: SuccessPredictor, adapt_grasps: bool = True
    ) -> None:
        self.ranking = CodebookOracle(codebook, adapt_grasps)
        self.predictor = predictor

    def scores(self, trial: Trial) -> tuple[list[np.ndarray], np.ndarray]:
        """The task's grasps in the SOM's order and their predicted success probabilities."""
        records = self.ranking.ranked_records(trial)
        dims, handle = trial_perception(trial)
        return records, self.predictor.predict_proba(np.stack(records), dims, handle, trial["task"])

    def plan_trial(self, trial: Trial) -> np.ndarray:
        records, p = self.scores(trial)
        return records[int(np.argmax(p))]  # argmax takes the first of ties: the SOM's order


class PredictorChoice:
    """``TouchThenGrasp``'s ``grasp_choice`` by a :class:`SuccessPredictor`: of the codebook's
    grasps of the task, as they would be executed on the estimated mug, the most probable
    (ties: the thesis's query's own choice if it is among them, else the first in codebook
    order). ``predictor``: a fitted :class:`SuccessPredictor` (or anything with its
    ``predict_proba``), a table file written by :meth:`SuccessPredictor.save`, or None for the
    shipped one (``assets/grasps/success_outcomes.npz``, refitted on first use, about 3 s).

        env = gym.make("TouchThenGrasp-v1", grasp_choice=PredictorChoice())
    """

    def __init__(self, predictor: Any = None) -> None:
        self._file = predictor is None or isinstance(predictor, (str, os.PathLike))
        self._source = predictor
        self._predictor = None if self._file else predictor

    @property
    def predictor(self) -> SuccessPredictor:
        if self._predictor is None:
            from .evaluation.planners import PREDICTOR_FILE

            self._predictor = SuccessPredictor.load(self._source or PREDICTOR_FILE)
        return self._predictor

    def __call__(
        self,
        indices: np.ndarray,
        records: np.ndarray,
        task: str,
        dims: np.ndarray,
        handle_direction: np.ndarray,
        query_index: int,
    ) -> int:
        p = self.predictor.predict_proba(records, dims, handle_direction, task)
        best = np.flatnonzero(p == p.max())
        chosen = [int(indices[i]) for i in best]
        return int(query_index) if int(query_index) in chosen else chosen[0]

    def __getstate__(self) -> dict[str, Any]:  # a file-backed predictor is sent as its path
        state = dict(self.__dict__)
        if self._file:
            state["_predictor"] = None
        return state

    def __repr__(self) -> str:
        return f"PredictorChoice({'shipped' if self._source is None else self._source!s})"


def _wilson(k: int, n: int) -> str:
    from .evaluation.trials import wilson_interval

    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} = {k / max(n, 1):.2f} [{lo:.2f}, {hi:.2f}]"


def situation_keys(table: Mapping[str, np.ndarray]) -> np.ndarray:
    """One key per row of a grasp-outcome table naming its situation: the mug (``group``), the
    perceived handle direction (the yaw) and the task. A situation's grasps were executed under
    one friction and mass, so comparisons within it are paired."""
    return np.array(
        [
            f"{g}|{tuple(np.round(h, 6))}|{k}"
            for g, h, k in zip(table["group"], table["handle_direction"], table["task"])
        ]
    )


def cross_validate(table: Mapping[str, np.ndarray], folds: int = 5, **params: Any) -> list[str]:
    """Grouped cross-validation lines (mugs held out, ``folds`` folds): per task, the success of
    the grasp the predictor ranks first among each held-out situation's executed grasps, against
    a random one of them (the situation's mean success) and the best of them (any succeeded).

    A situation is one (mug, yaw, task): its grasps were executed under the same friction and
    mass, so the comparison is paired. ``params``: :class:`SuccessPredictor`'s. Lines are for
    printing.
    """
    from sklearn.model_selection import GroupKFold

    t = {k: np.asarray(v) for k, v in table.items()}
    groups = t["group"]
    situation = situation_keys(t)
    p = np.zeros(len(groups))
    for train, test in GroupKFold(n_splits=folds).split(p, groups=groups):
        sub = {k: v[train] for k, v in t.items()}
        model = SuccessPredictor(**params).fit(sub)
        for k in range(len(TASK_NAMES)):
            m = test[t["task"][test] == k]
            if len(m):
                p[m] = model.predict_proba(t["record"][m], t["object_dims"][m],
                                           t["handle_direction"][m], k)  # fmt: skip
    lines = [f"grouped {folds}-fold cross-validation (mugs held out), the top-ranked grasp:"]
    for k, task in enumerate(TASK_NAMES):
        sits = sorted(set(situation[t["task"] == k]))
        top = rnd = best = 0.0
        for s in sits:
            m = np.flatnonzero(situation == s)
            y = t["success"][m].astype(float)
            top += y[int(np.argmax(p[m]))]
            rnd += y.mean()
            best += y.max()
        n = len(sits)
        lines.append(
            f"  {task}: predictor {_wilson(int(top), n)}, random {rnd / max(n, 1):.2f}, "
            f"best executed {best / max(n, 1):.2f} ({n} situations)"
        )
    return lines
