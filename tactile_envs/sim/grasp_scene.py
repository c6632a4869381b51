"""Grasp workcell: a BarrettHand (on a free-floating wrist or on the WAM), the table and a FREE
(dynamic) mug.

Why a separate builder
    :func:`tactile_envs.sim.scene.build_scene` composes the WAM + BarrettHand with a *fixed* object
    for tactile exploration. Grasping (thesis Chapter 4) needs an object that can be lifted: a body
    with a free joint, mass and inertia, colliding with the table and the fingers. This module
    reuses the same assets (``assets/scene.xml`` for the workcell, ``assets/bhand.xml`` for the
    hand) and the same :mod:`dm_control.mjcf` attach pattern, and differs in two ways:

    * **Free-floating wrist.** The hand is attached to a free body (``hand_mount``, gravity
      compensated like the hand) welded to a mocap target (``hand_target``) instead of the WAM
      flange (a mocap body itself has no velocity, so fingers riding on it would not drag the mug
      by friction). A grasp trial moves the target along its approach and lift path, so a
      trial is a few thousand fast steps (about 1 s wall time) with no IK failures; the 576
      demonstrations of Section 4.7.3 and hundreds of evaluation trials then take minutes. The
      BarrettHand itself (joints, couplings, position actuators with their torque limits, touch pads
      and strain gauges) is the unchanged model. What is lost is the arm's own compliance and reach
      limits; approach directions, positions and orientations are still expressed in the WAM base
      frame (the world axes: the WAM is mounted upright at ``robot_mount``), as Table 4.6 asks.
    * **Or the WAM** (``arm="wam"``): the hand on the 7-DOF WAM's flange at ``robot_mount``, as
      in the exploration scene (``assets/wam7.xml``: position-servoed joints, gravity-compensated
      links). :func:`tactile_envs.sim.grasp.execute_grasp` then plans the palm path (pre-grasp,
      approach, lift) as joint targets from the IK (:meth:`GraspScene.solve_palm_ik`: the full
      palm frame, warm started along the path, solutions that put an arm link into the table
      rejected) interpolated in joint space, and reports reachability, IK residuals and
      joint-limit margins; a grasp the arm cannot reach fails and says so. The arm's reach, its
      joint limits and its links' collisions with the table and the mug are then part of the
      trial, and so is the arm's compliance: its wrist servos (the PD gains of ``wam7.xml``) give
      under the disturbance pushes, and marginal top grasps that the welded wrist holds slip
      out. ``TaskGraspEnv`` uses it by default (``arm="wam"``), with the mug presented so that
      its handle points to the side (:mod:`tactile_envs.sim.mug_presentation`: with the handle
      pointing at the robot or straight away from it, most side grasps are out of the arm's
      reach at the mug's table position). This builder's own default stays the floating wrist,
      with which the scripted demonstrations are collected.
    * **Mug collision from primitives.** A mug is concave; MuJoCo would collide its mesh through the
      convex hull (closing the cup mouth and the handle opening). For a
      :class:`~tactile_envs.objects.MugObject` the collision model is rebuilt from its shape
      (:mod:`tactile_envs.sim.mug_collision`: wall boxes following the profile, a foot, handle
      capsules along the handle's centre curve; a mug loaded from a mesh file uses its labelled
      convex pieces). The exact mesh is the visual geom (group 1). Any other object falls back to
      its convex hull. Mass and inertia come from the watertight mesh at ``density``.

Frames
    The *palm frame* is the hand frame of ``bhand.xml`` moved to the palm centre (the
    ``palm_centre`` site, 84 mm above the wrist flange): ``z`` = palm normal (the hand's pointing
    direction), F3 (the thumb) at ``-y``, F1/F2 at ``+y`` (spread 0). Hand poses in this project are
    palm-frame poses.

Contacts: hand geoms ``contype=1, conaffinity=2`` (as in bhand.xml), workcell ``2/1`` (scene.xml),
every mug collision geom ``3/3`` (touches the hand and the table; at rest only the foot touches
the table, 4 contacts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from dm_control import mjcf

from tactile_envs._paths import assets_dir
from tactile_envs.rotations import yaw_pitch_to_quat
from tactile_envs.sim.model_gen import PALM_HEIGHT
from tactile_envs.sim.mug_collision import add_mug_collision
from tactile_envs.sim.scene import (
    DEFAULT_OBJECT_POSITION,
    PADS,
    TABLE_TOP_Z,
    RendererOwner,
    _as_mesh,
    add_visual_mesh,
)

__all__ = [
    "ARMS",
    "CERAMIC_DENSITY",
    "GRASP_OBJECT_POSITION",
    "HAND_JOINTS",
    "GraspScene",
    "build_grasp_scene",
]

#: Stoneware mug density (kg/m^3): an 8 x 8 x 11.6 cm mug weighs ~0.28 kg.
CERAMIC_DENSITY = 2000.0
#: Where the mug's body axis stands on the table (world frame, the exploration scene's default).
GRASP_OBJECT_POSITION = np.array(DEFAULT_OBJECT_POSITION, dtype=float)
#: Hand joint names in the bhand model (dm_control prefix ``bhand/``).
HAND_JOINTS = (
    "f1_spread",
    "f2_spread",
    "f1_prox",
    "f1_dist",
    "f2_prox",
    "f2_dist",
    "f3_prox",
    "f3_dist",
)
#: What carries the hand in a grasp scene (module docstring).
ARMS = ("wam", "floating")
_MUG_CONTYPE = 3
_HAND_BODY_PREFIX = "bhand/"


@dataclass
class GraspScene(RendererOwner):
    """A compiled grasp workcell; build it with :func:`build_grasp_scene`.

    Attributes:
        model, data: MuJoCo model and state; ``obj`` the object (a MugObject for the grasp tasks).
        mass: object mass (kg; :meth:`set_object_mass` changes it, ``nominal_mass`` is the
            built one); ``object_radius``: largest distance (m) from the object's centre of mass
            to its surface (the torque length of the grasp quality); ``rest_position`` the world
            position of the object's resting-frame
            origin on the table; ``part_of_geom`` maps a collision geom id to its part name
            (``"wall"``, ``"bottom"``, ``"handle"`` or ``"hull"``).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    obj: Any
    mass: float
    rest_position: np.ndarray
    part_of_geom: dict[int, str]
    object_body_id: int
    object_qpos_adr: int
    object_dof_adr: int
    mocap_id: int
    hand_body_id: int
    hand_free_qpos_adr: int
    hand_free_dof_adr: int
    hand_actuator_ids: dict[str, int]
    hand_qpos_adr: dict[str, int]
    hand_dof_adr: dict[str, int]
    hand_geom_finger: dict[int, str] = field(default_factory=dict)
    object_radius: float = 0.0
    arm: str = "floating"
    hand_prefix: str = _HAND_BODY_PREFIX
    _strain_adr: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=int))
    _pad_adr: dict[str, np.ndarray] = field(default_factory=dict)
    _renderer: mujoco.Renderer | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        b = self.object_body_id
        self.nominal_mass = float(self.mass)
        self._nominal_inertia = self.model.body_inertia[b].copy()
        # the friction-carrying geoms of the hand-object contacts: MuJoCo mixes a contact's
        # friction as the larger of its two geoms', so both sides get the same value
        self._friction_geoms = np.array(sorted(self.part_of_geom) + sorted(self.hand_geom_finger))
        self.contact_friction = float(self.model.geom_friction[self._friction_geoms, 0].max())
        if self.arm == "wam":  # what the IK (tactile_envs.sim.ik.solve_ik) reads of a scene
            m = self.model
            jids = [
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"wam/j{i}") for i in range(1, 8)
            ]
            self.arm_qpos_adr = np.array([m.jnt_qposadr[j] for j in jids])
            self.arm_dof_adr = np.array([m.jnt_dofadr[j] for j in jids])
            self.joint_range = np.array([m.jnt_range[j] for j in jids])
            self.arm_actuator_ids = np.array(
                [
                    mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"wam/a{i}")
                    for i in range(1, 8)
                ]
            )
            self.kin_data = mujoco.MjData(m)
            names = [
                mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)
            ]
            bodies = [
                mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g])) or ""
                for g in range(m.ngeom)
            ]
            self._arm_geoms = {
                g
                for g in range(m.ngeom)
                if bodies[g].startswith("wam/") and not bodies[g].startswith(self.hand_prefix)
            }
            self._table_geoms = {g for g in range(m.ngeom) if names[g].startswith("table/")}

    # ---------------------------------------------------------------- the WAM (arm="wam")
    def site_id(self, site: str) -> int:
        """Id of a hand site (``palm_centre``, ``f3_tip`` ...) or a full site name."""
        full = site if "/" in site else self.hand_prefix + site
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, full)
        if sid < 0:
            raise ValueError(f"unknown site {site!r}")
        return int(sid)

    @property
    def arm_q(self) -> np.ndarray:
        """Current WAM joint angles (7,) of :attr:`data` (``arm="wam"`` only)."""
        self._need_arm()
        return self.data.qpos[self.arm_qpos_adr].copy()

    def _need_arm(self) -> None:
        if self.arm != "wam":
            raise ValueError(
                f"this grasp scene has no arm (arm={self.arm!r}); build it with arm='wam'"
            )

    def set_arm_joints(
        self, q: np.ndarray, data: mujoco.MjData | None = None, *, teleport: bool = False
    ) -> None:
        """Servo targets of the WAM joints to ``q`` (7,); ``teleport=True`` also puts the arm there
        at rest."""
        self._need_arm()
        d = self.data if data is None else data
        q = np.asarray(q, dtype=float).reshape(7)
        d.ctrl[self.arm_actuator_ids] = q
        if teleport:
            d.qpos[self.arm_qpos_adr] = q
            d.qvel[self.arm_dof_adr] = 0.0

    def solve_palm_ik(
        self, position: np.ndarray, rotation: np.ndarray, q0: np.ndarray | None = None
    ) -> Any:
        """WAM joints (an :class:`~tactile_envs.sim.ik.IKResult`) putting the palm frame at
        ``position`` with ``rotation`` (full frame: palm normal and the fingers' roll).

        ``q0``: warm start (default :data:`~tactile_envs.sim.scene.HOME_ARM_Q`). ``success`` is
        False, with the reason in ``message``, unless both the position (2 mm) and the whole frame
        (2 deg) are reached with no arm link in the table; ``orientation_error`` is the full
        frame's angle. A few starts are tried (the warm start, its wrist turned a quarter turn
        either way, the home posture, the home posture turned towards the target, eight seeded
        random postures).
        """
        from tactile_envs.sim.ik import IKResult, solve_ik
        from tactile_envs.sim.scene import HOME_ARM_Q

        self._need_arm()
        r = np.asarray(rotation, dtype=float).reshape(3, 3)
        start = HOME_ARM_Q if q0 is None else np.asarray(q0, dtype=float)
        pos = np.asarray(position, dtype=float)
        kd, sid = self.kin_data, self.site_id("palm_centre")
        lo, hi = self.joint_range[:, 0], self.joint_range[:, 1]
        aimed = HOME_ARM_Q.copy()
        aimed[0] = np.clip(math.atan2(pos[1], pos[0]), lo[0], hi[0])
        rng = np.random.default_rng(0)
        # the frame error of the IK vanishes for a roll 180 deg off (a saddle): the warm start is
        # also tried with the wrist (J7) turned a quarter turn either way; then other postures
        seeds = [(start, 0.0), (start, 0.5 * np.pi), (start, -0.5 * np.pi), (HOME_ARM_Q, 0.0)]
        seeds += [(aimed, 0.0)] + [(rng.uniform(0.9 * lo, 0.9 * hi), 0.0) for _ in range(8)]
        best = None
        for seed, roll in seeds:
            q_start = np.array(seed, dtype=float)
            q_start[6] = np.clip(q_start[6] + roll, lo[6], hi[6])
            res = solve_ik(
                self, "palm_centre", pos, r[:, 2], roll_dir=r[:, 0], q0=q_start, restarts=0
            )
            # solve_ik falls back to the approach axis alone when the full frame is out of
            # reach: a grasp needs the roll too, so check the whole frame at the solution
            kd.qpos[self.arm_qpos_adr] = res.q
            mujoco.mj_fwdPosition(self.model, kd)
            rs = kd.site_xmat[sid].reshape(3, 3)
            ang = float(np.arccos(np.clip((np.trace(r.T @ rs) - 1.0) / 2.0, -1.0, 1.0)))
            pos_err = float(np.linalg.norm(kd.site_xpos[sid] - pos))
            reached = pos_err <= 2e-3 and ang <= math.radians(2.0)
            hit = self._arm_table_contact(kd) if reached else ""
            score = pos_err + 0.1 * ang + (1.0 if hit else 0.0)
            if best is None or score < best[0]:
                best = (score, res, pos_err, ang, hit)
            if reached and not hit:
                return IKResult(True, res.q, pos_err, ang, res.iterations, "converged")
        _, res, pos_err, ang, hit = best
        if hit:
            msg = f"every joint solution found puts the arm into the table ({hit})"
        else:
            msg = res.message if not res.success else "palm frame out of reach"
            msg += f" (palm: {pos_err * 1000:.1f} mm, frame {math.degrees(ang):.1f} deg off)"
        return IKResult(False, res.q, pos_err, ang, res.iterations, msg)

    def _arm_table_contact(self, data: mujoco.MjData) -> str:
        """Names of an arm link and a table geom in contact in ``data`` (after collision), or ''."""
        m = self.model
        for k in range(data.ncon):
            c = data.contact[k]
            if c.dist > 0:
                continue
            a, b = int(c.geom1), int(c.geom2)
            for x, y in ((a, b), (b, a)):
                if x in self._arm_geoms and y in self._table_geoms:
                    gx = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, x)
                    gy = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, y)
                    return f"{gx} - {gy}"
        return ""

    def joint_limit_margin(self, q: np.ndarray) -> float:
        """Smallest distance (rad) of the WAM joints ``q`` to their limits."""
        self._need_arm()
        q = np.asarray(q, dtype=float)
        return float(np.min(np.minimum(q - self.joint_range[:, 0], self.joint_range[:, 1] - q)))

    # ---------------------------------------------------------------- physical parameters
    def set_contact_friction(self, mu: float) -> None:
        """Sliding friction ``mu`` of the hand-object contacts, on the compiled model.

        Sets the sliding coefficient of every hand geom and object collision geom (torsional and
        rolling coefficients unchanged); contacts with the table mix in the table's 0.9 (the larger
        of the two is used), so the mug never slides more easily on the table than 0.9 allows.
        """
        mu = float(mu)
        if not (math.isfinite(mu) and 0.0 < mu <= 5.0):
            raise ValueError(f"contact friction must be in (0, 5], got {mu!r}")
        self.model.geom_friction[self._friction_geoms, 0] = mu
        self.contact_friction = mu

    def set_object_mass(self, mass: float) -> None:
        """Give the object ``mass`` (kg), the inertia scaled alike (same shape, uniform density).

        Changes the compiled model in place (``body_mass``, ``body_inertia``, then
        ``mj_setConst`` for the derived quantities) and :attr:`mass`; the centre of mass and the
        principal axes stay. The data is left in an arbitrary state: reset it afterwards.
        """
        mass = float(mass)
        if not (math.isfinite(mass) and mass > 0):
            raise ValueError(f"object mass must be a positive number of kg, got {mass!r}")
        b = self.object_body_id
        self.model.body_mass[b] = mass
        self.model.body_inertia[b] = self._nominal_inertia * (mass / self.nominal_mass)
        mujoco.mj_setConst(self.model, self.data)
        self.mass = mass

    # ---------------------------------------------------------------- contacts
    def hand_object_contacts(
        self, data: mujoco.MjData | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The hand-object contacts pressing now: world positions (N, 3), inward normals (N, 3)
        (the direction the hand pushes the object) and their sliding friction (N,).

        Only contacts carrying a normal force (> 1e-6 N) count.
        """
        d = self.data if data is None else data
        pos, nrm, mu = [], [], []
        f6 = np.zeros(6)
        for k in range(d.ncon):
            c = d.contact[k]
            a, b = int(c.geom1), int(c.geom2)
            if a in self.hand_geom_finger and b in self.part_of_geom:
                sign = 1.0  # the frame's normal points from geom1 (the hand) to geom2
            elif b in self.hand_geom_finger and a in self.part_of_geom:
                sign = -1.0
            else:
                continue
            mujoco.mj_contactForce(self.model, d, k, f6)
            if f6[0] <= 1e-6:
                continue
            pos.append(c.pos.copy())
            nrm.append(sign * c.frame[:3])
            mu.append(float(c.friction[0]))
        if not pos:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        return np.array(pos), np.array(nrm), np.array(mu)

    def object_com(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """World position of the object's centre of mass."""
        d = self.data if data is None else data
        return d.xipos[self.object_body_id].copy()

    # ---------------------------------------------------------------- object state
    def place_object(self, yaw: float, data: mujoco.MjData | None = None) -> None:
        """Put the object upright at :attr:`rest_position` rotated by ``yaw`` about +z, at rest."""
        yaw = float(yaw)
        if not math.isfinite(yaw):
            raise ValueError(f"yaw must be a finite angle in radians, got {yaw!r}")
        d = self.data if data is None else data
        a = self.object_qpos_adr
        d.qpos[a : a + 3] = self.rest_position
        d.qpos[a + 3 : a + 7] = yaw_pitch_to_quat(float(yaw))
        d.qvel[self.object_dof_adr : self.object_dof_adr + 6] = 0.0

    def object_pose(self, data: mujoco.MjData | None = None) -> tuple[np.ndarray, np.ndarray]:
        """World position of the resting-frame origin and the (3, 3) rotation of the object."""
        d = self.data if data is None else data
        b = self.object_body_id
        return d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()

    def object_centre(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """World position of the main body's centre (body axis, half height): Table 4.6's origin."""
        p, r = self.object_pose(data)
        return p + r @ self.body_centre_local

    @property
    def body_centre_local(self) -> np.ndarray:
        """The main body's centre in the object's resting frame."""
        obj = self.obj
        if hasattr(obj, "body_center") and hasattr(obj, "dims"):
            return np.asarray(obj.body_center, dtype=float) + np.array(
                [0.0, 0.0, 0.5 * obj.dims[2]]
            )
        lo, hi = obj.bounds
        return 0.5 * (np.asarray(lo) + np.asarray(hi))

    # ---------------------------------------------------------------- hand state
    def set_palm_pose(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        data: mujoco.MjData | None = None,
        *,
        teleport: bool = False,
    ) -> None:
        """Move the wrist target so that the palm frame goes to ``position`` with ``rotation``.

        The hand follows through the weld; ``teleport=True`` also puts the hand there at rest.
        With ``arm="wam"`` the arm's servo targets are set from the IK (:meth:`solve_palm_ik`;
        ValueError when out of reach); execute_grasp plans its whole path instead.
        """
        d = self.data if data is None else data
        r = np.asarray(rotation, dtype=float).reshape(3, 3)
        if self.arm == "wam":
            q0 = d.qpos[self.arm_qpos_adr] if np.any(d.qpos[self.arm_qpos_adr]) else None
            res = self.solve_palm_ik(position, r, q0)
            if not res.success:
                raise ValueError(f"palm pose out of the WAM's reach: {res.message}")
            self.set_arm_joints(res.q, d, teleport=teleport)
            return
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, r.ravel())
        wrist = np.asarray(position, dtype=float) - r[:, 2] * PALM_HEIGHT
        d.mocap_pos[self.mocap_id] = wrist
        d.mocap_quat[self.mocap_id] = q
        if teleport:
            a, v = self.hand_free_qpos_adr, self.hand_free_dof_adr
            d.qpos[a : a + 3] = wrist
            d.qpos[a + 3 : a + 7] = q
            d.qvel[v : v + 6] = 0.0

    def palm_pose(self, data: mujoco.MjData | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Current palm-frame position and rotation of the (welded, slightly compliant) hand."""
        d = self.data if data is None else data
        r = d.xmat[self.hand_body_id].reshape(3, 3).copy()
        return d.xpos[self.hand_body_id] + r[:, 2] * PALM_HEIGHT, r

    def set_hand_joints(
        self, spread: float, prox: tuple[float, float, float], data: mujoco.MjData | None = None
    ) -> None:
        """Set the hand joints (distal = proximal / 3, the coupling) and their servo targets."""
        d = self.data if data is None else data
        d.qpos[self.hand_qpos_adr["f1_spread"]] = spread
        d.qpos[self.hand_qpos_adr["f2_spread"]] = spread
        for k, a in zip((1, 2, 3), prox):
            d.qpos[self.hand_qpos_adr[f"f{k}_prox"]] = a
            d.qpos[self.hand_qpos_adr[f"f{k}_dist"]] = a / 3.0
        d.ctrl[self.hand_actuator_ids["spread"]] = spread
        for k, a in zip((1, 2, 3), prox):
            d.ctrl[self.hand_actuator_ids[f"f{k}"]] = a

    def hand_joint_positions(self, data: mujoco.MjData | None = None) -> dict[str, float]:
        """Current hand joint angles (rad) by joint name."""
        d = self.data if data is None else data
        return {k: float(d.qpos[a]) for k, a in self.hand_qpos_adr.items()}

    def strain_gauges(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """Torque (N m) about each distal joint (F1, F2, F3), as :meth:`Scene.strain_gauges`."""
        d = self.data if data is None else data
        return np.array([-d.sensordata[a + 1] for a in self._strain_adr])

    def pad_readings(self, data: mujoco.MjData | None = None) -> dict[str, np.ndarray]:
        """Normal force (N) on every tactile cell, ``{"f1"|"f2"|"f3"|"palm": (24,)}``."""
        d = self.data if data is None else data
        return {p: d.sensordata[adr].copy() for p, adr in self._pad_adr.items()}

    def site_position(self, name: str, data: mujoco.MjData | None = None) -> np.ndarray:
        """World position of a hand site (``f1_tip`` ... or a full name)."""
        d = self.data if data is None else data
        full = name if "/" in name else self.hand_prefix + name
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, full)
        if sid < 0:
            raise ValueError(f"unknown hand site {name!r}")
        return d.site_xpos[sid].copy()

    # ---------------------------------------------------------------- rendering
    def render(
        self,
        width: int = 480,
        height: int = 360,
        camera: mujoco.MjvCamera | str | None = None,
        data: mujoco.MjData | None = None,
    ) -> np.ndarray:
        """RGB image (height, width, 3) uint8; default camera: a close view of the object."""
        d = self.data if data is None else data
        if not (0 < width <= self.model.vis.global_.offwidth) or not (
            0 < height <= self.model.vis.global_.offheight
        ):
            raise ValueError(f"render size {width}x{height} exceeds the offscreen buffer")
        if self._renderer is None or (self._renderer.width, self._renderer.height) != (
            width,
            height,
        ):
            self.close()
            self._renderer = mujoco.Renderer(self.model, height=height, width=width)
        if camera is None:
            camera = mujoco.MjvCamera()
            camera.lookat[:] = self.object_centre(d)
            camera.distance = 0.55
            camera.azimuth = 210.0
            camera.elevation = -25.0
        elif isinstance(camera, str):
            cid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            if cid < 0:
                raise ValueError(f"unknown camera {camera!r}")
            camera = cid
        self._renderer.update_scene(d, camera=camera)
        return self._renderer.render().copy()


def build_grasp_scene(
    obj: Any,
    *,
    position: Any = None,
    density: float = CERAMIC_DENSITY,
    n_wall: int = 24,
    timestep: float = 0.002,
    memory: str = "64M",
    arm: str = "floating",
) -> GraspScene:
    """Compose table + free object + mocap BarrettHand and compile (module docstring).

    Args:
        obj: a :class:`~tactile_envs.objects.MugObject` (primitive collision), another ShapeObject,
            a trimesh or an object name (convex-hull collision).
        position: world position (3,) of the object's resting-frame origin; default on the table at
            :data:`GRASP_OBJECT_POSITION` shifted so the mug's body axis stands there.
        density: kg/m^3 for the mass and inertia from the mesh.
        n_wall: wall boxes of a mug (>= 8).
        timestep: physics step (s), in (0, 0.005].
        arm: ``"floating"`` (the hand on a mocap-welded free wrist) or ``"wam"`` (the hand on the
            7-DOF WAM's flange, position-servoed joints with gravity compensation; module
            docstring).
        memory: MuJoCo's arena for contacts, constraints and scratch (``<size memory>``, e.g.
            ``"64M"``); too small a one makes MuJoCo drop contacts (a warning the grasp trial
            reports as an untrustworthy simulation).
    """
    if isinstance(obj, str):
        from tactile_envs.objects import make_object

        obj = make_object(obj)
    mesh, name = _as_mesh(obj)
    if not (isinstance(n_wall, int | np.integer) and n_wall >= 8):
        raise ValueError(f"n_wall must be an integer >= 8, got {n_wall!r}")
    if not (np.isfinite(density) and density > 0):
        raise ValueError(f"density must be a positive number of kg/m^3, got {density!r}")
    if not (0 < timestep <= 0.005):
        raise ValueError(f"timestep must be in (0, 0.005] s, got {timestep!r}")
    if arm not in ARMS:
        raise ValueError(f"arm must be one of {ARMS}, got {arm!r}")
    is_mug = all(hasattr(obj, k) for k in ("field", "body_center", "dims", "handle_direction"))
    if position is None:
        pos = GRASP_OBJECT_POSITION.copy()
        if is_mug:
            pos[:2] -= np.asarray(obj.body_center, dtype=float)[:2]
        pos[2] = TABLE_TOP_Z
    else:
        pos = np.asarray(position, dtype=float).reshape(-1)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"position must be 3 finite numbers, got {position!r}")

    adir = assets_dir()
    root = mjcf.from_path(str(adir / "scene.xml"))
    root.option.timestep = timestep
    root.option.cone = "elliptic"
    root.option.impratio = 10
    if not (isinstance(memory, str) and memory[:-1].isdigit() and memory[-1] in "KMG"):
        raise ValueError(
            f"memory must be a size such as '64M' (digits then K, M or G), got {memory!r}"
        )
    root.size.memory = memory
    table_site = root.find("site", "table_mount")
    if table_site is not None and (adir / "table.xml").is_file():  # the table as its own asset
        table_site.attach(mjcf.from_path(str(adir / "table.xml")))
    hand = mjcf.from_path(str(adir / "bhand.xml"))
    if arm == "wam":  # the hand on the arm's flange, the arm at robot_mount (the exploration scene)
        wam = mjcf.from_path(str(adir / "wam7.xml"))
        wam.find("site", "flange").attach(hand)
        root.find("site", "robot_mount").attach(wam)
        hp = "wam/" + _HAND_BODY_PREFIX
    else:
        # the wrist: a free body welded to a mocap target (a mocap body itself has no velocity, so
        # fingers riding on it would not drag the mug by friction)
        root.worldbody.add("body", name="hand_target", mocap=True, pos=(0.5, 0.0, 1.2))
        mount = root.worldbody.add("body", name="hand_mount", pos=(0.5, 0.0, 1.2), gravcomp=1)
        mount.add("freejoint", name="hand_free")
        mount.add("inertial", pos=(0, 0, 0), mass=0.05, diaginertia=(1e-4, 1e-4, 1e-4))
        mount.add("site", name="hand_site", size=(0.001,), group=4).attach(hand)
        root.equality.add(
            "weld",
            name="wrist_weld",
            body1="hand_target",
            body2="hand_mount",
            relpose=(0, 0, 0, 1, 0, 0, 0),
            solref=(0.01, 1.0),
        )
        hp = _HAND_BODY_PREFIX

    body = root.worldbody.add("body", name="object", pos=pos)
    body.add("freejoint", name="object_free")
    mass = float(mesh.volume * density)
    m2 = mesh.copy()
    m2.density = density
    inertia = np.asarray(m2.moment_inertia, dtype=float)
    evals, evecs = np.linalg.eigh(inertia)
    if np.linalg.det(evecs) < 0:
        evecs[:, 0] *= -1
    iq = np.empty(4)
    mujoco.mju_mat2Quat(iq, evecs.ravel())
    body.add(
        "inertial",
        pos=np.asarray(mesh.center_mass, dtype=float),
        mass=mass,
        diaginertia=np.maximum(evals, 1e-9),
        quat=iq,
    )
    add_visual_mesh(root, body, mesh, "object_shape", mass=0.0)
    if is_mug:
        parts = add_mug_collision(root, body, obj, int(n_wall))
    else:
        body.add(
            "geom",
            name="hull",
            type="mesh",
            mesh="object_shape",
            contype=_MUG_CONTYPE,
            conaffinity=_MUG_CONTYPE,
            condim=4,
            friction=(1.0, 0.01, 0.0001),
            group=3,
            mass=0.0,
        )
        parts = {"hull": ["hull"]}

    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    data = mujoco.MjData(model)

    def gid(n: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)

    part_of_geom = {gid(g): part for part, gs in parts.items() for g in gs}
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "object_free")
    if arm == "wam":
        mocap_id, hjid = -1, -1
        hand_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, hp + "palm")
    else:
        mocap_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hand_target")
        mocap_id = int(model.body_mocapid[mocap_body])
        hand_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hand_mount")
        hjid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "hand_free")
    act = {
        k: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{hp}{k}")
        for k in ("spread", "f1", "f2", "f3", "f1_dist", "f2_dist", "f3_dist")
    }
    qadr = {
        j: int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{hp}{j}")])
        for j in HAND_JOINTS
    }
    dadr = {
        j: int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{hp}{j}")])
        for j in HAND_JOINTS
    }
    finger_of_geom: dict[int, str] = {}
    for g in range(model.ngeom):
        bname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) or ""
        if not bname.startswith(hp):
            continue
        short = bname[len(hp) :]
        finger_of_geom[g] = short.split("_")[0] if short[:1] == "f" else "palm"
    strain = np.array(
        [
            model.sensor_adr[
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{hp}f{k}_strain")
            ]
            for k in (1, 2, 3)
        ]
    )
    pads = {}
    for pad in PADS:
        ids = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{hp}{pad}_pad_{c:02d}")
            for c in range(24)
        ]
        pads[pad] = np.array([model.sensor_adr[i] for i in ids])
    scene = GraspScene(
        model=model,
        data=data,
        obj=obj,
        mass=mass,
        rest_position=pos,
        part_of_geom=part_of_geom,
        object_body_id=bid,
        object_qpos_adr=int(model.jnt_qposadr[jid]),
        object_dof_adr=int(model.jnt_dofadr[jid]),
        mocap_id=mocap_id,
        hand_body_id=int(hand_body),
        hand_free_qpos_adr=int(model.jnt_qposadr[hjid]) if hjid >= 0 else -1,
        hand_free_dof_adr=int(model.jnt_dofadr[hjid]) if hjid >= 0 else -1,
        arm=arm,
        hand_prefix=hp,
        hand_actuator_ids=act,
        hand_qpos_adr=qadr,
        hand_dof_adr=dadr,
        hand_geom_finger=finger_of_geom,
        object_radius=float(
            np.max(np.linalg.norm(mesh.vertices - np.asarray(mesh.center_mass), axis=1))
        ),
        _strain_adr=strain,
        _pad_adr=pads,
    )
    scene.place_object(0.0)
    mujoco.mj_forward(model, data)
    return scene
