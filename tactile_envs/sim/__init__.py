"""MuJoCo simulation layer: WAM + BarrettHand model assembly, kinematics, touch execution.

Public API::

    WAM_DH, WAM_JOINT_LIMITS, dh_forward_kinematics(q) -> (4, 4)
    build_scene(obj=None, object_pose=None, *, collision="auto") -> Scene
    solve_ik(scene, site, target_pos, approach_dir=None, *, roll_dir=None, ...) -> IKResult
    TouchExecutor(scene, mode="ray" | "physics", standoff, max_travel, force_threshold, noise_std)
        .touch(p, u, rng=None) -> TouchResult
    build_grasp_scene(mug, ...) -> GraspScene     (free mug, free-floating BarrettHand wrist)
    execute_grasp(scene, grasp, task, ...) -> GraspOutcome; PRESHAPES (BarrettHand hand poses)
    ferrari_canny(positions, normals, mu, centre, ...) -> GraspQuality (force closure, epsilon)

The grasp record psi that ``execute_grasp`` reads and writes is laid out in
:mod:`tactile_envs.grasp_records`; the scripted demonstrator is a policy,
:class:`policies.grasping.ScriptedDemonstrator`.
"""

from tactile_envs.sim.grasp import execute_grasp
from tactile_envs.sim.grasp_quality import GraspQuality, ferrari_canny
from tactile_envs.sim.grasp_scene import GraspScene, build_grasp_scene
from tactile_envs.sim.hand import PRESHAPES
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
    "PRESHAPES",
    "SITE_ALIASES",
    "TABLE_TOP_Z",
    "TOUCH_HAND_Q",
    "TOUCH_MODES",
    "TOUCH_STATUSES",
    "WAM_CONTINUOUS_TORQUE",
    "WAM_DH",
    "WAM_JOINT_LIMITS",
    "WAM_LINK_MASS",
    "GraspQuality",
    "GraspScene",
    "IKResult",
    "Scene",
    "TouchExecutor",
    "TouchResult",
    "build_grasp_scene",
    "ferrari_canny",
    "build_scene",
    "default_roll",
    "dh_forward_kinematics",
    "dh_transform",
    "execute_grasp",
    "solve_ik",
]
