"""Fit a retrieved grasp to the novel mug: its orientation and its size.

The thesis executes the hand kinematics psi^R of the selected representative grasp as they were
demonstrated (Section 4.6.1): the palm pose relative to the centre of the training mug's main
body, in the WAM base axes, with the training mug's approach direction. A novel mug differs from
the training mug in both: its handle points elsewhere (the query's approach direction psi^D is
never exactly a demonstrated one: 5-9 deg off in the median on the mug families' test split) and
its body is wider or narrower, taller or shorter (the test split's sizes lie outside the training
range). :func:`adapt_grasp_record` moves the retrieved grasp onto the novel mug, using only the
record's own task psi^T and what was perceived of the mug (its dims psi^O and handle direction,
which give the approach psi^D the task asks for):

* **orientation**: the palm pose is turned about the vertical axis through the body centre by
  the angle from the record's approach direction to the query's (the approach direction stands
  for the mug's orientation, Section 4.4.2), so the hand keeps its place relative to the handle;
* **size**: the palm keeps its stand-off from the body surface instead of from the axis. The
  body's radius along the approach (the half-axes ``L / 2`` along the handle and ``W / 2`` across
  it, an elliptic section) changes by ``dr`` from the record's dims to the novel ones; a side
  (delivery) grasp moves ``dr`` back along its palm normal, a top (transportation) grasp moves
  ``dr`` towards its thumb (the thumb's knuckle keeps its clearance outside the lip). The palm
  height keeps its clearance over the lip (``+ dH / 2``), and a top grasp over a shorter mug rises
  as far as its open fingertips need to clear the table (the demonstrator's rule,
  :func:`top_grasp_gap`).

The finger joints and velocities are kept. The adapted record carries the novel dims.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from tactile_envs.grasp_records import (
    GRASP_RECORD_DIM,
    TASK_NAMES,
    field_columns,
    preferred_approach,
    unpack_grasp_record,
)
from tactile_envs.rotations import mat_to_quat, quat_to_mat
from tactile_envs.sim.hand import FINGER_REACH

__all__ = ["adapt_grasp_record", "body_radius_along", "top_grasp_gap"]


def body_radius_along(dims: Any, handle_direction: Any, direction: Any) -> float:
    """Radius (m) of an elliptic body section of dims ``(L, W, H)`` (``L`` along the handle)
    along the horizontal ``direction`` (world), the handle pointing along ``handle_direction``."""
    L, W = float(dims[0]), float(dims[1])
    h = np.asarray(handle_direction, dtype=float)[:2]
    d = np.asarray(direction, dtype=float)[:2]
    h = h / np.linalg.norm(h)
    d = d / np.linalg.norm(d)
    c = float(h @ d)
    s = float(h[0] * d[1] - h[1] * d[0])
    return float(1.0 / math.sqrt((c / (0.5 * L)) ** 2 + (s / (0.5 * W)) ** 2))


def top_grasp_gap(height: float) -> float:
    """Smallest palm clearance (m) over the lip of a top grasp whose open fingertips (reach
    :data:`~tactile_envs.sim.hand.FINGER_REACH`) stay 12 mm over the table, and at least 8 mm."""
    return max(0.008, FINGER_REACH + 0.012 - float(height))


def _horizontal_angle(v: np.ndarray) -> float:
    return math.atan2(float(v[1]), float(v[0]))


def adapt_grasp_record(record: Any, object_dims: Any, handle_direction: Any) -> np.ndarray:
    """The grasp record ``record`` (25 numbers) fitted to a mug of ``object_dims`` (L, W, H, m)
    whose handle points along ``handle_direction`` (world; its horizontal part counts), by the
    rule of the record's own task psi^T (module docstring): the approach is the one that task
    asks for (:func:`tactile_envs.grasp_records.preferred_approach`), so a delivery grasp chosen
    for a transportation episode is still fitted as a side grasp.

    Raises ``ValueError`` for a malformed record (or one whose psi^T is no task), dims that are
    not three positive numbers or a handle direction without a horizontal component.
    """
    rec = np.asarray(record, dtype=float).reshape(-1)
    if rec.size != GRASP_RECORD_DIM or not np.all(np.isfinite(rec)):
        raise ValueError(f"record must be {GRASP_RECORD_DIM} finite numbers, got {rec.size}")
    code = rec[field_columns(["task"])]
    if not np.any(code > 0):
        raise ValueError(f"the record's task one-hot psi^T names no task: {code.tolist()}")
    task = TASK_NAMES[int(np.argmax(code))]
    dims = np.asarray(object_dims, dtype=float).reshape(-1)
    if dims.shape != (3,) or not np.all(np.isfinite(dims)) or np.any(dims <= 0):
        raise ValueError(f"object_dims must be 3 positive metres, got {object_dims!r}")
    want = preferred_approach(task, handle_direction)  # names a bad handle direction itself
    f = unpack_grasp_record(rec)
    have = np.asarray(f["approach"], dtype=float)
    old_dims = np.asarray(f["object_dims"], dtype=float)
    if np.hypot(have[0], have[1]) < 1e-9 or np.any(old_dims <= 0):
        return rec.copy()  # nothing to anchor the turn or the scale to
    turn = Rotation.from_euler("z", _horizontal_angle(want) - _horizontal_angle(have)).as_matrix()
    pos = turn @ np.asarray(f["hand_position"], dtype=float)
    rot = turn @ quat_to_mat(np.asarray(f["hand_quaternion"], dtype=float))
    a = np.array([want[0], want[1], 0.0]) / math.hypot(want[0], want[1])
    # delivery points at the handle; transportation's approach is the thumb, opposite the handle
    handle = a if task == "delivery" else -a
    dr = body_radius_along(dims, handle, a) - body_radius_along(old_dims, handle, a)
    if task == "delivery":
        pos = pos - dr * a  # the palm stays as far from the surface, behind it along its normal
        pos[2] += 0.5 * (dims[2] - old_dims[2])
    else:
        pos = pos + dr * a  # the thumb's knuckle keeps its clearance outside the lip
        gap = pos[2] - 0.5 * old_dims[2]
        gap += max(0.0, top_grasp_gap(dims[2]) - top_grasp_gap(old_dims[2]))
        pos[2] = 0.5 * dims[2] + gap
    out = rec.copy()
    out[field_columns(["approach"])] = a
    out[field_columns(["object_dims"])] = dims
    out[field_columns(["hand_position"])] = pos
    out[field_columns(["hand_quaternion"])] = mat_to_quat(rot)
    return out
