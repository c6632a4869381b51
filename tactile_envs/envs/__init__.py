"""Gymnasium environment classes (thin: they compose objects, sim and the GPIS estimate)."""

from .tactile_exploration import TactileExplorationEnv

__all__ = ["TactileExplorationEnv"]
