"""Which representative grasp of a codebook to execute: the thesis's query over its records.

Section 4.6.1 (Fig. 4.4) queries the multi-step SOM with the task psi^T, the approach direction
psi^D that the task rules ask for given the handle direction
(:func:`~tactile_envs.grasp_records.preferred_approach`) and the object dims psi^O: the task
neuron, then the nearest direction neuron, then the leaf nearest in dims. The env layer holds only
the codebook's representative grasps (the ``(K, 25)`` leaf records, as ``TaskGrasp-v0`` loads
them, without the SOM's neurons: it may not import :mod:`policies`), so
:func:`codebook_choice` runs the same three steps on the records themselves:

1. keep the records of the task (their task code);
2. keep those whose approach direction is within ``direction_tolerance_deg`` (default 15 deg, about
   the spacing of the shipped codebook's approach directions) of the best-matching one: the
   records a direction neuron would gather;
3. return the one whose dims are nearest (Euclidean, metres) to the query's.

Chosen over the nearest record in one weighted distance because it needs no weights and keeps
the thesis's order: orientation (which decides the task constraint) before size.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .grasp_records import FIELD_SLICES, TASK_NAMES, check_task, preferred_approach
from .validation import positive_float

__all__ = ["DIRECTION_TOLERANCE_DEG", "codebook_choice"]

#: Default width of the direction neighbourhood of step 2 (degrees).
DIRECTION_TOLERANCE_DEG = 15.0


def codebook_choice(
    records: Any,
    task: Any,
    object_dims: Any,
    handle_direction: Any,
    direction_tolerance_deg: float = DIRECTION_TOLERANCE_DEG,
) -> int:
    """Index of the record (row of ``records``, (K, 25)) to execute for the query (module doc).

    ``task``: a task name; ``object_dims``: (L, W, H) metres; ``handle_direction``: the (observed
    or estimated) handle direction, world. Raises ``ValueError`` when the codebook has no record
    of the task.
    """
    r = np.asarray(records, dtype=np.float64)
    if r.ndim != 2 or r.shape[1] != 25:
        raise ValueError(f"records must have shape (K, 25), got {r.shape}")
    name = check_task(task)
    dims = np.asarray(object_dims, dtype=np.float64).reshape(-1)
    if dims.shape != (3,) or not np.all(np.isfinite(dims)):
        raise ValueError(f"object_dims must be 3 finite numbers (m), got {object_dims!r}")
    tol = positive_float(direction_tolerance_deg, "direction_tolerance_deg", allow_zero=True)
    code = r[:, FIELD_SLICES["task"]]
    rows = np.flatnonzero(np.argmax(code, axis=1) == TASK_NAMES.index(name))
    if len(rows) == 0:
        raise ValueError(f"the codebook has no grasp for the task {name!r}")
    want = preferred_approach(name, handle_direction)
    approach = r[rows, FIELD_SLICES["approach"]]
    cos = approach @ want / np.maximum(np.linalg.norm(approach, axis=1), 1e-12)
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    near = rows[angle <= angle.min() + tol + 1e-9]
    gap = np.linalg.norm(r[near, FIELD_SLICES["object_dims"]] - dims, axis=1)
    return int(near[int(np.argmin(gap))])
