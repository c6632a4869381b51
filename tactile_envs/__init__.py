"""tactile-envs: Gymnasium environments for tactile shape estimation and task-oriented grasping.

Layers (imports point down only; ``docs/design.md`` in the repository has the whole design)::

    scripts/  ->  policies/  ->  tactile_envs.envs  ->  tactile_envs.sim
                                        |                     |
                                        v                     v
                              tactile_envs.exploration  (one episode without physics)
                                        |
                                        v
                              tactile_envs.estimation   (the GPIS shape estimate)
                                        |
                                        v
                      tactile_envs.objects, tactile_envs.gpis
    tactile_envs.perception (a mug's dims and handle by touch): envs -> perception -> sim,
                                                                        exploration
    tactile_envs.validation, tactile_envs.io, tactile_envs.viz: used by every layer

Importing this package registers ``TactileExploration-v0``, ``TaskGrasp-v0`` and
``TouchThenGrasp-v0`` with Gymnasium
(:data:`ENV_IDS`) without loading MuJoCo or the env modules; ``tactile_envs.gpis``, ``.objects``,
``.estimation`` and ``.exploration`` never import MuJoCo, so the thesis's algorithms and the
look-ahead oracle run and are tested without a simulator.
"""

from __future__ import annotations

import os

# Headless machines (no X display): default MuJoCo rendering to EGL unless the user chose a
# backend (MUJOCO_GL=osmesa|egl|glfw). Must happen before mujoco is first imported.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"

from gymnasium.envs.registration import register, registry

#: Every environment id this package registers.
ENV_IDS: tuple[str, ...] = ("TactileExploration-v0", "TaskGrasp-v0", "TouchThenGrasp-v0")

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
if "TouchThenGrasp-v0" not in registry:
    # Ends with its grasp (at most touch_budget + 1 steps): no TimeLimit.
    register(
        id="TouchThenGrasp-v0",
        entry_point="tactile_envs.envs.touch_then_grasp:TouchThenGraspEnv",
    )
