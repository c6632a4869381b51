"""Task-oriented grasp execution and scoring in MuJoCo (thesis Sections 4.4, 4.7.3).

A grasp is the executable part of psi^R of a grasp record (Eq. 4.5, Table 4.6;
:func:`tactile_envs.grasp_records.grasp_from_record`): initial joint positions (spread, F1, F2, F3
proximal), closing velocity of each finger, and the palm pose relative to the centre of the mug's
main body (world/WAM-base axes). :func:`execute_grasp` runs it in a grasp scene
(:mod:`tactile_envs.sim.grasp_scene`): approach along the palm normal, close the fingers at their
velocities (the servo targets ramp; F3, the thumb, is demonstrated slower, Section 4.7.3), lift,
hold, then push the mug with disturbance forces, and returns a :class:`GraspOutcome`:

* **finger closing**: each distal link is coupled to its proximal link at 1/3 and the proximal
  servo target ramps at the finger's closing velocity. With ``breakaway_torque > 0`` (off by
  default; :data:`BREAKAWAY_TORQUE` is the BH8 model's threshold) the **TorqueSwitch breakaway**
  of the BH8 manual: once the proximal servo's torque reaches ``breakaway_torque`` while its link
  stands (stopped by the mug), the proximal link stays where it stopped and the distal link
  closes alone, so a finger stopped at its proximal link wraps the mug; the closing then ends
  when every finger is at its limit or stalled (at most ``close_time_max``). It is off by default
  because the shipped demonstrations and codebooks were recorded with the coupled finger, and
  the scripted demonstrator's grasps do not transfer to the breakaway hand (measured: 21 of 169
  trials kept against 36 of 97 on eight train-family mug x task pairs; its side wraps curl on to
  the handle and its top grasps of tapered bodies curl under the bulge and tilt the mug);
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
  direction). Contacts are monitored from the first touch to the end of the hold;
* **upright test**: the tilt of the mug's axis from vertical is tracked through the hold (every
  ``contact_every`` steps); it must stay within the task's limit
  (``transportation_tilt_limit_deg`` = 15 deg: a mug carried from place to place may hold a drink,
  and a mug of 4 cm radius filled to 1 cm below the lip spills at atan(1 / 4) = 14 deg;
  ``delivery_tilt_limit_deg`` = 20 deg: a mug handed to a person is held briefly and then taken by
  its handle, so a little more tilt is tolerated, but a mug swinging in the hand is not a
  delivery);
* **grasp quality** (:mod:`tactile_envs.sim.grasp_quality`): at the held state (after the hold,
  before the disturbances) the hand-mug contacts that carry force, with the friction in force on
  each contact, give force closure and the Ferrari-Canny L1 epsilon (torques about the mug's
  centre of mass divided by the mug's radius about it, ``GraspScene.object_radius``). They are
  reported, not part of success (the disturbance test is their measured counterpart);
* **early stop** (``early_stop``): the hold ends once the mug has dropped below the lift
  threshold and a push once the mug has moved or turned past the disturbance tolerance; both
  outcomes are then decided, so a trial's success is that of the full-length trial (a mug that
  is still held always runs the full hold and pushes: a grasp can creep for a second and then
  slip, which no earlier stop can foresee);
* **trust**: any MuJoCo warning during the trial (:data:`UNTRUSTED_WARNINGS`: bad qpos / qvel /
  qacc / ctrl, singular inertia, contact or constraint buffer full) or a MuJoCo error means the
  physics cannot be trusted: ``simulation_unstable`` names them and the trial is a failure.

Hand poses are in :mod:`tactile_envs.sim.hand`; the record layout and its encoding in
:mod:`tactile_envs.grasp_records`; the scripted demonstrator that produces the training grasps is a
policy (:mod:`policies.grasping.demonstrator`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from tactile_envs.grasp_records import check_task, grasp_from_record, record_approach
from tactile_envs.rotations import quat_to_mat
from tactile_envs.sim.grasp_quality import ferrari_canny
from tactile_envs.sim.grasp_scene import GraspScene
from tactile_envs.sim.hand import PROX_MAX

__all__ = [
    "BREAKAWAY_TORQUE",
    "DEFAULT_GRASP_CONFIG",
    "DISTURBANCE_DIRECTIONS",
    "GraspConfig",
    "GraspOutcome",
    "UNTRUSTED_WARNINGS",
    "execute_grasp",
    "simulation_warnings",
    "with_config",
]

#: The six disturbance force directions (world axes), in the order of ``disturbance_resisted``.
DISTURBANCE_DIRECTIONS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float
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
    physics steps (10 ms at 5); ``transportation_tilt_limit_deg`` / ``delivery_tilt_limit_deg``:
    largest tilt of the mug's axis from vertical during the hold (module docstring: why 15 and
    20 deg); ``breakaway_torque``: the proximal servo torque (N m) past which a finger whose
    proximal link is stopped breaks away (the TorqueSwitch, module docstring; 0, the default: no
    breakaway, the coupled finger whose ramp runs its full time; :data:`BREAKAWAY_TORQUE`: the
    BH8 model's);
    ``early_stop``: end the hold once the mug has dropped and a push once the mug has moved past
    the tolerance, when the outcome is decided (module docstring; False: every phase runs its
    full time).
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
    transportation_tilt_limit_deg: float = 15.0
    delivery_tilt_limit_deg: float = 20.0
    breakaway_torque: float = 0.0
    early_stop: bool = True

    def __post_init__(self) -> None:
        for name, val in asdict(self).items():
            if name == "early_stop":
                if not isinstance(val, bool):
                    raise ValueError(f"early_stop must be True or False, got {val!r}")
                continue
            if name == "contact_every":
                if not (isinstance(val, int) and val >= 1):
                    raise ValueError(f"contact_every must be an int >= 1, got {val!r}")
                continue
            if not (isinstance(val, int | float) and math.isfinite(val) and val >= 0):
                raise ValueError(f"GraspConfig.{name} must be a finite number >= 0, got {val!r}")
        for name in ("approach_time", "lift_time", "close_time_max"):
            if getattr(self, name) <= 0:
                raise ValueError(f"GraspConfig.{name} must be > 0")
        for name in ("transportation_tilt_limit_deg", "delivery_tilt_limit_deg"):
            if getattr(self, name) > 180:
                raise ValueError(f"GraspConfig.{name} must be in [0, 180] deg")

    def tilt_limit_deg(self, task: str) -> float:
        """The task's tilt limit (deg)."""
        return float(getattr(self, f"{check_task(task)}_tilt_limit_deg"))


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
    #: Tilt of the mug's axis from vertical, largest during the hold (deg), and within the limit.
    max_tilt_deg: float = 0.0
    upright_ok: bool = True
    #: Held-state grasp quality (module docstring); 0 / False when nothing is held.
    force_closure: bool = False
    epsilon: float = 0.0
    n_contacts: int = 0
    #: Sliding friction of the hand-mug contacts and mug mass (kg) during the trial.
    friction: float = 1.0
    mass: float = 0.0
    #: MuJoCo warnings or error that make the trial untrustworthy ('' when none).
    simulation_unstable: str = ""

    @property
    def disturbance_fraction(self) -> float:
        """Share of the six disturbance directions resisted (0 when not lifted)."""
        return float(np.mean(self.disturbance_resisted)) if self.lifted else 0.0


# ------------------------------------------------------------------------------------ helpers
def _smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def _handle_dir_world(scene: GraspScene) -> np.ndarray:
    _, r = scene.object_pose()
    h = r @ np.asarray(scene.obj.handle_direction, dtype=float)
    h[2] = 0.0
    return h / max(np.linalg.norm(h), 1e-12)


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


#: MuJoCo warnings after which a trial's physics cannot be trusted: all of ``mjtWarning``
#: (singular inertia, contact or constraint buffer full so contacts were dropped, bad qpos / qvel
#: / qacc, i.e. the state diverged and MuJoCo reset it, and bad (non-finite) controls).
UNTRUSTED_WARNINGS = tuple(
    w for name, w in mujoco.mjtWarning.__members__.items() if name != "mjNWARNING"
)


def simulation_warnings(data: mujoco.MjData) -> str:
    """The :data:`UNTRUSTED_WARNINGS` raised since ``data`` was last reset, e.g.
    ``"mjWARN_BADQACC x3"`` ('' if none)."""
    hits = [
        f"{w.name} x{int(data.warning[int(w)].number)}"
        for w in UNTRUSTED_WARNINGS
        if data.warning[int(w)].number > 0
    ]
    return ", ".join(hits)


def _tilt_deg(scene: GraspScene) -> float:
    """Angle (deg) between the mug's axis and the vertical."""
    _, r = scene.object_pose()
    return float(np.degrees(np.arccos(np.clip(r[2, 2], -1.0, 1.0))))


def _step(m: mujoco.MjModel, d: mujoco.MjData, fatal: list[str], fn: Any = mujoco.mj_step) -> bool:
    """One physics step (or ``fn``, e.g. ``mj_forward``); a MuJoCo error is recorded in ``fatal``
    and no further steps run."""
    if fatal:
        return False
    try:
        fn(m, d)
    except mujoco.FatalError as exc:
        fatal.append(f"MuJoCo error: {str(exc).strip().splitlines()[0]}")
        return False
    return True


class _PalmPath:
    """The palm's path: pre-grasp -> grasp (approach), grasp -> lifted (lift), each at ``s`` in
    [0, 1]. Floating wrist: the mocap target on the straight line. WAM: joint targets
    interpolated in joint space between IK solutions at a few waypoints of the line (warm started
    along it); :attr:`reachable` and the IK residuals say whether the arm can follow."""

    def __init__(
        self,
        scene: GraspScene,
        pre: np.ndarray,
        target: np.ndarray,
        up: np.ndarray,
        rot: np.ndarray,
    ) -> None:
        self.scene, self.pre, self.target, self.up, self.rot = scene, pre, target, up, rot
        self.reachable, self.ik_error, self.ik_frame_error_deg = True, 0.0, 0.0
        self.joint_limit_margin, self.message = math.inf, ""
        if scene.arm != "wam":
            return
        from tactile_envs.sim.scene import HOME_ARM_Q

        knots = [(pre, 0.0), (pre + 0.5 * (target - pre), 0.5), (target, 1.0)]
        knots += [(target + 0.5 * up, 1.5), (target + up, 2.0)]
        q = HOME_ARM_Q
        self.s, self.q = [], []
        errs, frames, margins = [], [], []
        for pos, s in knots:
            res = scene.solve_palm_ik(pos, rot, q)
            q = res.q
            self.s.append(s)
            self.q.append(q)
            errs.append(res.position_error)
            frames.append(math.degrees(res.orientation_error))
            margins.append(scene.joint_limit_margin(q))
            if not res.success:
                self.reachable = False
                stage = "pre-grasp" if s == 0 else "approach" if s <= 1 else "lift"
                self.message = f"{stage} pose out of the WAM's reach: {res.message}"
                break
        self.ik_error, self.ik_frame_error_deg = float(max(errs)), float(max(frames))
        self.joint_limit_margin = float(min(margins))
        self.s, self.q = np.array(self.s), np.array(self.q)

    def _joints(self, s: float) -> np.ndarray:
        return np.array([np.interp(s, self.s, self.q[:, j]) for j in range(7)])

    def start(self) -> None:
        """The hand at the pre-grasp pose, at rest."""
        if self.scene.arm == "wam":
            self.scene.set_arm_joints(self.q[0], teleport=True)
        else:
            self.scene.set_palm_pose(self.pre, self.rot, teleport=True)

    def approach(self, s: float) -> None:
        if self.scene.arm == "wam":
            self.scene.set_arm_joints(self._joints(s))
        else:
            self.scene.set_palm_pose(self.pre + s * (self.target - self.pre), self.rot)

    def lift(self, s: float) -> None:
        if self.scene.arm == "wam":
            self.scene.set_arm_joints(self._joints(1.0 + s))
        else:
            self.scene.set_palm_pose(self.target + s * self.up, self.rot)


def _approach_rules(
    scene: GraspScene, rot: np.ndarray, task: str, config: GraspConfig
) -> tuple[bool, bool]:
    """The task's approach direction rule and (transportation) the thumb opposite the handle."""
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
    return approach_ok, thumb_ok


def _unreachable_outcome(
    scene: GraspScene, rot: np.ndarray, task: str, config: GraspConfig, reach: dict[str, Any]
) -> GraspOutcome:
    """A failed, unexecuted trial: the arm cannot reach the grasp's palm path."""
    approach_ok, thumb_ok = _approach_rules(scene, rot, task, config)
    return GraspOutcome(
        lifted=False,
        lift_height=0.0,
        min_hold_height=0.0,
        disturbance_resisted=np.zeros(6, dtype=bool),
        approach_ok=approach_ok,
        handle_contact=False,
        lip_contact=False,
        thumb_ok=thumb_ok,
        task_ok=False,
        contact_fingers=(),
        strain_gauge=np.zeros(3),
        final_joints=scene.hand_joint_positions(),
        success=False,
        task=task,
        sim_time=0.0,
        info={"first_touch": None, "disturbance_motion": [], "breakaway": [False] * 3, **reach},
        max_tilt_deg=0.0,
        upright_ok=False,
        friction=float(scene.contact_friction),
        mass=float(scene.mass),
    )


def _relative_pose(scene: GraspScene) -> tuple[np.ndarray, np.ndarray]:
    p, r = scene.object_pose()
    pp, pr = scene.palm_pose()
    return pr.T @ (p - pp), pr.T @ r


#: Upper limit of the distal joints (rad, 48 deg; ``bhand.xml``).
DIST_MAX = 0.8378


#: The TorqueSwitch threshold of the BH8 hand model (N m, 60% of the finger servo's 2 N m limit):
#: ``GraspConfig(breakaway_torque=BREAKAWAY_TORQUE)`` turns the breakaway on.
BREAKAWAY_TORQUE = 1.2
#: A finger counts as stopped (for the TorqueSwitch) below this share of its closing velocity.
STALL_FRACTION = 0.1


class _FingerDrive:
    """The three finger drives of the BH8-282 through closing, holding and release.

    Before breakaway each distal joint follows its proximal joint at 1/3 (the coupling equality
    of ``bhand.xml``) and the proximal servo target ramps at the finger's closing velocity up to
    :data:`PROX_MAX`. The TorqueSwitch (BH8 manual): once the proximal servo's torque reaches
    ``config.breakaway_torque`` (its link stopped by the object), the finger breaks away: the
    coupling is switched off, the proximal link is held where it stopped (pressing with the
    breakaway torque) and the distal servo (``f{k}_dist``, zero gain until then) takes over and
    closes the distal link alone at a third of the finger's velocity, up to :data:`DIST_MAX`.
    ``breakaway_torque = 0``: no breakaway (the rigidly coupled finger of earlier releases).
    """

    KP, KV = 3.0, 0.03  # the servos' gains (bhand.xml)

    def __init__(
        self, scene: GraspScene, prox0: np.ndarray, vel: np.ndarray, config: GraspConfig
    ) -> None:
        m, hp = scene.model, scene.hand_prefix
        self.scene, self.config = scene, config
        self.prox0, self.vel = np.asarray(prox0, float), np.asarray(vel, float)
        self.act = [scene.hand_actuator_ids[f"f{k}"] for k in (1, 2, 3)]
        self.dist_act = [scene.hand_actuator_ids[f"f{k}_dist"] for k in (1, 2, 3)]
        self.prox_dof = [scene.hand_dof_adr[f"f{k}_prox"] for k in (1, 2, 3)]
        self.dist_dof = [scene.hand_dof_adr[f"f{k}_dist"] for k in (1, 2, 3)]
        self.prox_q = [scene.hand_qpos_adr[f"f{k}_prox"] for k in (1, 2, 3)]
        self.dist_q = [scene.hand_qpos_adr[f"f{k}_dist"] for k in (1, 2, 3)]
        self.eq = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"{hp}f{k}_coupling")
            for k in (1, 2, 3)
        ]
        #: Per finger: (time, proximal angle, distal angle) at breakaway, None before.
        self.broken: list[tuple[float, float, float] | None] = [None, None, None]
        self.release()

    def close_steps(self, dt: float) -> int:
        """Physics steps of the closing ramps: until the slowest finger reaches its limit, at
        most ``close_time_max`` (all of it when breakaway may follow)."""
        if self.config.breakaway_torque > 0:
            return max(1, round(self.config.close_time_max / dt))
        ramp = float(np.max((PROX_MAX - self.prox0) / self.vel))
        return max(1, round(min(self.config.close_time_max, ramp) / dt))

    def command(self, tc: float) -> None:
        """Servo targets at closing time ``tc`` (``math.inf``: the final targets)."""
        d = self.scene.data
        for k in range(3):
            b = self.broken[k]
            if b is None:
                ramp = PROX_MAX if math.isinf(tc) else self.prox0[k] + self.vel[k] * tc
                d.ctrl[self.act[k]] = min(PROX_MAX, ramp)
            else:
                ramp = DIST_MAX if math.isinf(tc) else b[2] + self.vel[k] / 3.0 * (tc - b[0])
                d.ctrl[self.dist_act[k]] = min(DIST_MAX, max(ramp, b[2]))

    def update(self, tc: float) -> bool:
        """Trip the TorqueSwitch of fingers past the threshold; True when no finger can close
        further (each at its limit, or broken away with its distal link at its limit or stalled
        against the object), when the hand stops closing as the BH8's firmware stops a stalled
        motor. Without breakaway always False: the ramps run their full time."""
        m, d = self.scene.model, self.scene.data
        thr = self.config.breakaway_torque
        if thr <= 0:
            return False
        done = 0
        for k in range(3):
            q_p, q_d = float(d.qpos[self.prox_q[k]]), float(d.qpos[self.dist_q[k]])
            force = float(d.actuator_force[self.act[k]])
            # stopped by the object: the servo's torque past the threshold while the link stands
            # (a position servo also pushes that hard while it accelerates a free finger, which
            # the BH8's velocity-driven motor does not)
            stopped = abs(float(d.qvel[self.prox_dof[k]])) < STALL_FRACTION * self.vel[k]
            if self.broken[k] is None and force >= thr and stopped:
                self.broken[k] = (tc, q_p, q_d)
                d.eq_active[self.eq[k]] = 0
                d.ctrl[self.act[k]] = min(PROX_MAX, q_p + thr / self.KP)
                a = self.dist_act[k]
                m.actuator_gainprm[a, 0] = self.KP
                m.actuator_biasprm[a, 1:3] = (-self.KP, -self.KV)
                d.ctrl[a] = q_d
            if self.broken[k] is None:
                done += q_p >= PROX_MAX - 0.01
            else:
                stalled = float(d.actuator_force[self.dist_act[k]]) >= thr
                done += q_d >= DIST_MAX - 0.01 or stalled
        return done == 3

    def breakaway(self) -> list[bool]:
        """Which fingers broke away."""
        return [b is not None for b in self.broken]

    def brake(self, torque: float) -> None:
        """The worm-drive lock: dry friction up to ``torque`` on the proximal joints (and the
        distal joints of fingers that broke away, which their own drive then holds)."""
        m = self.scene.model
        m.dof_frictionloss[self.prox_dof] = torque
        for k in range(3):
            if self.broken[k] is not None:
                m.dof_frictionloss[self.dist_dof[k]] = torque

    def release(self) -> None:
        """No brake, the distal drives off (the model's state between trials)."""
        m = self.scene.model
        m.dof_frictionloss[self.prox_dof] = 0.0
        m.dof_frictionloss[self.dist_dof] = 0.0
        m.actuator_gainprm[self.dist_act, 0] = 0.0
        m.actuator_biasprm[self.dist_act, 1:3] = 0.0


def _pose_change(
    p_ref: np.ndarray, r_ref: np.ndarray, p_now: np.ndarray, r_now: np.ndarray
) -> tuple[float, float]:
    """Shift (m) and rotation (deg) of the mug relative to the palm since the reference."""
    cos = np.clip((np.trace(r_ref.T @ r_now) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.linalg.norm(p_now - p_ref)), float(np.degrees(np.arccos(cos)))


def _push_failed(p_ref, r_ref, scene: GraspScene, config: GraspConfig) -> bool:
    """Whether the mug already moved or turned past the disturbance tolerance relative to the
    palm (the push is not resisted; under a constant push it does not come back)."""
    shift, rot = _pose_change(p_ref, r_ref, *_relative_pose(scene))
    return shift >= config.disturbance_tolerance or rot >= config.disturbance_max_rotation_deg


def execute_grasp(
    scene: GraspScene,
    grasp: Sequence[float] | dict[str, np.ndarray],
    task: object,
    *,
    yaw: float = 0.0,
    config: GraspConfig = DEFAULT_GRASP_CONFIG,
    frames: list[np.ndarray] | None = None,
    frame_size: tuple[int, int] = (480, 360),
    centre: Sequence[float] | np.ndarray | None = None,
) -> GraspOutcome:
    """Run one grasp trial in ``scene`` with the mug at ``yaw`` and score it (module docstring).

    ``grasp``: a 25-number record, 14 raw numbers or a :func:`grasp_from_record` dict. The palm
    target is ``centre`` plus ``hand_position`` (world axes), oriented by ``hand_quaternion``:
    ``centre`` is where the robot believes the mug's body centre (body axis, half height) is, such
    as a tactile estimate's; None: the true one (the thesis's assumption). The scoring measures the
    true mug either way. Deterministic: the same inputs give the same outcome. If ``frames`` is a
    list, an RGB image of the held grasp (before the disturbances) is appended to it.
    """
    task = check_task(task)
    g = grasp if isinstance(grasp, dict) else grasp_from_record(grasp)
    if not isinstance(config, GraspConfig):
        raise TypeError(f"config must be a GraspConfig, got {type(config).__name__}")
    m, d = scene.model, scene.data
    dt = m.opt.timestep
    mujoco.mj_resetData(m, d)
    fatal: list[str] = []
    scene.place_object(float(yaw))
    rot = quat_to_mat(g["hand_quaternion"])
    _step(m, d, fatal, mujoco.mj_forward)
    centre0 = scene.object_centre()
    if centre is None:
        believed = centre0
    else:
        believed = np.asarray(centre, dtype=float).reshape(-1)
        if believed.shape != (3,) or not np.all(np.isfinite(believed)):
            raise ValueError(f"centre must be 3 finite world coordinates (m), got {centre!r}")
    target = believed + g["hand_position"]
    pre = target - config.approach_distance * rot[:, 2]
    spread = float(g["joint_init"][0])
    prox0 = np.asarray(g["joint_init"][1:4], dtype=float)
    vel = np.asarray(g["finger_velocity"], dtype=float)
    scene.set_hand_joints(spread, tuple(prox0))
    up = np.array([0.0, 0.0, config.lift_height])
    path = _PalmPath(scene, pre, target, up, rot)
    reach = {
        "reachable": path.reachable,
        "ik_error": path.ik_error,
        "ik_frame_error_deg": path.ik_frame_error_deg,
        "joint_limit_margin": path.joint_limit_margin,
        "reach_message": path.message,
    }
    if not path.reachable:
        return _unreachable_outcome(scene, rot, task, config, reach)
    path.start()
    _step(m, d, fatal, mujoco.mj_forward)
    hand = _FingerDrive(scene, prox0, vel, config)
    mon = _ContactMonitor(scene, config.lip_band)
    t = 0.0
    step = 0

    def advance(n: int) -> None:
        nonlocal t, step
        for _ in range(n):
            if not _step(m, d, fatal):
                return
            t += dt
            step += 1
            if step % config.contact_every == 0:
                mon.update(t)

    # approach
    n_app = max(1, round(config.approach_time / dt))
    for i in range(n_app):
        path.approach(_smoothstep((i + 1) / n_app))
        advance(1)
    # close: servo targets ramp at the finger velocities up to the joint limit; a finger whose
    # proximal link is stopped breaks away and closes its distal link alone
    n_close = hand.close_steps(dt)
    for i in range(n_close):
        hand.command((i + 1) * dt)
        advance(1)
        if step % config.contact_every == 0 and hand.update((i + 1) * dt):
            break  # every finger at its limit or stalled: the hand stops closing
    hand.command(math.inf)
    advance(max(1, round(config.settle_time / dt)))
    strain = scene.strain_gauges()
    # the BH8-282's worm drives cannot be back-driven: once closed, a finger holds its angle
    # (modelled as a joint brake, dry friction up to finger_brake_torque)
    hand.brake(config.finger_brake_torque)
    # lift
    n_lift = max(1, round(config.lift_time / dt))
    for i in range(n_lift):
        path.lift(_smoothstep((i + 1) / n_lift))
        advance(1)
    # hold
    z0 = centre0[2]
    min_h = np.inf
    max_tilt = _tilt_deg(scene)
    n_hold = max(1, round(config.hold_time / dt))
    for _ in range(n_hold):
        advance(1)
        if step % config.contact_every == 0:
            min_h = min(min_h, scene.object_centre()[2] - z0)
            max_tilt = max(max_tilt, _tilt_deg(scene))
            if config.early_stop and min_h <= config.lift_threshold:
                break  # dropped: the lift test has failed
    # the held state: poses, contacts and forces of the current positions (after mj_step they
    # are those of the positions one step earlier)
    _step(m, d, fatal, mujoco.mj_forward)
    height = float(scene.object_centre()[2] - z0)
    min_h = float(min(min_h, height))
    max_tilt = max(max_tilt, _tilt_deg(scene))
    lifted = bool(min_h > config.lift_threshold)
    upright_ok = bool(max_tilt <= config.tilt_limit_deg(task))
    # grasp quality of the held state, with the friction in force on each contact
    c_pos, c_nrm, c_mu = scene.hand_object_contacts()
    quality = ferrari_canny(
        c_pos, c_nrm, c_mu, scene.object_com(), torque_length=max(scene.object_radius, 1e-3)
    )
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
            for i in range(n_dist):
                if not _step(m, d, fatal):
                    break
                if (
                    config.early_stop
                    and (i + 1) % config.contact_every == 0
                    and _push_failed(p_ref, r_ref, scene, config)
                ):
                    break
            d.xfrc_applied[b, :] = 0.0
            p_now, r_now = _relative_pose(scene)
            shift, rot_err = _pose_change(p_ref, r_ref, p_now, r_now)
            motion.append((shift, rot_err))
            resisted[j] = bool(
                shift < config.disturbance_tolerance
                and rot_err < config.disturbance_max_rotation_deg
            )
        mujoco.mj_setState(m, d, saved, spec)
        _step(m, d, fatal, mujoco.mj_forward)
    hand.release()
    # task constraint
    approach_ok, thumb_ok = _approach_rules(scene, rot, task, config)
    if task == "delivery":
        task_ok = approach_ok and not mon.handle
    else:
        task_ok = approach_ok and not mon.handle and not mon.lip and thumb_ok
    disturbed_ok = bool(config.disturbance_scale <= 0 or resisted.all())
    unstable = ", ".join([w for w in (simulation_warnings(d),) if w] + fatal)
    success = bool(lifted and task_ok and disturbed_ok and upright_ok and not unstable)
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
        info={
            "first_touch": mon.first_touch,
            "disturbance_motion": motion,
            "breakaway": hand.breakaway(),
            **reach,
        },
        max_tilt_deg=float(max_tilt),
        upright_ok=upright_ok,
        force_closure=bool(quality.force_closure),
        epsilon=float(quality.epsilon),
        n_contacts=int(quality.n_contacts),
        friction=float(scene.contact_friction),
        mass=float(scene.mass),
        simulation_unstable=unstable,
    )


def with_config(config: GraspConfig, **changes: Any) -> GraspConfig:
    """A copy of ``config`` with ``changes`` (validated)."""
    return replace(config, **changes)
