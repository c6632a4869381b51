"""Gymnasium environment classes (thin: they compose objects, sim and the GPIS estimate)."""

from .tactile_exploration import TactileExplorationEnv
from .task_grasp import TaskGraspEnv

__all__ = ["TactileExplorationEnv", "TaskGraspEnv"]
