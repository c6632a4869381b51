"""MuJoCo simulation layer: WAM + BarrettHand model assembly, kinematics, touch execution.

Public API::

    WAM_DH, WAM_JOINT_LIMITS, dh_forward_kinematics(q) -> (4, 4)
    build_scene(obj=None, object_pose=None, *, collision="auto") -> Scene
    solve_ik(scene, site, target_pos, approach_dir=None, *, roll_dir=None, ...) -> IKResult
    TouchExecutor(scene, mode="ray" | "physics", standoff, max_travel, force_threshold, noise_std)
        .touch(p, u, rng=None) -> TouchResult
"""

from tactile_envs.sim.ik import IKResult, solve_ik
from tactile_envs.sim.kinematics import (
    WAM_CONTINUOUS_TORQUE,
    WAM_DH,
    WAM_JOINT_LIMITS,
    WAM_LINK_MASS,
    dh_forward_kinematics,
    dh_transform,
)
from tactile_envs.sim.scene import (
    DEFAULT_OBJECT_POSITION,
    HOME_ARM_Q,
    SITE_ALIASES,
    TABLE_TOP_Z,
    TOUCH_HAND_Q,
    Scene,
    build_scene,
)
from tactile_envs.sim.touch import (
    TOUCH_MODES,
    TOUCH_STATUSES,
    TouchExecutor,
    TouchResult,
    default_roll,
)

__all__ = [
    "DEFAULT_OBJECT_POSITION",
    "HOME_ARM_Q",
    "SITE_ALIASES",
    "TABLE_TOP_Z",
    "TOUCH_HAND_Q",
    "TOUCH_MODES",
    "TOUCH_STATUSES",
    "WAM_CONTINUOUS_TORQUE",
    "WAM_DH",
    "WAM_JOINT_LIMITS",
    "WAM_LINK_MASS",
    "IKResult",
    "Scene",
    "TouchExecutor",
    "TouchResult",
    "build_scene",
    "default_roll",
    "dh_forward_kinematics",
    "dh_transform",
    "solve_ik",
]
