"""The scripted demonstrator: the thesis's human trainer, played in MuJoCo (Sections 4.4, 4.7.3).

For a mug and a task, :func:`demonstration_trial` samples the mug's yaw, the approach direction
relative to the handle, the grasp height / stand-off and the finger velocities within the rules of
Section 4.7.3; the grasp is executed and scored by :func:`tactile_envs.sim.grasp.execute_grasp` and
kept as a grasp record psi (Eq. 4.5) if it succeeded. :func:`collect_demonstrations` builds the
training set Psi of Section 4.4.2 this way; :class:`ScriptedDemonstrator` also answers the
"human assistance" of the codebook update (Section 4.6.2): given a failed record it demonstrates a
correct grasp on a mug of the same dims in the same orientation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from tactile_envs.grasp_records import (
    GRASP_RECORD_DIM,
    TASK_NAMES,
    check_task,
    grasp_record,
    unpack_grasp_record,
)
from tactile_envs.objects import make_mug
from tactile_envs.rotations import mat_to_quat
from tactile_envs.sim.grasp import (
    DEFAULT_GRASP_CONFIG,
    GraspConfig,
    GraspOutcome,
    execute_grasp,
)
from tactile_envs.sim.grasp_scene import GraspScene, build_grasp_scene
from tactile_envs.sim.hand import (
    F3_BASE_Y,
    FINGER_REACH,
    KNUCKLE_RADIUS,
    PRESHAPES,
    TASK_PRESHAPE,
)

__all__ = [
    "ScriptedDemonstrator",
    "collect_demonstrations",
    "demonstration_trial",
    "top_grasp_frame",
]


def _body_radius(obj: Any, direction_local: np.ndarray, at_lip: bool = False) -> float:
    """Outer radius of the body along a horizontal direction of the mug's frame.

    The cross-section is the superellipse of semi-axes ``body_radii`` (``lip_radii`` at the lip
    when ``at_lip`` and the mug has them: a tapered or barrel body) and exponent
    ``cross_section_exponent`` (2, an ellipse, unless the mug says otherwise), its first axis
    along the handle direction.
    """
    a, b = getattr(obj, "lip_radii", obj.body_radii) if at_lip else obj.body_radii
    n = float(getattr(obj, "cross_section_exponent", 2.0))
    h = np.asarray(obj.handle_direction, dtype=float)
    c, s = h[0] / math.hypot(h[0], h[1]), h[1] / math.hypot(h[0], h[1])
    d = np.asarray(direction_local[:2], dtype=float)
    u = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]]) / np.linalg.norm(d)
    if n == 2.0:
        return float(1.0 / math.sqrt((u[0] / a) ** 2 + (u[1] / b) ** 2))
    return float(1.0 / (abs(u[0] / a) ** n + abs(u[1] / b) ** n) ** (1.0 / n))


def _f1_base_radius(spread: float, shift: float) -> float:
    """Distance of F1's proximal joint from the body axis, palm shifted ``shift`` towards F3."""
    x = 0.025 + 0.05 * math.sin(spread)
    y = 0.05 * math.cos(spread) - shift  # the palm moves towards F3 (-y), F1 sits at +y
    return math.hypot(x, y)


def _yaw_rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def top_grasp_frame(obj: Any, yaw: float, thumb: np.ndarray) -> tuple[np.ndarray, float]:
    """The palm frame of a top grasp (Section 4.7.3) of ``obj`` at ``yaw`` with the thumb F3
    along the horizontal unit vector ``thumb`` (world), and the shift (m) of the palm along
    ``thumb`` that brings F3's knuckle 4 mm outside the lip: ``(rotation (3, 3), shift)``. The
    palm normal points down and F3 sits at the palm frame's ``-y``."""
    z_axis = np.array([0.0, 0.0, -1.0])
    y_axis = -np.asarray(thumb, dtype=float)
    rot = np.stack([np.cross(y_axis, z_axis), y_axis, z_axis], axis=1)
    r_t = _body_radius(obj, _yaw_rot(yaw).T @ thumb, at_lip=True)
    return rot, max(0.0, r_t - (-F3_BASE_Y - KNUCKLE_RADIUS) + 0.004)


def demonstration_trial(
    obj: Any, task: object, rng: np.random.Generator, yaw: float | None = None
) -> tuple[float, dict[str, np.ndarray]]:
    """Sample one demonstrated grasp (mug yaw + psi^R) following the rules of Section 4.7.3.

    Delivery (wrap preshape, side): the hand on the side away from the handle pointing at it,
    rotated by up to +-25 deg from it; palm normal horizontal with F3 up; palm height in the upper
    part (F3 passes 4-14 mm over the lip; for mugs taller than the hand,
    :data:`~tactile_envs.sim.hand.BHAND_SIZE`, this is the "upper part" of Fig. 4.16a); palm
    12-40 mm off the body (closer, the distal links wrap round to the handle). Transportation (ball
    preshape, top): palm facing down 8-28 mm over the lip (higher for short mugs so the open
    fingertips clear the table), the thumb within +-20 deg of opposite the handle, the palm shifted
    towards the thumb so that F3's knuckle clears the lip, the spread 60-75 deg (wider where F1/F2's
    knuckles would otherwise land on the lip of a wide mug). Finger velocities: F1 = F2 in
    1.6-2.4 rad/s, the thumb F3 at 0.75-0.9 of that (Section 4.7.3: the thumb a little slower).

    ``yaw``: the mug's yaw; None draws it uniformly (it is drawn from ``rng`` either way, so the
    random stream does not depend on it). Returns ``(yaw, grasp)`` with the grasp as in
    :func:`tactile_envs.grasp_records.grasp_from_record`.
    """
    task = check_task(task)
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
        z_rel = height / 2.0 - (-F3_BASE_Y - KNUCKLE_RADIUS) + f3_clear  # F3 knuckle over the lip
        pos = -standoff * d + np.array([0.0, 0.0, z_rel])
    else:
        pre = PRESHAPES[TASK_PRESHAPE["transportation"]]
        spread = float(rng.uniform(pre.spread, pre.spread + math.radians(15.0)))
        delta = math.radians(rng.uniform(-20.0, 20.0))
        thumb = _yaw_rot(delta) @ (-h)
        rot, clear = top_grasp_frame(obj, yaw, thumb)
        shift = clear + rng.uniform(0.0, 0.006)
        # widen the spread until F1/F2's knuckles clear the lip too (wide mugs such as Pluto)
        r_max = max(
            _body_radius(obj, np.array([math.cos(t), math.sin(t)]), at_lip=True)
            for t in np.linspace(0.0, math.pi, 13)
        )
        while (
            spread < 0.5 * math.pi
            and _f1_base_radius(spread, shift) - KNUCKLE_RADIUS < r_max + 0.004
        ):
            spread += math.radians(2.0)
        gap_min = max(0.008, FINGER_REACH + 0.012 - height)
        gap = gap_min + rng.uniform(0.0, 0.02)
        pos = shift * thumb + np.array([0.0, 0.0, height / 2.0 + gap])
    joint_init = pre.joint_init
    if task == "transportation":
        joint_init = np.array([spread, *pre.prox])
    grasp = {
        "joint_init": joint_init,
        "finger_velocity": vel,
        "hand_position": pos,
        "hand_quaternion": mat_to_quat(rot),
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
        task = check_task(task)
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
        if rec.size != GRASP_RECORD_DIM or not np.all(np.isfinite(rec)):
            raise ValueError(
                f"failed_record must be a finite 25-number grasp record, got {rec.size}"
            )
        fields = unpack_grasp_record(rec)
        task = TASK_NAMES[int(np.argmax(fields["task"]))]
        dims = fields["object_dims"]
        if self.object_factory is not None:
            obj = self.object_factory(dims)
        else:
            obj = make_mug(dims, units="m", name="mug_demo")
        # teach the grasp for the situation that failed: the failed record's approach direction
        # gives the mug's orientation (delivery: towards the handle; transportation: away from it)
        a = fields["approach"]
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
    friction: float | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """``n`` successful demonstrations on one mug and task: records ``(n, 25)`` and statistics.

    Trials are drawn from ``np.random.default_rng(seed)`` until ``n`` succeed or ``max_attempts``
    (default ``8 n``) trials were run (then fewer rows are returned). ``friction``: the hand-mug
    sliding friction of the trials (None: the scene's, 1.0); a grasp kept at the lowest friction
    ``TaskGrasp-v0`` draws holds over its whole range. Statistics: ``trials``, ``successes``,
    ``lifted``, ``task_ok``, ``yaws`` of the kept grasps.
    """
    task = check_task(task)
    if not (isinstance(n, int | np.integer) and n >= 0):
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    rng = np.random.default_rng(seed)
    scene = build_grasp_scene(obj)
    if friction is not None:
        scene.set_contact_friction(float(friction))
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
    return np.asarray(recs, dtype=float).reshape(-1, GRASP_RECORD_DIM), stats
