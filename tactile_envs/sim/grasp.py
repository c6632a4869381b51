"""Task-oriented grasp execution, scoring and the scripted demonstrator (thesis Chapter 4).

Hand poses (Section 4.4.1, Fig. 4.2) as BarrettHand preshapes: :data:`PRESHAPES`.

A grasp is the hand-kinematics part psi^R of a grasp record (Eq. 4.5, Table 4.6): initial joint
positions (spread, F1, F2, F3 proximal), closing velocity of each finger, and the palm pose relative
to the centre of the mug's main body (world/WAM-base axes). :func:`execute_grasp` runs it in MuJoCo
(:mod:`tactile_envs.sim.grasp_scene`): approach along the palm normal, close the fingers at their
velocities (the servo targets ramp; F3, the thumb, is demonstrated slower, Section 4.7.3), lift,
hold, then push the mug with disturbance forces, and returns a :class:`GraspOutcome`:

* **finger lock**: after closing, the proximal joints get a brake (dry friction up to
  ``finger_brake_torque``): the BH8-282's worm drives are not back-drivable, so a closed finger
  keeps its angle under load instead of yielding at the servo's 2 N m torque limit;
* **lift test** (robosuite's > 4 cm): the body centre is more than ``lift_threshold`` above its
  resting height during the whole ``hold_time`` (2 s) after the lift;
* **disturbance test** (DexGraspBench): from the held state, a force of ``disturbance_scale`` times
  the mug's weight is applied at its centre of mass along +x, -x, +y, -y, +z, -z in turn (each
  from the same saved state, for ``disturbance_time``); a direction is resisted when the mug moves
  less than ``disturbance_tolerance`` and turns less than ``disturbance_max_rotation_deg`` relative
  to the palm;
* **task constraint** (Section 4.7.3): delivery = side approach (palm normal within
  ``side_tolerance_deg`` of horizontal) and no finger or palm contact on the handle; transportation
  = top approach (palm normal within ``top_tolerance_deg`` of straight down), no contact with the
  lip (the top ``lip_band`` of the wall) or the handle, and the thumb opposite the handle (F3's
  horizontal direction from the palm centre within ``thumb_tolerance_deg`` of minus the handle
  direction). Contacts are monitored from the first touch to the end of the hold.

The scripted demonstrator (:class:`ScriptedDemonstrator`) plays the thesis's human trainer: for a
mug and a task it samples the mug's yaw, the approach direction relative to the handle, the grasp
height/stand-off and the finger velocities within the rules of Section 4.7.3, executes the grasp and
keeps it as a grasp record psi if it succeeded.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from tactile_envs.sim.grasp_scene import GraspScene, build_grasp_scene

__all__ = [
    "DEFAULT_GRASP_CONFIG",
    "DISTURBANCE_DIRECTIONS",
    "PRESHAPES",
    "PROX_MAX",
    "RAW_GRASP_HIGH",
    "RAW_GRASP_LOW",
    "TASK_NAMES",
    "GraspConfig",
    "GraspOutcome",
    "HandPreshape",
    "ScriptedDemonstrator",
    "collect_demonstrations",
    "demonstration_trial",
    "execute_grasp",
    "grasp_from_record",
    "grasp_record",
    "preferred_approach",
    "record_approach",
]

#: Task names in one-hot order (thesis: transportation [1, 0], delivery [0, 1]); the same order as
#: :data:`policies.som.DEFAULT_TASK_NAMES` (the sim layer does not import policies).
TASK_NAMES: tuple[str, str] = ("transportation", "delivery")
#: Upper limit of the proximal joints (140 deg).
PROX_MAX = 2.443
#: Size of the BarrettHand for the "upper part" rule of Section 4.7.3 (palm length, m).
BHAND_SIZE = 0.10
# palm-frame geometry used by the demonstrator (from bhand.xml)
_F3_BASE_Y = -0.050
_KNUCKLE_R = 0.0105
_FINGER_REACH = 0.134  # proximal + distal + tip radius, straight finger (m)


@dataclass(frozen=True)
class HandPreshape:
    """A BarrettHand preshape (Section 4.4.1): spread angle and initial proximal angles (rad)."""

    name: str
    spread: float
    prox: tuple[float, float, float]
    description: str

    @property
    def joint_init(self) -> np.ndarray:
        """``(spread, F1, F2, F3)`` as stored in the grasp record's ``joint_init`` field."""
        return np.array([self.spread, *self.prox])


_HALF_CLOSED = 0.5 * PROX_MAX
#: The four hand poses of Fig. 4.2. Readings: "spread out" = 90 deg (F1 and F2 opposite each other,
#: the lateral opening between their knuckles is 129 mm, enough for every mug body of Tables
#: 4.5/4.7; F3 at right angles), "fully spread out" = 180 deg (F1, F2 beside F3, all three curling
#: the same way: a hook for elongated parts), "a certain angle" = 60 deg (the three fingers at
#: ~120 deg, the classic spherical preshape). "Half close" = half of the proximal range (70 deg)
#: for the two-finger thumb pose; for the disk pose the tips of a 60-deg hand would meet at ~21 deg,
#: so half of that (0.18 rad) is used.
PRESHAPES: dict[str, HandPreshape] = {
    "wrap": HandPreshape(
        "wrap",
        0.5 * math.pi,
        (0.0, 0.0, 0.0),
        "F1/F2 spread out at 90 deg, hand fully open: box or cylinder bodies from the side",
    ),
    "two_finger_thumb": HandPreshape(
        "two_finger_thumb",
        math.pi,
        (_HALF_CLOSED, _HALF_CLOSED, _HALF_CLOSED),
        "F1/F2 fully spread (180 deg, beside F3), half closed: elongated parts (handles)",
    ),
    "ball": HandPreshape(
        "ball",
        math.pi / 3.0,
        (0.0, 0.0, 0.0),
        "F1/F2 at 60 deg, hand fully open: balls and cylinders from the top (mug pick-and-place)",
    ),
    "disk": HandPreshape(
        "disk",
        math.pi / 3.0,
        (0.18, 0.18, 0.18),
        "F1/F2 at 60 deg, half closed: small disks (caps) and bottlenecks",
    ),
}
#: Preshape the demonstrator uses for each task (Section 4.4.1: wrap from the side for delivery,
#: ball from the top for pick-and-place).
TASK_PRESHAPE = {"delivery": "wrap", "transportation": "ball"}

DISTURBANCE_DIRECTIONS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float
)

#: Bounds of the raw grasp parameters (:func:`grasp_from_record` layout, 14 numbers):
#: joint_init (4), finger_velocity (3), hand_position (3, m from the body centre), quaternion (4).
RAW_GRASP_LOW = np.array([0, 0, 0, 0, 0.2, 0.2, 0.2, -0.3, -0.3, -0.3, -1, -1, -1, -1], dtype=float)
RAW_GRASP_HIGH = np.array(
    [math.pi, PROX_MAX, PROX_MAX, PROX_MAX, 4.0, 4.0, 4.0, 0.3, 0.3, 0.3, 1, 1, 1, 1], dtype=float
)


@dataclass(frozen=True)
class GraspConfig:
    """Timing and scoring parameters of :func:`execute_grasp` (module docstring).

    Lengths in metres, times in seconds, angles in degrees, torques in N m.
    ``approach_distance``: pre-grasp stand-back along the palm normal; ``approach_time``,
    ``close_time_max`` (longest finger ramp), ``settle_time`` (after the ramps), ``lift_height``
    (10 cm), ``lift_time``, ``hold_time`` (2 s) and ``lift_threshold`` (4 cm, robosuite) of the lift
    test; ``disturbance_scale`` (x mug weight; 0 disables the test), ``disturbance_time`` per
    direction, ``disturbance_tolerance`` and ``disturbance_max_rotation_deg`` (largest motion of
    the mug relative to the palm still counted as held); ``side_tolerance_deg`` /
    ``top_tolerance_deg`` (palm normal vs horizontal / vertical), ``thumb_tolerance_deg`` (thumb vs
    minus the handle), ``lip_band`` (top of the wall counted as the lip); ``finger_brake_torque``
    (worm-drive lock after closing); ``contact_every``: contacts are classified every this many
    physics steps (10 ms at 5).
    """

    approach_distance: float = 0.08
    approach_time: float = 0.3
    close_time_max: float = 1.6
    settle_time: float = 0.15
    lift_height: float = 0.10
    lift_time: float = 0.5
    hold_time: float = 2.0
    lift_threshold: float = 0.04
    disturbance_scale: float = 2.0
    disturbance_time: float = 0.4
    disturbance_tolerance: float = 0.02
    disturbance_max_rotation_deg: float = 20.0
    side_tolerance_deg: float = 30.0
    top_tolerance_deg: float = 30.0
    thumb_tolerance_deg: float = 45.0
    lip_band: float = 0.008
    finger_brake_torque: float = 10.0
    contact_every: int = 5

    def __post_init__(self) -> None:
        for name, val in asdict(self).items():
            if name == "contact_every":
                if not (isinstance(val, int) and val >= 1):
                    raise ValueError(f"contact_every must be an int >= 1, got {val!r}")
                continue
            if not (isinstance(val, int | float) and math.isfinite(val) and val >= 0):
                raise ValueError(f"GraspConfig.{name} must be a finite number >= 0, got {val!r}")
        for name in ("approach_time", "lift_time", "close_time_max"):
            if getattr(self, name) <= 0:
                raise ValueError(f"GraspConfig.{name} must be > 0")


DEFAULT_GRASP_CONFIG = GraspConfig()


@dataclass
class GraspOutcome:
    """Result of one grasp trial (module docstring for the criteria)."""

    lifted: bool
    lift_height: float
    min_hold_height: float
    disturbance_resisted: np.ndarray
    approach_ok: bool
    handle_contact: bool
    lip_contact: bool
    thumb_ok: bool
    task_ok: bool
    contact_fingers: tuple[str, ...]
    strain_gauge: np.ndarray
    final_joints: dict[str, float]
    success: bool
    task: str
    sim_time: float
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def disturbance_fraction(self) -> float:
        """Share of the six disturbance directions resisted (0 when not lifted)."""
        return float(np.mean(self.disturbance_resisted)) if self.lifted else 0.0


# ------------------------------------------------------------------------------------ helpers
def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    r = np.empty(9)
    mujoco.mju_quat2Mat(r, np.asarray(q, dtype=float) / np.linalg.norm(q))
    return r.reshape(3, 3)


def _mat_to_quat(r: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(r, dtype=float).ravel())
    return q if q[0] >= 0 else -q


def _smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def _check_task(task: object) -> str:
    if isinstance(task, str) and task in TASK_NAMES:
        return task
    if isinstance(task, int | np.integer) and not isinstance(task, bool) and 0 <= task < 2:
        return TASK_NAMES[int(task)]
    raise ValueError(f"task must be one of {TASK_NAMES} or its index 0/1, got {task!r}")


def _handle_dir_world(scene: GraspScene) -> np.ndarray:
    _, r = scene.object_pose()
    h = r @ np.asarray(scene.obj.handle_direction, dtype=float)
    h[2] = 0.0
    return h / max(np.linalg.norm(h), 1e-12)


def record_approach(task: str, rotation: np.ndarray) -> np.ndarray:
    """Approach direction psi^D of Section 4.7.3 from a palm rotation (world axes).

    Side (delivery): the hand's pointing direction (palm normal). Top (transportation): the
    pointing direction of the thumb's base, i.e. the horizontal direction from the palm centre to
    F3 (``-y`` of the palm frame).
    """
    task = _check_task(task)
    r = np.asarray(rotation, dtype=float).reshape(3, 3)
    if task == "delivery":
        return r[:, 2] / np.linalg.norm(r[:, 2])
    t = -r[:, 1].copy()
    t[2] = 0.0
    n = np.linalg.norm(t)
    return t / n if n > 1e-9 else -r[:, 1]


def preferred_approach(task: object, handle_direction: Sequence[float]) -> np.ndarray:
    """The approach direction the task rules of Section 4.7.3 ask for, given the handle direction.

    Delivery: the hand on the side away from the handle, pointing at it (psi^D = handle
    direction); transportation: the thumb opposite the handle (psi^D = minus the handle direction).
    This is the query a planner gives :meth:`policies.som.GraspCodebook.select` (the thesis: "the
    approaching directions are used to represent the orientations of the objects").
    """
    task = _check_task(task)
    h = np.asarray(handle_direction, dtype=float).reshape(-1)
    if h.shape != (3,) or not np.all(np.isfinite(h)):
        raise ValueError(f"handle_direction must be 3 finite numbers, got {handle_direction!r}")
    h = h.copy()
    h[2] = 0.0
    n = np.linalg.norm(h)
    if n < 1e-9:
        raise ValueError(f"handle_direction must have a horizontal component, got {h}")
    h /= n
    return h if task == "delivery" else -h


# ------------------------------------------------------------------------------------ records
def grasp_from_record(record: Sequence[float]) -> dict[str, np.ndarray]:
    """Execution parameters from a 25-number grasp record psi (Table 4.6 layout) or 14 raw numbers.

    Returns ``joint_init`` (4), ``finger_velocity`` (3), ``hand_position`` (3), ``hand_quaternion``
    (4). Raises ValueError naming the problem for a wrong length, non-finite values, a zero
    quaternion, negative velocities or joints outside their ranges.
    """
    try:
        r = np.asarray(record, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError(
            f"a grasp must be a sequence of numbers, got {type(record).__name__}"
        ) from None
    if r.size == 25:
        r = r[8:22]  # joint_init .. hand_quaternion (the strain gauges are an output)
    if r.size != 14:
        raise ValueError(
            f"a grasp is a 25-number record psi or 14 raw numbers (joint_init 4, finger_velocity "
            f"3, hand_position 3, hand_quaternion 4), got {r.size} numbers"
        )
    if not np.all(np.isfinite(r)):
        raise ValueError(f"grasp parameters contain NaN or infinite values: {r}")
    g = {
        "joint_init": r[0:4].copy(),
        "finger_velocity": r[4:7].copy(),
        "hand_position": r[7:10].copy(),
        "hand_quaternion": r[10:14].copy(),
    }
    if np.linalg.norm(g["hand_quaternion"]) < 1e-6:
        raise ValueError("hand_quaternion must be non-zero")
    g["hand_quaternion"] /= np.linalg.norm(g["hand_quaternion"])
    if np.any(g["finger_velocity"] <= 0):
        raise ValueError(f"finger_velocity must be > 0 rad/s, got {g['finger_velocity']}")
    lo, hi = RAW_GRASP_LOW[:4] - 1e-6, RAW_GRASP_HIGH[:4] + 1e-6
    if np.any(g["joint_init"] < lo) or np.any(g["joint_init"] > hi):
        raise ValueError(
            f"joint_init {g['joint_init']} outside spread [0, pi], proximal [0, {PROX_MAX}] rad"
        )
    return g


def grasp_record(
    task: str,
    object_dims: Sequence[float],
    grasp: dict[str, np.ndarray],
    strain_gauge: Sequence[float],
) -> np.ndarray:
    """The 25-number record psi (Eq. 4.5, Table 4.6 order) of an executed grasp."""
    task = _check_task(task)
    code = np.zeros(2)
    code[TASK_NAMES.index(task)] = 1.0
    rot = _quat_to_mat(grasp["hand_quaternion"])
    q = np.asarray(grasp["hand_quaternion"], dtype=float)
    q = q / np.linalg.norm(q)
    q = q if q[0] >= 0 else -q
    return np.concatenate(
        [
            code,
            record_approach(task, rot),
            np.asarray(object_dims, dtype=float),
            grasp["joint_init"],
            grasp["finger_velocity"],
            grasp["hand_position"],
            q,
            np.asarray(strain_gauge, dtype=float),
        ]
    )


# ------------------------------------------------------------------------------------ execution
class _ContactMonitor:
    """Accumulates which hand links touched which mug parts (and the lip)."""

    def __init__(self, scene: GraspScene, lip_band: float) -> None:
        self.scene = scene
        self.handle = False
        self.lip = False
        self.fingers: set[str] = set()
        self.first_touch: float | None = None
        self.lip_z = float(scene.obj.dims[2]) - lip_band if hasattr(scene.obj, "dims") else np.inf

    def update(self, t: float) -> None:
        d, sc = self.scene.data, self.scene
        n = d.ncon
        if n == 0:
            return
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        for k in range(n):
            a, b = int(g1[k]), int(g2[k])
            if a in sc.part_of_geom and b in sc.hand_geom_finger:
                part, link = sc.part_of_geom[a], sc.hand_geom_finger[b]
            elif b in sc.part_of_geom and a in sc.hand_geom_finger:
                part, link = sc.part_of_geom[b], sc.hand_geom_finger[a]
            else:
                continue
            if self.first_touch is None:
                self.first_touch = t
            self.fingers.add(link)
            if part == "handle":
                self.handle = True
            elif part == "wall":
                p, r = sc.object_pose()
                local = (d.contact.pos[k] - p) @ r
                if local[2] > self.lip_z:
                    self.lip = True


def _relative_pose(scene: GraspScene) -> tuple[np.ndarray, np.ndarray]:
    p, r = scene.object_pose()
    pp, pr = scene.palm_pose()
    return pr.T @ (p - pp), pr.T @ r


def execute_grasp(
    scene: GraspScene,
    grasp: Sequence[float] | dict[str, np.ndarray],
    task: object,
    *,
    yaw: float = 0.0,
    config: GraspConfig = DEFAULT_GRASP_CONFIG,
    frames: list[np.ndarray] | None = None,
    frame_size: tuple[int, int] = (480, 360),
) -> GraspOutcome:
    """Run one grasp trial in ``scene`` with the mug at ``yaw`` and score it (module docstring).

    ``grasp``: a 25-number record, 14 raw numbers or a :func:`grasp_from_record` dict. The palm
    target is the mug's body centre plus ``hand_position`` (world axes), oriented by
    ``hand_quaternion``. Deterministic: the same inputs give the same outcome. If ``frames`` is a
    list, an RGB image of the held grasp (before the disturbances) is appended to it.
    """
    task = _check_task(task)
    g = grasp if isinstance(grasp, dict) else grasp_from_record(grasp)
    if not isinstance(config, GraspConfig):
        raise TypeError(f"config must be a GraspConfig, got {type(config).__name__}")
    m, d = scene.model, scene.data
    dt = m.opt.timestep
    mujoco.mj_resetData(m, d)
    scene.place_object(float(yaw))
    rot = _quat_to_mat(g["hand_quaternion"])
    mujoco.mj_forward(m, d)
    centre0 = scene.object_centre()
    target = centre0 + g["hand_position"]
    pre = target - config.approach_distance * rot[:, 2]
    spread = float(g["joint_init"][0])
    prox0 = np.asarray(g["joint_init"][1:4], dtype=float)
    vel = np.asarray(g["finger_velocity"], dtype=float)
    scene.set_hand_joints(spread, tuple(prox0))
    scene.set_palm_pose(pre, rot, teleport=True)
    mujoco.mj_forward(m, d)
    prox_dofs = [scene.hand_dof_adr[f"f{k}_prox"] for k in (1, 2, 3)]
    m.dof_frictionloss[prox_dofs] = 0.0
    mon = _ContactMonitor(scene, config.lip_band)
    t = 0.0
    step = 0

    def advance(n: int) -> None:
        nonlocal t, step
        for _ in range(n):
            mujoco.mj_step(m, d)
            t += dt
            step += 1
            if step % config.contact_every == 0:
                mon.update(t)

    # approach
    n_app = max(1, round(config.approach_time / dt))
    for i in range(n_app):
        s = _smoothstep((i + 1) / n_app)
        scene.set_palm_pose(pre + s * (target - pre), rot)
        advance(1)
    # close: servo targets ramp at the finger velocities up to the joint limit
    act = [scene.hand_actuator_ids[f"f{k}"] for k in (1, 2, 3)]
    n_close = max(
        1, round(min(config.close_time_max, float(np.max((PROX_MAX - prox0) / vel))) / dt)
    )
    for i in range(n_close):
        tc = (i + 1) * dt
        for k in range(3):
            d.ctrl[act[k]] = min(PROX_MAX, prox0[k] + vel[k] * tc)
        advance(1)
    for k in range(3):
        d.ctrl[act[k]] = PROX_MAX
    advance(max(1, round(config.settle_time / dt)))
    strain = scene.strain_gauges()
    # the BH8-282's worm drives cannot be back-driven: once closed, a finger holds its angle
    # (modelled as a joint brake, dry friction up to finger_brake_torque)
    m.dof_frictionloss[prox_dofs] = config.finger_brake_torque
    # lift
    n_lift = max(1, round(config.lift_time / dt))
    up = np.array([0.0, 0.0, config.lift_height])
    for i in range(n_lift):
        scene.set_palm_pose(target + _smoothstep((i + 1) / n_lift) * up, rot)
        advance(1)
    # hold
    z0 = centre0[2]
    min_h = np.inf
    n_hold = max(1, round(config.hold_time / dt))
    for _ in range(n_hold):
        advance(1)
        if step % config.contact_every == 0:
            min_h = min(min_h, scene.object_centre()[2] - z0)
    height = float(scene.object_centre()[2] - z0)
    min_h = float(min(min_h, height))
    lifted = bool(min_h > config.lift_threshold)
    if frames is not None:
        frames.append(scene.render(*frame_size))
    # disturbances, each from the held state
    resisted = np.zeros(6, dtype=bool)
    motion: list[tuple[float, float]] = []
    if lifted and config.disturbance_scale > 0:
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        saved = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, saved, spec)
        ctrl = d.ctrl.copy()
        mocap = (d.mocap_pos.copy(), d.mocap_quat.copy())
        p_ref, r_ref = _relative_pose(scene)
        force = config.disturbance_scale * scene.mass * float(np.linalg.norm(m.opt.gravity))
        n_dist = max(1, round(config.disturbance_time / dt))
        b = scene.object_body_id
        for j, u in enumerate(DISTURBANCE_DIRECTIONS):
            mujoco.mj_setState(m, d, saved, spec)
            d.ctrl[:] = ctrl
            d.mocap_pos[:], d.mocap_quat[:] = mocap
            d.xfrc_applied[b, :3] = force * u
            for _ in range(n_dist):
                mujoco.mj_step(m, d)
            d.xfrc_applied[b, :] = 0.0
            p_now, r_now = _relative_pose(scene)
            rot_err = np.degrees(
                np.arccos(np.clip((np.trace(r_ref.T @ r_now) - 1.0) / 2.0, -1.0, 1.0))
            )
            motion.append((float(np.linalg.norm(p_now - p_ref)), float(rot_err)))
            resisted[j] = bool(
                np.linalg.norm(p_now - p_ref) < config.disturbance_tolerance
                and rot_err < config.disturbance_max_rotation_deg
            )
        mujoco.mj_setState(m, d, saved, spec)
        mujoco.mj_forward(m, d)
    m.dof_frictionloss[prox_dofs] = 0.0
    # task constraint
    z_palm = rot[:, 2]
    if task == "delivery":
        approach_ok = bool(abs(z_palm[2]) < math.sin(math.radians(config.side_tolerance_deg)))
    else:
        approach_ok = bool(z_palm[2] < -math.cos(math.radians(config.top_tolerance_deg)))
    h = _handle_dir_world(scene) if hasattr(scene.obj, "handle_direction") else None
    thumb_ok = True
    if task == "transportation" and h is not None:
        thumb = record_approach("transportation", rot)
        thumb_ok = bool(thumb @ h < -math.cos(math.radians(config.thumb_tolerance_deg)))
    if task == "delivery":
        task_ok = approach_ok and not mon.handle
    else:
        task_ok = approach_ok and not mon.handle and not mon.lip and thumb_ok
    disturbed_ok = bool(config.disturbance_scale <= 0 or resisted.all())
    success = bool(lifted and task_ok and disturbed_ok)
    return GraspOutcome(
        lifted=lifted,
        lift_height=height,
        min_hold_height=min_h,
        disturbance_resisted=resisted,
        approach_ok=approach_ok,
        handle_contact=mon.handle,
        lip_contact=mon.lip,
        thumb_ok=thumb_ok,
        task_ok=bool(task_ok),
        contact_fingers=tuple(sorted(mon.fingers)),
        strain_gauge=np.asarray(strain, dtype=float),
        final_joints=scene.hand_joint_positions(),
        success=success,
        task=task,
        sim_time=t,
        info={"first_touch": mon.first_touch, "disturbance_motion": motion},
    )


# ------------------------------------------------------------------------------------ demonstrator
def _body_radius(obj: Any, direction_local: np.ndarray) -> float:
    """Outer radius of the elliptic body along a horizontal direction of the mug's frame."""
    a, b = obj.body_radii
    u = np.asarray(direction_local[:2], dtype=float)
    u = u / np.linalg.norm(u)
    return float(1.0 / math.sqrt((u[0] / a) ** 2 + (u[1] / b) ** 2))


def _f1_base_radius(spread: float, shift: float) -> float:
    """Distance of F1's proximal joint from the body axis, palm shifted ``shift`` towards F3."""
    x = 0.025 + 0.05 * math.sin(spread)
    y = 0.05 * math.cos(spread) - shift  # the palm moves towards F3 (-y), F1 sits at +y
    return math.hypot(x, y)


def _yaw_rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def demonstration_trial(
    obj: Any, task: object, rng: np.random.Generator, yaw: float | None = None
) -> tuple[float, dict[str, np.ndarray]]:
    """Sample one demonstrated grasp (mug yaw + psi^R) following the rules of Section 4.7.3.

    Delivery (wrap preshape, side): the hand on the side away from the handle pointing at it,
    rotated by up to +-25 deg from it; palm normal horizontal with F3 up; palm height in the upper
    part (F3 passes 4-14 mm over the lip; for mugs taller than :data:`BHAND_SIZE` this is the
    "upper part" of Fig. 4.16a); palm 12-40 mm off the body (closer, the distal links wrap round
    to the handle). Transportation (ball preshape,
    top): palm facing down 8-28 mm over the lip (higher for short mugs so the open fingertips clear
    the table), the thumb within +-20 deg of opposite the handle, the palm shifted towards the thumb
    so that F3's knuckle clears the lip, the spread 60-75 deg (wider where F1/F2's knuckles would
    otherwise land on the lip of a wide mug). Finger velocities: F1 = F2 in 1.6-2.4 rad/s, the
    thumb F3 at 0.75-0.9 of that (Section 4.7.3: the thumb a little slower).

    ``yaw``: the mug's yaw; None draws it uniformly (it is drawn from ``rng`` either way, so the
    random stream does not depend on it). Returns ``(yaw, grasp)`` with the grasp as in
    :func:`grasp_from_record`.
    """
    task = _check_task(task)
    if not all(hasattr(obj, k) for k in ("dims", "body_radii", "handle_direction")):
        raise TypeError(f"the demonstrator needs a MugObject, got {type(obj).__name__}")
    height = float(obj.dims[2])
    drawn = float(rng.uniform(-math.pi, math.pi))
    yaw = drawn if yaw is None else float(yaw)
    ry = _yaw_rot(yaw)
    h_local = np.asarray(obj.handle_direction, dtype=float)
    h = ry @ h_local
    v12 = float(rng.uniform(1.6, 2.4))
    vel = np.array([v12, v12, v12 * rng.uniform(0.75, 0.9)])
    ez = np.array([0.0, 0.0, 1.0])
    if task == "delivery":
        pre = PRESHAPES[TASK_PRESHAPE["delivery"]]
        delta = math.radians(rng.uniform(-25.0, 25.0))
        d = _yaw_rot(delta) @ h  # pointing direction (horizontal, towards the handle side)
        y_axis = -ez  # F3 at -y: F3 on top
        x_axis = np.cross(y_axis, d)
        rot = np.stack([x_axis, y_axis, d], axis=1)
        r_body = _body_radius(obj, ry.T @ d)
        standoff = r_body + rng.uniform(0.012, 0.040)
        f3_clear = rng.uniform(0.004, 0.014)
        z_rel = height / 2.0 - (-_F3_BASE_Y - _KNUCKLE_R) + f3_clear  # F3 knuckle over the lip
        pos = -standoff * d + np.array([0.0, 0.0, z_rel])
    else:
        pre = PRESHAPES[TASK_PRESHAPE["transportation"]]
        spread = float(rng.uniform(pre.spread, pre.spread + math.radians(15.0)))
        delta = math.radians(rng.uniform(-20.0, 20.0))
        thumb = _yaw_rot(delta) @ (-h)
        z_axis = -ez
        y_axis = -thumb
        x_axis = np.cross(y_axis, z_axis)
        rot = np.stack([x_axis, y_axis, z_axis], axis=1)
        r_t = _body_radius(obj, ry.T @ thumb)
        shift = max(0.0, r_t - (-_F3_BASE_Y - _KNUCKLE_R) + 0.004) + rng.uniform(0.0, 0.006)
        # widen the spread until F1/F2's knuckles clear the lip too (wide mugs such as Pluto)
        r_max = max(obj.body_radii)
        while (
            spread < 0.5 * math.pi and _f1_base_radius(spread, shift) - _KNUCKLE_R < r_max + 0.004
        ):
            spread += math.radians(2.0)
        gap_min = max(0.008, _FINGER_REACH + 0.012 - height)
        gap = gap_min + rng.uniform(0.0, 0.02)
        pos = shift * thumb + np.array([0.0, 0.0, height / 2.0 + gap])
    joint_init = pre.joint_init
    if task == "transportation":
        joint_init = np.array([spread, *pre.prox])
    grasp = {
        "joint_init": joint_init,
        "finger_velocity": vel,
        "hand_position": pos,
        "hand_quaternion": _mat_to_quat(rot),
    }
    return yaw, grasp


class ScriptedDemonstrator:
    """The thesis's human trainer, scripted in MuJoCo (Section 4.4, 4.7.3).

    ``demonstrate(obj, task, rng)`` samples :func:`demonstration_trial` grasps and executes them
    until one succeeds (at most ``max_attempts``) and returns its record psi (or None).
    ``__call__(failed_record)`` is the Section 4.6.2 update contract of
    :meth:`policies.som.MultiStepSOM.update`: it reads the task, the novel object's dims and (from
    the approach direction) the mug's orientation from the failed record, demonstrates on a mug of
    those dims in that orientation and returns the successful record.
    """

    def __init__(
        self,
        *,
        config: GraspConfig = DEFAULT_GRASP_CONFIG,
        max_attempts: int = 20,
        seed: int | np.random.Generator | None = 0,
        object_factory: Callable[[np.ndarray], Any] | None = None,
    ) -> None:
        if not (isinstance(max_attempts, int) and max_attempts >= 1):
            raise ValueError(f"max_attempts must be an int >= 1, got {max_attempts!r}")
        self.config = config
        self.max_attempts = max_attempts
        self.rng = np.random.default_rng(seed)
        self.object_factory = object_factory
        self._scenes: dict[Any, GraspScene] = {}
        self.n_trials_ = 0

    def scene_for(self, obj: Any) -> GraspScene:
        """A cached grasp scene for ``obj`` (keyed by its name and dims)."""
        key = (getattr(obj, "name", id(obj)), tuple(np.round(getattr(obj, "dims", (0, 0, 0)), 6)))
        if key not in self._scenes:
            self._scenes[key] = build_grasp_scene(obj)
        return self._scenes[key]

    def demonstrate(
        self,
        obj: Any,
        task: object,
        rng: np.random.Generator | None = None,
        yaw: float | None = None,
    ) -> tuple[np.ndarray, GraspOutcome, float] | None:
        """One successful demonstration ``(record, outcome, yaw)`` on ``obj`` (at ``yaw`` if
        given, else random yaws), or None."""
        rng = self.rng if rng is None else rng
        task = _check_task(task)
        scene = self.scene_for(obj)
        for _ in range(self.max_attempts):
            yaw_k, grasp = demonstration_trial(obj, task, rng, yaw)
            self.n_trials_ += 1
            out = execute_grasp(scene, grasp, task, yaw=yaw_k, config=self.config)
            if out.success:
                return grasp_record(task, obj.dims, grasp, out.strain_gauge), out, yaw_k
        return None

    def __call__(self, failed_record: np.ndarray) -> np.ndarray:
        rec = np.asarray(failed_record, dtype=float).reshape(-1)
        if rec.size != 25 or not np.all(np.isfinite(rec)):
            raise ValueError(
                f"failed_record must be a finite 25-number grasp record, got {rec.size}"
            )
        task = TASK_NAMES[int(np.argmax(rec[0:2]))]
        dims = rec[5:8]
        if self.object_factory is not None:
            obj = self.object_factory(dims)
        else:
            from tactile_envs.objects import make_mug

            obj = make_mug(dims, units="m", name="mug_demo")
        # teach the grasp for the situation that failed: the failed record's approach direction
        # gives the mug's orientation (delivery: towards the handle; transportation: away from it)
        a = rec[2:5].copy()
        a[2] = 0.0
        yaw = None
        if np.linalg.norm(a) > 1e-6:
            h_world = a if task == "delivery" else -a
            h_local = np.asarray(obj.handle_direction, dtype=float)
            yaw = math.atan2(h_world[1], h_world[0]) - math.atan2(h_local[1], h_local[0])
        got = self.demonstrate(obj, task, yaw=yaw)
        if got is None:
            raise RuntimeError(
                f"the scripted demonstrator found no successful {task} grasp on a mug of dims "
                f"{np.round(dims, 4).tolist()} m in {self.max_attempts} attempts"
            )
        return got[0]


def collect_demonstrations(
    obj: Any,
    task: object,
    n: int,
    seed: int,
    *,
    config: GraspConfig = DEFAULT_GRASP_CONFIG,
    max_attempts: int | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """``n`` successful demonstrations on one mug and task: records ``(n, 25)`` and statistics.

    Trials are drawn from ``np.random.default_rng(seed)`` until ``n`` succeed or ``max_attempts``
    (default ``8 n``) trials were run (then fewer rows are returned). Statistics: ``trials``,
    ``successes``, ``lifted``, ``task_ok``, ``yaws`` of the kept grasps.
    """
    task = _check_task(task)
    if not (isinstance(n, int | np.integer) and n >= 0):
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    rng = np.random.default_rng(seed)
    scene = build_grasp_scene(obj)
    limit = 8 * int(n) if max_attempts is None else int(max_attempts)
    recs, yaws = [], []
    stats = {"trials": 0, "successes": 0, "lifted": 0, "task_ok": 0}
    while len(recs) < n and stats["trials"] < limit:
        yaw, grasp = demonstration_trial(obj, task, rng)
        out = execute_grasp(scene, grasp, task, yaw=yaw, config=config)
        stats["trials"] += 1
        stats["lifted"] += int(out.lifted)
        stats["task_ok"] += int(out.task_ok)
        if out.success:
            stats["successes"] += 1
            recs.append(grasp_record(task, obj.dims, grasp, out.strain_gauge))
            yaws.append(yaw)
    scene.close()
    stats["yaws"] = yaws
    return np.asarray(recs, dtype=float).reshape(-1, 25), stats


def with_config(config: GraspConfig, **changes: Any) -> GraspConfig:
    """A copy of ``config`` with ``changes`` (validated)."""
    return replace(config, **changes)
