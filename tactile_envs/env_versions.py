"""What each registered version of an env is: ``-v1`` today's env, ``-v0`` the first release.

``-v1`` is each env with its class defaults (the behaviour documented in its class docstring).
``-v0`` keeps the ids of the first release resolvable, decided per env by what changed since:

* ``TaskGrasp-v0``: the first release's settings are kwargs, registered as
  :data:`TASK_GRASP_V0_KWARGS` (the free-floating wrist, any yaw, the thesis mugs' codebook,
  friction 1.0, the nominal mug mass, no upright test, grasps executed as demonstrated, tactile
  perception by zero-radius ray touches). What no
  kwarg restores (the mug-table collision model of wall and handle) is in the class docstring.
* ``TouchThenGrasp-v0``: the same kwargs where the env has them
  (:data:`TOUCH_THEN_GRASP_V0_KWARGS`), but the initial touches and the body fit of the mug
  perception, and the friction and mass drawn per reset, are not kwargs: making it warns
  (:data:`V0_DIFFERENCES`).
* ``TactileExploration-v0``: nothing that changed is a kwarg (``obs["last_touch"]``, targets
  left out of the candidate sets), so it is ``TactileExploration-v1`` under its old id and making
  it warns, naming the differences.

Gymnasium itself adds a ``DeprecationWarning`` ("out of date, consider upgrading to v1") to every
``-v0`` make. No kwarg of a first release was removed: every ``-v0`` kwarg is still accepted.

The warning creators are named by string entry points (``tactile_envs.env_versions:NAME``), so
registering them loads neither MuJoCo nor the env modules; they load the env class on first use.
"""

from __future__ import annotations

import copy
import warnings
from typing import Any

from gymnasium import logger

__all__ = [
    "TASK_GRASP_V0_KWARGS",
    "TOUCH_THEN_GRASP_V0_KWARGS",
    "V0_DIFFERENCES",
    "V0_KWARGS",
    "v0_kwargs",
]

#: The upright test off: no tilt of the mug's axis exceeds 180 deg (``GraspConfig``'s fields).
_NO_UPRIGHT_TEST = {"transportation_tilt_limit_deg": 180.0, "delivery_tilt_limit_deg": 180.0}

#: ``TaskGrasp-v0``: the first release's settings as ``TaskGraspEnv`` kwargs. A ``grasp_config``
#: given to ``make`` replaces the registered one (and with it the upright test's 180 deg limits).
TASK_GRASP_V0_KWARGS: dict[str, Any] = {
    "codebook": "thesis",
    "arm": "floating",
    "handle_azimuth_range": None,
    "adapt_grasps": False,
    "friction_range": (1.0, 1.0),
    "mass_range": (1.0, 1.0),
    "grasp_config": _NO_UPRIGHT_TEST,
    "fingertip_radius": 0.0,
}

#: ``TouchThenGrasp-v0``: the first release's settings that ``TouchThenGraspEnv`` has kwargs for.
TOUCH_THEN_GRASP_V0_KWARGS: dict[str, Any] = {
    "codebook": "thesis",
    "arm": "floating",
    "handle_azimuth_range": None,
    "adapt_grasps": False,
    "grasp_config": _NO_UPRIGHT_TEST,
    "fingertip_radius": 0.0,
}

#: The kwargs each ``-v0`` id registers (``-v1``: none, the class defaults).
V0_KWARGS: dict[str, dict[str, Any]] = {
    "TactileExploration-v0": {},
    "TaskGrasp-v0": TASK_GRASP_V0_KWARGS,
    "TouchThenGrasp-v0": TOUCH_THEN_GRASP_V0_KWARGS,
}

#: What a ``-v0`` that warns on make still does differently from its first release.
V0_DIFFERENCES: dict[str, str] = {
    "TactileExploration-v0": (
        "TactileExploration-v0 is TactileExploration-v1 under its first release's id: what "
        "changed since is not a kwarg. Since the first release the observation has "
        "'last_touch' and 'touch_normals', repeated and unreachable targets leave the candidate "
        "sets (info['repeat']), an estimate with no surface counts as one bounding-box diagonal "
        "in the reward, and step after the end raises. Make 'TactileExploration-v1' instead."
    ),
    "TouchThenGrasp-v0": (
        "TouchThenGrasp-v0 registers the first release's floating wrist at any yaw, the thesis "
        "mugs' codebook, grasps executed as demonstrated, no upright test and zero-radius ray "
        "touches, but not what "
        "changed without a kwarg: the mug perception's initial touches and body fit are "
        "today's, friction and mass are drawn per reset (0.5-1.0, 0.8-1.25 x nominal) and the "
        "mug-table collisions are of wall and handle. Make 'TouchThenGrasp-v1' for today's env."
    ),
}


def v0_kwargs(env_id: str) -> dict[str, Any]:
    """A copy of the kwargs ``env_id`` (a ``-v0`` id) registers."""
    return copy.deepcopy(V0_KWARGS[env_id])


class _WarningAlias:
    """An entry point that emits ``message`` as a Gymnasium deprecation, then builds the env (or
    vector env) of ``entry_point``; ``metadata`` is the class's, for ``gymnasium.make``'s checks."""

    def __init__(self, entry_point: str, message: str) -> None:
        self.entry_point = entry_point
        self.message = message

    def _creator(self) -> Any:
        from gymnasium.envs.registration import load_env_creator

        return load_env_creator(self.entry_point)

    @property
    def metadata(self) -> dict[str, Any]:
        return self._creator().metadata

    def __call__(self, **kwargs: Any) -> Any:
        logger.deprecation(self.message)
        return self._creator()(**kwargs)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.entry_point!r})"


# Shown like Gymnasium's own deprecations (Python hides DeprecationWarning outside __main__).
warnings.filterwarnings("once", "", DeprecationWarning, module=r"^tactile_envs\.env_versions$")

tactile_exploration_v0 = _WarningAlias(
    "tactile_envs.envs.tactile_exploration:TactileExplorationEnv",
    V0_DIFFERENCES["TactileExploration-v0"],
)
tactile_exploration_vector_v0 = _WarningAlias(
    "tactile_envs.envs.tactile_exploration_vector:TactileExplorationVectorEnv",
    V0_DIFFERENCES["TactileExploration-v0"],
)
touch_then_grasp_v0 = _WarningAlias(
    "tactile_envs.envs.touch_then_grasp:TouchThenGraspEnv", V0_DIFFERENCES["TouchThenGrasp-v0"]
)
