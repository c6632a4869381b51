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

Importing this package registers ``TactileExploration-v1``, ``TaskGrasp-v1`` and
``TouchThenGrasp-v1`` (today's envs, :data:`LATEST_ENV_IDS`) and their first release's ``-v0`` ids
(:mod:`tactile_envs.env_versions`: what each ``-v0`` is) with Gymnasium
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

from tactile_envs.env_versions import v0_kwargs

#: The current version of each environment: today's behaviour, the class defaults.
LATEST_ENV_IDS: tuple[str, ...] = ("TactileExploration-v1", "TaskGrasp-v1", "TouchThenGrasp-v1")
#: Every environment id this package registers: the current ones, then the first release's.
ENV_IDS: tuple[str, ...] = (
    *LATEST_ENV_IDS,
    "TactileExploration-v0",
    "TaskGrasp-v0",
    "TouchThenGrasp-v0",
)

_EXPLORATION = "tactile_envs.envs.tactile_exploration:TactileExplorationEnv"
_EXPLORATION_VECTOR = "tactile_envs.envs.tactile_exploration_vector:TactileExplorationVectorEnv"
_TASK_GRASP = "tactile_envs.envs.task_grasp:TaskGraspEnv"
_TOUCH_THEN_GRASP = "tactile_envs.envs.touch_then_grasp:TouchThenGraspEnv"


def _register(env_id: str, **spec: object) -> None:
    if env_id not in registry:
        register(id=env_id, **spec)


# An episode of touches: truncated by the TimeLimit at the default touch budget.
_register(
    "TactileExploration-v1",
    entry_point=_EXPLORATION,
    vector_entry_point=_EXPLORATION_VECTOR,
    max_episode_steps=50,
)
# One grasp per episode: the env terminates after its single step, so no TimeLimit (a limit
# of 1 would also mark that step as truncated).
_register("TaskGrasp-v1", entry_point=_TASK_GRASP)
# Ends with its grasp (at most touch_budget + 1 steps): no TimeLimit.
_register("TouchThenGrasp-v1", entry_point=_TOUCH_THEN_GRASP)

# The first release's ids (tactile_envs.env_versions): TactileExploration-v0 is today's env and
# warns on make; TaskGrasp-v0 registers the first release's settings; TouchThenGrasp-v0 registers
# those it has kwargs for and warns about the rest.
_register(
    "TactileExploration-v0",
    entry_point="tactile_envs.env_versions:tactile_exploration_v0",
    vector_entry_point="tactile_envs.env_versions:tactile_exploration_vector_v0",
    max_episode_steps=50,
)
_register("TaskGrasp-v0", entry_point=_TASK_GRASP, kwargs=v0_kwargs("TaskGrasp-v0"))
_register(
    "TouchThenGrasp-v0",
    entry_point="tactile_envs.env_versions:touch_then_grasp_v0",
    kwargs=v0_kwargs("TouchThenGrasp-v0"),
)
