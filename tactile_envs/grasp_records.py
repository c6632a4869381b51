"""The grasp record psi of thesis Eq. 4.5 / Table 4.6: its layout, encoding and decoding.

``psi_i = (psi^T, psi^D, psi^O, psi^R)`` (Eq. 4.5), 25 numbers laid out as
:data:`GRASP_RECORD_FIELDS`:

========================  ====  ===================================================================
field                     size  meaning and unit
========================  ====  ===================================================================
``task``                  2     one-hot task code psi^T (thesis: transportation [1, 0], delivery
                                [0, 1])
``approach``              3     approach direction psi^D, unit vector in the WAM base frame (side:
                                the hand's pointing direction; top: the thumb base's pointing
                                direction, Section 4.7.3; :func:`record_approach`)
``object_dims``           3     length, width, height of the grasped part psi^O, metres
``joint_init``            4     initial BarrettHand joints (spread, F1, F2, F3 proximal), rad
``finger_velocity``       3     closing velocity of F1, F2, F3, rad/s
``hand_position``         3     palm position relative to the object centre, metres
``hand_quaternion``       4     palm orientation (w, x, y, z), unit, canonical ``w >= 0``
``strain_gauge``          3     F1, F2, F3 strain-gauge torque at the end of the grasp, N m
========================  ====  ===================================================================

The last five fields are the 17 numbers of psi^R. Section 4.4.2 gives the hand pose "with respect to
the center of the object", Section 4.7.3 "with respect to the base of WAM"; the record stores it
relative to the object centre (in the world axes), which is what transfers to a novel object placed
elsewhere. The 14 numbers from ``joint_init`` to ``hand_quaternion`` (:data:`KINEMATICS_FIELDS`)
are what a grasp executor needs (:func:`grasp_from_record`); the strain gauges are its output.

This module is physics-free (NumPy and SciPy only): the simulator encodes executed grasps with
:func:`grasp_record`, the planners read and write records with :func:`pack_grasp_record` /
:func:`unpack_grasp_record`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tactile_envs.rotations import quat_to_mat

__all__ = [
    "FIELD_SLICES",
    "GRASP_RECORD_DIM",
    "GRASP_RECORD_FIELDS",
    "KINEMATICS_FIELDS",
    "PROX_MAX",
    "RAW_GRASP_HIGH",
    "RAW_GRASP_LOW",
    "TASK_NAMES",
    "canonical_quaternion",
    "check_records",
    "check_task",
    "field_columns",
    "grasp_from_record",
    "grasp_record",
    "pack_grasp_record",
    "preferred_approach",
    "record_approach",
    "task_one_hot",
    "unpack_grasp_record",
]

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

#: The executable part of psi^R (14 numbers, the ``raw`` action of ``TaskGrasp-v0``).
KINEMATICS_FIELDS: tuple[str, ...] = (
    "joint_init",
    "finger_velocity",
    "hand_position",
    "hand_quaternion",
)

#: Task names in one-hot order (thesis Section 4.7.3: transportation [1, 0], delivery [0, 1]).
TASK_NAMES: tuple[str, str] = ("transportation", "delivery")

#: Upper limit of the BarrettHand's proximal joints (140 deg), the range of ``joint_init``'s F1-F3.
PROX_MAX = 2.443

#: Bounds of the 14 executable numbers (:data:`KINEMATICS_FIELDS`): joint_init (4),
#: finger_velocity (3), hand_position (3, m from the body centre), quaternion (4).
RAW_GRASP_LOW = np.array([0, 0, 0, 0, 0.2, 0.2, 0.2, -0.3, -0.3, -0.3, -1, -1, -1, -1], dtype=float)
RAW_GRASP_HIGH = np.array(
    [math.pi, PROX_MAX, PROX_MAX, PROX_MAX, 4.0, 4.0, 4.0, 0.3, 0.3, 0.3, 1, 1, 1, 1], dtype=float
)


# ------------------------------------------------------------------------------------ fields
def field_columns(fields: Sequence[str]) -> np.ndarray:
    """Column indices of the named fields, in the given order."""
    cols: list[int] = []
    for name in fields:
        if name not in FIELD_SLICES:
            raise ValueError(f"unknown grasp-record field {name!r}; allowed: {tuple(FIELD_SLICES)}")
        s = FIELD_SLICES[name]
        cols.extend(range(s.start, s.stop))
    return np.asarray(cols, dtype=np.intp)


def check_task(task: object) -> str:
    """The task name of a name in :data:`TASK_NAMES` or its index 0/1."""
    if isinstance(task, str) and task in TASK_NAMES:
        return task
    if isinstance(task, int | np.integer) and not isinstance(task, bool) and 0 <= task < 2:
        return TASK_NAMES[int(task)]
    raise ValueError(f"task must be one of {TASK_NAMES} or its index 0/1, got {task!r}")


def task_one_hot(task: int | str, task_names: Sequence[str] = TASK_NAMES) -> np.ndarray:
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


# ------------------------------------------------------------------------------------ records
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
    task_names: Sequence[str] = TASK_NAMES,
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


# ------------------------------------------------------------------------------------ approach
def record_approach(task: str, rotation: np.ndarray) -> np.ndarray:
    """Approach direction psi^D of Section 4.7.3 from a palm rotation (world axes).

    Side (delivery): the hand's pointing direction (palm normal, ``+z`` of the palm frame). Top
    (transportation): the pointing direction of the thumb's base, i.e. the horizontal direction
    from the palm centre to F3 (``-y`` of the palm frame).
    """
    task = check_task(task)
    r = np.asarray(rotation, dtype=float).reshape(3, 3)
    if task == "delivery":
        return r[:, 2] / np.linalg.norm(r[:, 2])
    t = -r[:, 1].copy()
    t[2] = 0.0
    n = np.linalg.norm(t)
    return t / n if n > 1e-9 else -r[:, 1]


def preferred_approach(task: object, handle_direction: Sequence[float]) -> np.ndarray:
    """The approach direction the task rules of Section 4.7.3 ask for, given the handle direction.

    Delivery: the hand on the side away from the handle, pointing at it (psi^D = handle
    direction); transportation: the thumb opposite the handle (psi^D = minus the handle direction).
    This is the query a planner gives :meth:`policies.som.GraspCodebook.select` (the thesis: "the
    approaching directions are used to represent the orientations of the objects").
    """
    task = check_task(task)
    h = np.asarray(handle_direction, dtype=float).reshape(-1)
    if h.shape != (3,) or not np.all(np.isfinite(h)):
        raise ValueError(f"handle_direction must be 3 finite numbers, got {handle_direction!r}")
    h = h.copy()
    h[2] = 0.0
    n = np.linalg.norm(h)
    if n < 1e-9:
        raise ValueError(f"handle_direction must have a horizontal component, got {h}")
    h /= n
    return h if task == "delivery" else -h


# ------------------------------------------------------------------------------------ executor I/O
def grasp_from_record(record: Sequence[float]) -> dict[str, np.ndarray]:
    """Execution parameters from a 25-number grasp record psi or its 14 executable numbers.

    Returns ``joint_init`` (4), ``finger_velocity`` (3), ``hand_position`` (3), ``hand_quaternion``
    (4, normalised). Raises ValueError naming the problem for a wrong length, non-finite values, a
    zero quaternion, negative velocities or joints outside their ranges.
    """
    try:
        r = np.asarray(record, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError(
            f"a grasp must be a sequence of numbers, got {type(record).__name__}"
        ) from None
    if r.size == GRASP_RECORD_DIM:
        r = r[field_columns(KINEMATICS_FIELDS)]  # the strain gauges are an output
    if r.size != 14:
        raise ValueError(
            f"a grasp is a 25-number record psi or 14 raw numbers (joint_init 4, finger_velocity "
            f"3, hand_position 3, hand_quaternion 4), got {r.size} numbers"
        )
    if not np.all(np.isfinite(r)):
        raise ValueError(f"grasp parameters contain NaN or infinite values: {r}")
    g = {
        "joint_init": r[0:4].copy(),
        "finger_velocity": r[4:7].copy(),
        "hand_position": r[7:10].copy(),
        "hand_quaternion": r[10:14].copy(),
    }
    if np.linalg.norm(g["hand_quaternion"]) < 1e-6:
        raise ValueError("hand_quaternion must be non-zero")
    g["hand_quaternion"] /= np.linalg.norm(g["hand_quaternion"])
    if np.any(g["finger_velocity"] <= 0):
        raise ValueError(f"finger_velocity must be > 0 rad/s, got {g['finger_velocity']}")
    lo, hi = RAW_GRASP_LOW[:4] - 1e-6, RAW_GRASP_HIGH[:4] + 1e-6
    if np.any(g["joint_init"] < lo) or np.any(g["joint_init"] > hi):
        raise ValueError(
            f"joint_init {g['joint_init']} outside spread [0, pi], proximal [0, {PROX_MAX}] rad"
        )
    return g


def grasp_record(
    task: str,
    object_dims: Sequence[float],
    grasp: dict[str, np.ndarray],
    strain_gauge: Sequence[float],
) -> np.ndarray:
    """The 25-number record psi (Eq. 4.5) of an executed grasp (a :func:`grasp_from_record` dict).

    psi^D is derived from the palm orientation by :func:`record_approach`.
    """
    task = check_task(task)
    return pack_grasp_record(
        task=task,
        approach=record_approach(task, quat_to_mat(grasp["hand_quaternion"])),
        object_dims=object_dims,
        joint_init=grasp["joint_init"],
        finger_velocity=grasp["finger_velocity"],
        hand_position=grasp["hand_position"],
        hand_quaternion=grasp["hand_quaternion"],
        strain_gauge=strain_gauge,
    )
