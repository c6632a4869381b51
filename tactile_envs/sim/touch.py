"""Touch execution: move the fingertip along an approach line until it touches the object.

Thesis procedure (Section 3.3.3, end; Section 3.5.4 and Fig. 3.14): the desired sample point ``p =
x*_{o,n+1}`` (Eq. 3.23) may lie inside, on or outside the true surface; the manipulator moves along
the approach direction ``u`` (the estimated surface normal, inward) and the touch-down point is the
measurement. Here the fingertip is first put at the standoff ``s_0 = p - d u`` and then moved along
``s(t) = s_0 + t u``, ``0 <= t <= max_travel``; the contact is where it stops, so it lies before
``p`` when ``p`` is inside the object and beyond it when ``p`` is outside. Nothing touched within
``max_travel`` (measured from ``s_0``) is a *miss*.

Touching finger: F3 in the hooked touch posture (:data:`~tactile_envs.sim.scene.TOUCH_HAND_Q`); the
approach direction is the axis of its distal link (site ``f3_tip``, z axis), whose rounded tip leads
the rest of the hand. The roll about ``u`` is chosen so that the palm points down for side touches
and the wrist is on the robot's side for top touches (:func:`default_roll`).

Modes (one interface, :class:`TouchExecutor`)
    ``physics``: DLS IK to the standoff pose, a minimum-jerk joint-space transfer (object contacts
    disabled during the transfer: it is not part of the measurement, and no path planner is
    claimed), then a Cartesian approach at ``speed`` by resolved-rate DLS IK on the position servos,
    stopping when the F3 pad's touch sensors (or any robot-object contact) exceed
    ``force_threshold``. The reported point is the force-weighted mean of the robot-object contact
    points, the normal the contact normal, the pad/cell the most loaded tactile cell. Path length
    (fingertip) and simulated time of the whole touch are counted.
    ``ray``: :func:`mujoco.mj_rayMesh` from ``s_0`` along ``u`` against the object's exact
    triangles; the ray starts at the tip site (the pad's leading point), so it traces what the
    rounded tip touches when ``u`` is along the surface normal. Pad/cell are the fixed convention
    ``("f3", 22)`` (the middle cell of the tip row) and the force is 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from tactile_envs.objects.raycast import MeshRayCaster
from tactile_envs.sim.ik import solve_ik
from tactile_envs.sim.model_gen import PAD_SHAPE
from tactile_envs.validation import point_array, positive_float

__all__ = [
    "TOUCH_MODES",
    "TOUCH_STATUSES",
    "RayTouch",
    "TouchExecutor",
    "TouchResult",
    "default_roll",
]

TOUCH_MODES = ("ray", "physics")
TOUCH_STATUSES = ("contact", "miss", "unreachable")
_TIP_CELL = (PAD_SHAPE["finger"][0] - 1) * PAD_SHAPE["finger"][1] + PAD_SHAPE["finger"][1] // 2


@dataclass(frozen=True)
class TouchResult:
    """Outcome of one touch.

    Attributes:
        status: ``"contact"``, ``"miss"`` (nothing within ``max_travel``) or ``"unreachable"``.
        point: contact point (3,) in world coordinates (with the optional noise), None unless
        contact.
        normal: unit outward surface normal at the contact (3,), None unless contact.
        force: normal force (N) measured by the pad at detection (0 in ray mode).
        pad: tactile pad that fired (``"f1"``, ``"f2"``, ``"f3"``, ``"palm"``, or the name of the
        robot
            geom for a contact outside every pad); None unless contact.
        cell: index of the most loaded cell of that pad (row * ncols + col), -1 if none.
        travel: distance moved along ``u`` from the standoff point (m).
        path_length: fingertip path length of the whole touch (m; ray mode: ``travel``).
        sim_time: simulated time of the whole touch (s; 0 in ray mode).
        message: why a touch was a miss or unreachable.
    """

    status: str
    point: np.ndarray | None
    normal: np.ndarray | None
    force: float
    pad: str | None
    cell: int
    travel: float
    path_length: float
    sim_time: float
    message: str = ""


def default_roll(u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Direction for the tip site's x axis (the touch posture's palm normal) given ``u``, ``p``.

    ``-e_z + 0.5 h`` projected orthogonally to ``u``, with ``h`` the horizontal direction from the
    robot
    base (world origin) to ``p``: palm down for side touches, wrist towards the robot for top
    touches.
    """
    h = np.array([p[0], p[1], 0.0])
    n = np.linalg.norm(h)
    h = h / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
    r = np.array([0.0, 0.0, -1.0]) + 0.5 * h
    r -= np.dot(r, u) * u
    n = np.linalg.norm(r)
    if n < 1e-6:  # u along -e_z + h/2: any perpendicular will do
        r = np.cross(u, [0.0, 1.0, 0.0])
        n = np.linalg.norm(r)
    return r / n


class _LineTouch:
    """What every touch executor shares: the approach-line protocol of the module docstring.

    A subclass gives :meth:`_cast` (distance and face normal of the first surface hit along a
    ray) and, for a mode other than ray touches, :meth:`_approach`. Here: the argument checks,
    the per-touch ``standoff``/``max_travel`` override, the "standoff inside the object" check,
    the ray touch's contact/miss rule and the contact noise.
    """

    mode = "ray"

    def __init__(self, standoff: float, max_travel: float, noise_std: float) -> None:
        for name, val in (("standoff", standoff), ("max_travel", max_travel)):
            positive_float(val, name)
        positive_float(noise_std, "noise_std", allow_zero=True)
        if max_travel <= standoff:
            raise ValueError(
                f"max_travel ({max_travel}) must exceed standoff ({standoff}): travel is measured "
                "from the standoff point"
            )
        self.standoff = float(standoff)
        self.max_travel = float(max_travel)
        self.noise_std = float(noise_std)

    # ------------------------------------------------------------------ public
    def touch(
        self,
        p: np.ndarray,
        u: np.ndarray,
        rng: np.random.Generator | None = None,
        *,
        standoff: float | None = None,
        max_travel: float | None = None,
    ) -> TouchResult:
        """Touch along the line through ``p`` with direction ``u`` (normalised here).

        ``standoff`` and ``max_travel`` override the executor's values for this touch only (the
        exploration env starts every approach on the boundary of its region of interest).
        """
        if standoff is None and max_travel is None:
            return self._touch(p, u, rng)
        d = self.standoff if standoff is None else float(standoff)
        t = self.max_travel if max_travel is None else float(max_travel)
        if not (np.isfinite(d) and d > 0 and np.isfinite(t) and t > d):
            raise ValueError(
                f"need 0 < standoff < max_travel (finite), got standoff={standoff!r}, "
                f"max_travel={max_travel!r}"
            )
        saved = self.standoff, self.max_travel
        self.standoff, self.max_travel = d, t
        try:
            return self._touch(p, u, rng)
        finally:
            self.standoff, self.max_travel = saved

    def _touch(self, p: np.ndarray, u: np.ndarray, rng: np.random.Generator | None) -> TouchResult:
        p = point_array(p, "p")
        u = point_array(u, "u")
        n = np.linalg.norm(u)
        if n < 1e-9:
            raise ValueError(f"u must be non-zero, got {u!r}")
        u = u / n
        if self.noise_std > 0 and not isinstance(rng, np.random.Generator):
            raise ValueError(
                f"noise_std={self.noise_std} > 0 needs rng, a numpy.random.Generator "
                f"(got {type(rng).__name__})"
            )
        start = p - self.standoff * u
        dist, normal = self._cast(start, u)
        if dist >= 0 and np.dot(normal, u) > 0:
            return self._fail(
                "unreachable", 0.0, "the standoff point is inside the object; increase standoff"
            )
        res = self._approach(start, u, dist, normal)
        if res.status == "contact" and self.noise_std > 0:
            noisy = res.point + rng.normal(0.0, self.noise_std, size=3)
            res = TouchResult(**{**res.__dict__, "point": noisy})
        return res

    # ------------------------------------------------------------------ helpers
    def _cast(self, start: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray]:
        raise NotImplementedError

    def _approach(
        self, start: np.ndarray, u: np.ndarray, dist: float, normal: np.ndarray
    ) -> TouchResult:
        return self._ray_result(start, u, dist, normal)

    def _fail(self, status: str, travel: float, message: str, path=0.0, time=0.0) -> TouchResult:
        return TouchResult(status, None, None, 0.0, None, -1, travel, path, time, message)

    def _miss(self) -> TouchResult:
        """Nothing touched within ``max_travel``."""
        return self._fail(
            "miss",
            self.max_travel,
            f"no contact within max_travel={self.max_travel} m",
            path=self.max_travel,
        )

    def _ray_result(
        self, start: np.ndarray, u: np.ndarray, dist: float, normal: np.ndarray
    ) -> TouchResult:
        if dist < 0 or dist > self.max_travel:
            return self._miss()
        normal = np.array(normal, dtype=np.float64)
        normal /= np.linalg.norm(normal)
        return TouchResult(
            "contact", start + dist * u, normal, 0.0, "f3", _TIP_CELL, dist, dist, 0.0, ""
        )


class RayTouch(_LineTouch):
    """Ray touches on an object alone, without a robot scene (the exploration env's default).

    The same protocol and results as :class:`TouchExecutor` in ``"ray"`` mode (the same hits and
    normals as :func:`mujoco.mj_rayMesh` on the same triangles, to float32 rounding), cast by
    the object's :class:`~tactile_envs.objects.raycast.MeshRayCaster` in its own frame: nothing
    is compiled, so a new object or pose costs nothing here.

    Args:
        caster: the object's :class:`~tactile_envs.objects.raycast.MeshRayCaster` (resting frame).
        pose: (4, 4) rigid world pose of the object's resting frame.
        standoff, max_travel, noise_std: as for :class:`TouchExecutor`.
        tip_radius: radius (m) of the fingertip swept along the line (0: a point, the idealised
            ray touch). With a radius the touch is a sphere cast
            (:meth:`~tactile_envs.objects.raycast.MeshRayCaster.sphere_cast`): the contact is
            where the fingertip first meets the surface, the point reported is the touched
            surface point (what a fingertip sensor measures, generally off the line) and the
            normal the contact normal; a line passing the object closer than the radius
            touches it. :data:`~tactile_envs.sim.model_gen.FINGERTIP_RADIUS` (9 mm) is the
            BarrettHand's.
    """

    def __init__(
        self,
        caster: MeshRayCaster,
        pose: np.ndarray,
        standoff: float = 0.05,
        max_travel: float = 0.15,
        noise_std: float = 0.0,
        *,
        tip_radius: float = 0.0,
    ) -> None:
        super().__init__(standoff, max_travel, noise_std)
        self.caster = caster
        self.pose = np.asarray(pose, dtype=np.float64)
        self.tip_radius = positive_float(tip_radius, "tip_radius", allow_zero=True)

    def _cast(self, start: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray | None]:
        return self.caster.cast_world(start, u, self.pose)

    def _approach(
        self, start: np.ndarray, u: np.ndarray, dist: float, normal: np.ndarray
    ) -> TouchResult:
        if self.tip_radius == 0.0:
            return self._ray_result(start, u, dist, normal)
        rot, pos = self.pose[:3, :3], self.pose[:3, 3]
        t, point, n = self.caster.sphere_cast((start - pos) @ rot, u @ rot, self.tip_radius)
        if t == 0.0:
            return self._fail(
                "unreachable", 0.0, "the fingertip overlaps the object at the standoff point"
            )
        if t < 0 or t > self.max_travel:
            return self._miss()
        return TouchResult(
            "contact", rot @ point + pos, rot @ n, 0.0, "f3", _TIP_CELL, t, t, 0.0, ""
        )


class TouchExecutor(_LineTouch):
    """Execute touches on ``scene``'s object (see the module docstring).

    Args:
        scene: a :class:`~tactile_envs.sim.scene.Scene`.
        mode: ``"ray"`` (fast, default) or ``"physics"``.
        standoff: distance ``d`` (m) before ``p`` where the approach starts.
        max_travel: longest travel (m) from the standoff point before a miss is reported.
        force_threshold: pad force (N) that counts as a touch (physics mode).
        noise_std: standard deviation (m) of isotropic Gaussian noise added to contact points; needs
            an ``rng`` in :meth:`touch` when > 0.
        speed: approach speed (m/s, physics mode). The force at detection is dominated by the
            impact and grows with it (about 70 N per m/s on the sphere: 7 N at 0.1 m/s, 1.4 N at
            0.02 m/s); the contact point does not change measurably.
        check_reach: in ray mode, also solve the IK for the standoff pose and report unreachable
            targets as physics mode does (slower).
    """

    def __init__(
        self,
        scene,
        mode: str = "ray",
        standoff: float = 0.05,
        max_travel: float = 0.15,
        force_threshold: float = 0.2,
        noise_std: float = 0.0,
        *,
        speed: float = 0.1,
        check_reach: bool = False,
    ) -> None:
        if mode not in TOUCH_MODES:
            raise ValueError(f"mode must be one of {TOUCH_MODES}, got {mode!r}")
        for name, val in (("force_threshold", force_threshold), ("speed", speed)):
            positive_float(val, name)
        super().__init__(standoff, max_travel, noise_std)
        self.scene = scene
        self.mode = mode
        self.force_threshold = float(force_threshold)
        self.speed = float(speed)
        self.check_reach = bool(check_reach)
        m = scene.model
        self._tip = scene.site_id("fingertip")
        self._obj_geom = scene.object_geom_id
        self._obj_col = scene.object_collision_geom_id
        self._robot_geoms = set(int(g) for g in scene.robot_geom_ids)
        self._col_bits = (
            int(m.geom_contype[self._obj_col]),
            int(m.geom_conaffinity[self._obj_col]),
        )
        self._normal = np.zeros(3)
        self._f3_adr = scene._pad_sensor_adr["f3"]
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._force6 = np.zeros(6)

    # ------------------------------------------------------------------ helpers
    def _cast(self, start: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray]:
        dist = mujoco.mj_rayMesh(
            self.scene.model, self.scene.data, self._obj_geom, start, u, self._normal
        )
        return float(dist), self._normal

    def _approach(
        self, start: np.ndarray, u: np.ndarray, dist: float, normal: np.ndarray
    ) -> TouchResult:
        if self.mode == "physics":
            return self._touch_physics(start, u)
        if self.check_reach:
            ik = solve_ik(self.scene, "fingertip", start, u, roll_dir=default_roll(u, start))
            if not ik.success:
                return self._fail("unreachable", 0.0, ik.message)
        return self._ray_result(start, u, dist, normal)

    def _set_object_contacts(self, on: bool) -> None:
        m = self.scene.model
        m.geom_contype[self._obj_col] = self._col_bits[0] if on else 0
        m.geom_conaffinity[self._obj_col] = self._col_bits[1] if on else 0

    def _touch_physics(self, start: np.ndarray, u: np.ndarray) -> TouchResult:
        sc = self.scene
        m, d = sc.model, sc.data
        roll = default_roll(u, start)
        ik = solve_ik(sc, "fingertip", start, u, roll_dir=roll)
        if not ik.success:
            return self._fail("unreachable", 0.0, ik.message)
        dt = m.opt.timestep
        path = 0.0
        t0 = d.time
        tip_prev = d.site_xpos[self._tip].copy()

        # 1. Transfer: minimum-jerk joint trajectory (peak speed 1.875 dq / T <= 1.5 rad/s).
        q_from = sc.arm_q
        dq = ik.q - q_from
        duration = max(0.2, 1.875 * float(np.max(np.abs(dq))) / 1.5)
        steps = int(np.ceil(duration / dt))
        self._set_object_contacts(False)
        try:
            settle = int(0.6 / dt)
            for k in range(1, steps + settle + 1):
                s = min(1.0, k / steps)
                blend = 10 * s**3 - 15 * s**4 + 6 * s**5
                d.ctrl[sc.arm_actuator_ids] = q_from + blend * dq
                mujoco.mj_step(m, d)
                tip = d.site_xpos[self._tip]
                path += float(np.linalg.norm(tip - tip_prev))
                tip_prev = tip.copy()
                # settled: at the standoff within 0.5 mm and nearly at rest
                if (
                    k >= steps
                    and np.linalg.norm(tip - start) < 5e-4
                    and np.max(np.abs(d.qvel[sc.arm_dof_adr])) < 0.02
                ):
                    break
        finally:
            self._set_object_contacts(True)
        mujoco.mj_forward(m, d)
        if d.ncon and self._robot_object_contacts():
            return self._fail(
                "unreachable",
                0.0,
                "the hand is in contact with the object at the standoff pose",
                path,
                d.time - t0,
            )

        # 2. Approach: resolved-rate DLS IK on the reference configuration (kin_data).
        kd = sc.kin_data
        q_ref = ik.q.copy()
        # hold the frame the IK reached (it may have fallen back from the roll preference)
        kd.qpos[sc.arm_qpos_adr] = q_ref
        mujoco.mj_kinematics(m, kd)
        rt = kd.site_xmat[self._tip].reshape(3, 3).copy()
        dof, adr = sc.arm_dof_adr, sc.arm_qpos_adr
        lo, hi = sc.joint_range[:, 0], sc.joint_range[:, 1]
        n_steps = int(np.ceil(self.max_travel / (self.speed * dt)))
        for k in range(1, n_steps + 1):
            x_ref = start + min(self.max_travel, k * self.speed * dt) * u
            kd.qpos[adr] = q_ref
            mujoco.mj_kinematics(m, kd)
            mujoco.mj_comPos(m, kd)
            mujoco.mj_jacSite(m, kd, self._jacp, self._jacr, self._tip)
            r = kd.site_xmat[self._tip].reshape(3, 3)
            eo = 0.5 * (np.cross(r[:, 0], rt[:, 0]) + np.cross(r[:, 2], rt[:, 2]))
            e = np.concatenate([x_ref - kd.site_xpos[self._tip], eo])
            j = np.vstack([self._jacp[:, dof], self._jacr[:, dof]])
            q_new = q_ref + j.T @ np.linalg.solve(j @ j.T + 1e-6 * np.eye(6), e)
            q_ref = np.clip(q_new, lo, hi)
            d.ctrl[sc.arm_actuator_ids] = q_ref
            mujoco.mj_step(m, d)
            tip = d.site_xpos[self._tip]
            path += float(np.linalg.norm(tip - tip_prev))
            tip_prev = tip.copy()
            if d.ncon:
                hit = self._detect(u)
                if hit is not None:
                    point, normal, force, pad, cell = hit
                    travel = float(np.dot(point - start, u))
                    return TouchResult(
                        "contact", point, normal, force, pad, cell, travel, path, d.time - t0, ""
                    )
            if np.linalg.norm(kd.site_xpos[self._tip] - x_ref) > 2e-3:
                return self._fail(
                    "unreachable",
                    float(np.dot(tip - start, u)),
                    "the approach line leaves the workspace (joint limits) before any contact",
                    path,
                    d.time - t0,
                )
        return self._fail(
            "miss",
            self.max_travel,
            f"no contact within max_travel={self.max_travel} m",
            path,
            d.time - t0,
        )

    def _robot_object_contacts(self) -> list[tuple[int, int]]:
        d = self.scene.data
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 == self._obj_col and g2 in self._robot_geoms:
                out.append((i, g2))
            elif g2 == self._obj_col and g1 in self._robot_geoms:
                out.append((i, g1))
        return out

    def _detect(self, u: np.ndarray):
        sc = self.scene
        m, d = sc.model, sc.data
        pairs = self._robot_object_contacts()
        if not pairs:
            return None
        f3 = d.sensordata[self._f3_adr]
        total = 0.0
        point = np.zeros(3)
        normal = np.zeros(3)
        geoms = {}
        for i, g in pairs:
            mujoco.mj_contactForce(m, d, i, self._force6)
            fn = max(float(self._force6[0]), 0.0)
            c = d.contact[i]
            nrm = np.array(c.frame[:3])
            if np.dot(nrm, u) > 0:
                nrm = -nrm
            total += fn
            point += fn * c.pos
            normal += fn * nrm
            geoms[g] = geoms.get(g, 0.0) + fn
        if max(total, float(f3.sum())) < self.force_threshold or total <= 0:
            return None
        point /= total
        normal /= np.linalg.norm(normal)
        pads = sc.pad_readings()
        pad = max(pads, key=lambda k: pads[k].max())
        if pads[pad].max() > 0:
            cell = int(np.argmax(pads[pad]))
            force = float(pads[pad].sum())
        else:
            pad = sc.geom_name(max(geoms, key=geoms.get))
            cell = -1
            force = total
        return point, normal, force, pad, cell
