"""Tactile perception for grasping: what touch tells a grasp planner about an unknown object.

:mod:`~tactile_envs.perception.mug` explores a mug on the table with the exploration machinery of
Chapter 3 and estimates its main-body dims and handle direction (the planner's psi^O and psi^D
query) without the ground truth. Layer: between ``tactile_envs.envs`` and ``tactile_envs.sim`` /
``tactile_envs.exploration`` (it runs touches in MuJoCo).
"""

from . import mug
from .mug import *  # noqa: F403 - the perception API (mug.__all__)

__all__ = list(mug.__all__)
