"""A grasp trial as a planner sees it with true perception (shared by the planner tests)."""

from __future__ import annotations

import numpy as np

from policies.grasping import handle_direction
from tactile_envs.objects import grasp_mug


def perceived(mug: str, task: str, yaw: float) -> dict:
    """The trial ``(mug, task, yaw)`` plus its true dims and world handle direction."""
    return {
        "mug": mug,
        "task": task,
        "yaw": yaw,
        "object_dims": np.asarray(grasp_mug(mug).dims, dtype=float),
        "handle_direction": handle_direction(mug, yaw),
    }
