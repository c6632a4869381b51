"""The grasp record psi of Eq. 4.5 / Table 4.6, its per-step feature scaling, and the dataset file.

``psi_i = (psi^T, psi^D, psi^O, psi^R)`` (Eq. 4.5), 25 numbers laid out as ``GRASP_RECORD_FIELDS``:

========================  ====  ===================================================================
field                     size  meaning and unit
========================  ====  ===================================================================
``task``                  2     one-hot task code psi^T (thesis: transportation [1, 0], delivery
                                [0, 1])
``approach``              3     approach direction psi^D, unit vector in the WAM base frame (side:
                                the hand's pointing direction; top: the thumb base's pointing
                                direction, Section 4.7.3)
``object_dims``           3     length, width, height of the grasped part psi^O, metres
``joint_init``            4     initial BarrettHand joints (spread, F1, F2, F3 proximal), rad
``finger_velocity``       3     closing velocity of F1, F2, F3, rad/s
``hand_position``         3     palm position relative to the object centre, metres
``hand_quaternion``       4     palm orientation (w, x, y, z), unit, canonical ``w >= 0``
``strain_gauge``          3     F1, F2, F3 strain-gauge torque at the end of the grasp, N m
========================  ====  ===================================================================

The last five fields are the 17 numbers of psi^R. Section 4.4.2 gives the hand pose "with respect to
the center of the object", Section 4.7.3 "with respect to the base of WAM"; we store it relative to
the object centre, which is what transfers to a novel object placed elsewhere.

Per-step features (Fig. 4.3): step 1 uses ``task``, step 2 ``approach``, step 3 ``object_dims`` plus
psi^R. Steps 1 and 2 are used raw (a one-hot code and a unit vector already share one scale: the
chord ``||a - b|| = 2 sin(angle / 2)``). Step 3 mixes metres, radians, rad/s, unit quaternions and
N m, so :class:`StepScaler` standardises it per *field group*: each group is centred and divided by
its RMS spread (the square root of its total variance), so every group has unit total variance,
whatever its width or unit, while the geometry inside a group (isotropic metres, a quaternion's
sphere) is kept. Optional group weights then multiply the standardised groups.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._io import atomic_save_npz, load_versioned_npz

GRASP_RECORD_FIELDS: tuple[tuple[str, int], ...] = (
    ("task", 2),
    ("approach", 3),
    ("object_dims", 3),
    ("joint_init", 4),
    ("finger_velocity", 3),
    ("hand_position", 3),
    ("hand_quaternion", 4),
    ("strain_gauge", 3),
)
GRASP_RECORD_DIM: int = sum(n for _, n in GRASP_RECORD_FIELDS)

FIELD_SLICES: dict[str, slice] = {}
_start = 0
for _name, _size in GRASP_RECORD_FIELDS:
    FIELD_SLICES[_name] = slice(_start, _start + _size)
    _start += _size
del _start, _name, _size

#: Field groups of the three clustering steps of Fig. 4.3.
STEP_FIELDS: dict[str, tuple[str, ...]] = {
    "task": ("task",),
    "approach": ("approach",),
    "object_kinematics": (
        "object_dims",
        "joint_init",
        "finger_velocity",
        "hand_position",
        "hand_quaternion",
        "strain_gauge",
    ),
}

#: Task names in one-hot order (thesis Section 4.7.3: transportation [1, 0], delivery [0, 1]).
DEFAULT_TASK_NAMES: tuple[str, ...] = ("transportation", "delivery")

GRASP_DATASET_KIND = "tactile_envs.grasp_dataset"
GRASP_DATASET_VERSION = 1


def field_columns(fields: Sequence[str]) -> np.ndarray:
    """Column indices of the named fields, in the given order."""
    cols: list[int] = []
    for name in fields:
        if name not in FIELD_SLICES:
            raise ValueError(f"unknown grasp-record field {name!r}; allowed: {tuple(FIELD_SLICES)}")
        s = FIELD_SLICES[name]
        cols.extend(range(s.start, s.stop))
    return np.asarray(cols, dtype=np.intp)


def task_one_hot(task: int | str, task_names: Sequence[str] = DEFAULT_TASK_NAMES) -> np.ndarray:
    """One-hot task code psi^T for a task index or name."""
    names = tuple(task_names)
    if isinstance(task, str):
        if task not in names:
            raise ValueError(f"unknown task {task!r}; known tasks: {names}")
        idx = names.index(task)
    elif isinstance(task, int | np.integer) and not isinstance(task, bool):
        idx = int(task)
        if not 0 <= idx < len(names):
            raise ValueError(f"task index {idx} out of range for {len(names)} tasks {names}")
    else:
        raise TypeError(f"task must be an int index or a name in {names}, got {task!r}")
    code = np.zeros(len(names))
    code[idx] = 1.0
    return code


def canonical_quaternion(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) (w, x, y, z) on the ``w >= 0`` hemisphere (q and -q are one rotation)."""
    q = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise ValueError("hand_quaternion must be non-zero")
    q = q / norm
    return np.where(q[..., :1] < 0.0, -q, q)


def _as_vector(value: object, name: str, size: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be {size} numbers: {exc}") from None
    if arr.size != size:
        raise ValueError(f"{name} must have {size} numbers, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values: {arr}")
    return arr


def pack_grasp_record(
    *,
    task: object,
    approach: object,
    object_dims: object,
    joint_init: object,
    finger_velocity: object,
    hand_position: object,
    hand_quaternion: object,
    strain_gauge: object = (0.0, 0.0, 0.0),
    task_names: Sequence[str] = DEFAULT_TASK_NAMES,
) -> np.ndarray:
    """One grasp record psi (Eq. 4.5), shape ``(GRASP_RECORD_DIM,)``.

    ``task`` is a task index, a name in ``task_names`` or a one-hot vector; ``approach`` is
    normalised to a unit vector; ``hand_quaternion`` is normalised and put on ``w >= 0``;
    ``object_dims`` must be positive (metres).
    """
    if isinstance(task, str | int | np.integer) and not isinstance(task, bool):
        t = task_one_hot(task, task_names)
    else:
        t = _as_vector(task, "task", len(task_names))
        if not (np.all((t == 0.0) | (t == 1.0)) and t.sum() == 1.0):
            raise ValueError(f"task must be a one-hot vector, got {t}")
    if len(task_names) != FIELD_SLICES["task"].stop - FIELD_SLICES["task"].start:
        raise ValueError(
            f"the record schema has a 2-number task code; got {len(task_names)} task names"
        )
    a = _as_vector(approach, "approach", 3)
    if np.linalg.norm(a) < 1e-12:
        raise ValueError("approach must be a non-zero direction")
    dims = _as_vector(object_dims, "object_dims", 3)
    if np.any(dims <= 0.0):
        raise ValueError(f"object_dims must be positive lengths in metres, got {dims}")
    parts = {
        "task": t,
        "approach": a / np.linalg.norm(a),
        "object_dims": dims,
        "joint_init": _as_vector(joint_init, "joint_init", 4),
        "finger_velocity": _as_vector(finger_velocity, "finger_velocity", 3),
        "hand_position": _as_vector(hand_position, "hand_position", 3),
        "hand_quaternion": canonical_quaternion(_as_vector(hand_quaternion, "hand_quaternion", 4)),
        "strain_gauge": _as_vector(strain_gauge, "strain_gauge", 3),
    }
    return np.concatenate([parts[name] for name, _ in GRASP_RECORD_FIELDS])


def check_records(records: object, name: str = "records") -> np.ndarray:
    """``records`` as a finite float array of shape ``(n, GRASP_RECORD_DIM)`` (1-D: one record)."""
    try:
        arr = np.asarray(records, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of grasp records: {exc}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != GRASP_RECORD_DIM:
        raise ValueError(
            f"{name} must have shape (n, {GRASP_RECORD_DIM}) (fields {GRASP_RECORD_FIELDS}), "
            f"got {np.shape(records)}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contain NaN or infinite values")
    return arr


def unpack_grasp_record(record: object) -> dict[str, np.ndarray]:
    """Split record(s) into named fields; a ``(25,)`` record gives 1-D arrays, ``(n, 25)`` 2-D."""
    arr = np.asarray(record, dtype=np.float64)
    single = arr.ndim == 1
    arr = check_records(arr, "record")
    out = {name: arr[:, FIELD_SLICES[name]].copy() for name, _ in GRASP_RECORD_FIELDS}
    return {k: v[0] for k, v in out.items()} if single else out


class StepScaler:
    """Per-field-group standardisation of one clustering step's features (module docstring).

    Parameters
    ----------
    fields:
        Record fields of the step, e.g. ``STEP_FIELDS["object_kinematics"]``.
    standardise:
        ``False`` keeps the raw values (steps 1 and 2).
    field_weights:
        Optional multiplier per field name after standardisation (default 1).

    Attributes: ``columns_`` (record columns), ``mean_``, ``scale_`` (per column; a group without
    spread keeps scale 1), ``weight_`` (per column).
    """

    def __init__(
        self,
        fields: Sequence[str],
        *,
        standardise: bool = True,
        field_weights: Mapping[str, float] | None = None,
    ) -> None:
        self.fields = tuple(fields)
        self.standardise = standardise
        self.field_weights = field_weights

    def fit(self, records: object) -> StepScaler:
        """Learn the centre and the RMS spread of every field group from ``records``."""
        R = check_records(records)
        cols = field_columns(self.fields)
        weights = dict(self.field_weights or {})
        unknown = set(weights) - set(self.fields)
        if unknown:
            raise ValueError(
                f"field_weights names {sorted(unknown)} not in this step's {self.fields}"
            )
        mean = np.zeros(cols.size)
        scale = np.ones(cols.size)
        weight = np.ones(cols.size)
        pos = 0
        for name in self.fields:
            s = FIELD_SLICES[name]
            block = R[:, s]
            n = block.shape[1]
            w = float(weights.get(name, 1.0))
            if not np.isfinite(w) or w < 0.0:
                raise ValueError(f"field_weights[{name!r}] must be a finite number >= 0, got {w}")
            weight[pos : pos + n] = w
            if self.standardise:
                mean[pos : pos + n] = block.mean(axis=0)
                spread = float(np.sqrt(np.sum(block.var(axis=0))))
                scale[pos : pos + n] = spread if spread > 1e-12 else 1.0
            pos += n
        self.columns_ = cols
        self.mean_ = mean
        self.scale_ = scale
        self.weight_ = weight
        return self

    def transform(self, records: object) -> np.ndarray:
        """Step features of ``records``, shape ``(n, len(columns_))``."""
        if not hasattr(self, "columns_"):
            raise ValueError("this StepScaler is not fitted yet; call fit(records) first")
        R = check_records(records)
        return (R[:, self.columns_] - self.mean_) / self.scale_ * self.weight_

    def inverse_transform(self, features: np.ndarray) -> np.ndarray:
        """Raw record columns ``columns_`` from step features (zero-weight columns: the mean)."""
        F = np.asarray(features, dtype=np.float64)
        w = np.where(self.weight_ > 0.0, self.weight_, 1.0)
        raw = F / w * self.scale_ + self.mean_
        return np.where(self.weight_ > 0.0, raw, self.mean_)

    def state(self) -> dict[str, np.ndarray]:
        """Learned arrays, for saving."""
        return {"mean": self.mean_, "scale": self.scale_, "weight": self.weight_}

    @classmethod
    def from_state(cls, fields: Sequence[str], state: Mapping[str, np.ndarray]) -> StepScaler:
        """Rebuild a fitted scaler from :meth:`state`."""
        sc = cls(fields)
        sc.columns_ = field_columns(fields)
        for key in ("mean", "scale", "weight"):
            arr = np.asarray(state[key], dtype=np.float64)
            if arr.shape != sc.columns_.shape:
                raise ValueError(
                    f"scaler {key!r} has shape {arr.shape}, expected {sc.columns_.shape}"
                )
            setattr(sc, f"{key}_", arr)
        return sc


@dataclass
class GraspDataset:
    """A grasp training set Psi (Section 4.4.2): records plus the object each came from.

    ``records`` is ``(n, GRASP_RECORD_DIM)``; ``object_names[i]`` names the object of record ``i``;
    ``task_names`` gives the one-hot order; ``metadata`` is free JSON-serialisable information
    (e.g. the demonstrator's version, the simulator seed).
    """

    records: np.ndarray
    object_names: np.ndarray
    task_names: tuple[str, ...] = DEFAULT_TASK_NAMES
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.records = check_records(self.records)
        names = np.asarray(self.object_names, dtype=str).reshape(-1)
        if names.shape[0] != self.records.shape[0]:
            raise ValueError(
                f"object_names has {names.shape[0]} entries for {self.records.shape[0]} records"
            )
        self.object_names = names
        self.task_names = tuple(str(t) for t in self.task_names)
        if len(self.task_names) != 2:
            raise ValueError(f"the record schema has 2 tasks, got task_names={self.task_names}")

    def __len__(self) -> int:
        return int(self.records.shape[0])

    def append(self, record: object, object_name: str) -> GraspDataset:
        """A new dataset with one more record (this one is unchanged)."""
        rec = check_records(record, "record")
        return GraspDataset(
            np.vstack([self.records, rec]),
            np.concatenate([self.object_names, np.asarray([object_name] * rec.shape[0])]),
            self.task_names,
            dict(self.metadata),
        )


def save_grasp_dataset(path: str | os.PathLike[str], dataset: GraspDataset) -> Path:
    """Write ``dataset`` atomically to a versioned ``.npz`` (schema ``GRASP_DATASET_VERSION``)."""
    if not isinstance(dataset, GraspDataset):
        raise TypeError(f"dataset must be a GraspDataset, got {type(dataset).__name__}")
    header = {
        "kind": GRASP_DATASET_KIND,
        "schema_version": GRASP_DATASET_VERSION,
        "fields": [list(f) for f in GRASP_RECORD_FIELDS],
        "task_names": list(dataset.task_names),
        "metadata": dataset.metadata,
    }
    return atomic_save_npz(
        path, header, {"records": dataset.records, "object_names": dataset.object_names}
    )


def load_grasp_dataset(path: str | os.PathLike[str]) -> GraspDataset:
    """Read a file written by :func:`save_grasp_dataset`; clear errors name the file and problem."""
    header, arrays = load_versioned_npz(
        path, GRASP_DATASET_KIND, GRASP_DATASET_VERSION, ("records", "object_names")
    )
    fields = [tuple(f) for f in header.get("fields", [])]
    if fields != [tuple(f) for f in GRASP_RECORD_FIELDS]:
        raise ValueError(
            f"{str(path)!r}: record fields {fields} differ from this code's {GRASP_RECORD_FIELDS}"
        )
    try:
        return GraspDataset(
            arrays["records"],
            arrays["object_names"],
            tuple(header.get("task_names", DEFAULT_TASK_NAMES)),
            dict(header.get("metadata", {})),
        )
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{str(path)!r}: malformed grasp dataset ({exc})") from None
