"""Per-step feature scaling of grasp records for the multi-step SOM, and the grasp dataset file.

The record psi itself (Eq. 4.5, Table 4.6: ``task``, ``approach``, ``object_dims``, ``joint_init``,
``finger_velocity``, ``hand_position``, ``hand_quaternion``, ``strain_gauge``, 25 numbers) is laid
out, packed and unpacked in :mod:`tactile_envs.grasp_records`, shared with the simulator that
executes and records grasps; its names are re-exported here.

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

from tactile_envs.grasp_records import (
    FIELD_SLICES,
    GRASP_RECORD_DIM,
    GRASP_RECORD_FIELDS,
    canonical_quaternion,
    check_records,
    field_columns,
    pack_grasp_record,
    task_one_hot,
    unpack_grasp_record,
)
from tactile_envs.grasp_records import TASK_NAMES as DEFAULT_TASK_NAMES

from ._io import atomic_save_npz, load_versioned_npz

__all__ = [
    "DEFAULT_TASK_NAMES",
    "FIELD_SLICES",
    "GRASP_DATASET_KIND",
    "GRASP_DATASET_VERSION",
    "GRASP_RECORD_DIM",
    "GRASP_RECORD_FIELDS",
    "STEP_FIELDS",
    "GraspDataset",
    "StepScaler",
    "canonical_quaternion",
    "check_records",
    "field_columns",
    "load_grasp_dataset",
    "pack_grasp_record",
    "save_grasp_dataset",
    "task_one_hot",
    "unpack_grasp_record",
]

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

GRASP_DATASET_KIND = "tactile_envs.grasp_dataset"
GRASP_DATASET_VERSION = 1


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
