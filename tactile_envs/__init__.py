"""tactile-envs: Gymnasium environments for tactile shape estimation and task-oriented grasping.

Layers (imports point down only)::

    scripts/  ->  policies/  ->  tactile_envs.envs  ->  tactile_envs.sim  ->  tactile_envs.objects
                                                                           ->  tactile_envs.gpis

The physics-free core (:mod:`tactile_envs.gpis`, :mod:`tactile_envs.objects`) never imports MuJoCo
or Gymnasium, so the thesis algorithms can be used and tested on their own.
"""

from __future__ import annotations

import os

# Headless machines (no X display): default MuJoCo rendering to EGL unless the user chose a
# backend (MUJOCO_GL=osmesa|egl|glfw). Must happen before mujoco is first imported.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"

from gymnasium.envs.registration import register, registry

#: Every environment id this package registers (tests parametrize over it).
ENV_IDS: tuple[str, ...] = ("TactileExploration-v0", "TaskGrasp-v0")

if "TactileExploration-v0" not in registry:
    register(
        id="TactileExploration-v0",
        entry_point="tactile_envs.envs.tactile_exploration:TactileExplorationEnv",
        max_episode_steps=50,
    )
if "TaskGrasp-v0" not in registry:
    # One grasp per episode: the env terminates after its single step, so no TimeLimit (a limit
    # of 1 would also mark that step as truncated).
    register(id="TaskGrasp-v0", entry_point="tactile_envs.envs.task_grasp:TaskGraspEnv")
