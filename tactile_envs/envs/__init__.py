"""Gymnasium environment classes (thin: they compose objects, sim and the GPIS estimate)."""

from .tactile_exploration import TactileExplorationEnv
from .tactile_exploration_vector import TactileExplorationVectorEnv
from .task_grasp import TaskGraspEnv
from .touch_then_grasp import TouchThenGraspEnv

__all__ = [
    "TactileExplorationEnv",
    "TactileExplorationVectorEnv",
    "TaskGraspEnv",
    "TouchThenGraspEnv",
]
