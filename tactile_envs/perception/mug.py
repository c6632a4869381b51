"""Tactile perception of a mug standing on the table: main-body dims and handle direction by touch.

The grasp planner of thesis Chapter 4 is given the mug's main-body dimensions psi^O = (L, W, H)
and the handle direction (the approach direction psi^D follows from it,
:func:`~tactile_envs.grasp_records.preferred_approach`). This module measures both by touch with
the exploration machinery of Chapter 3 (:class:`~tactile_envs.exploration.ExplorationTask`, its
GPIS and contact/miss rule, ray touches or physics touches of the WAM's fingertip), reading
nothing of the ground truth but the region of interest and the table height that every
exploration episode is given.

Why not the GPIS level set alone: with 20-60 touches (thesis sampler or random) the zero level set
of the posterior mean is a smooth blob with neither the handle (a ~1 cm thick loop) nor the
cavity, so the estimate uses what the touches themselves show. An episode has two parts:

1. **Handle-seeking initial touches** (:meth:`MugPerception.initial_touches`, not counted in the
   touch budget, like the thesis's initial touches): a *ring* of ``n_ring`` horizontal touches
   towards the region's centre, 12 mm above the table (below any handle), gives the body axis and
   radius (a robust circle fit); ``n_lip`` touches from above on the wall (radius - 2 mm) give the
   lip height ``H`` (the highest point of the body); then *tangent lines*: horizontal lines that
   pass the body 1.5 mm outside its widest ring contact, at 30% and 80% of ``H`` (near a handle's
   attachments, where its horizontal section reaches furthest out), in ``n_tangent`` directions.
   Such a line cannot touch the body, so a contact on it is the handle, and a line covers the
   handle azimuths within about +-35 deg of its closest point to the axis. The first hit is
   repeated along the reversed line, which touches the other side of the handle: the handle's
   mid-plane lies between the two contacts. Lines stop at the first hit.
2. **Policy touches** (:meth:`MugPerception.touch`): ``touch_policy(task) -> candidate index``
   over the task's K candidates; the default is the thesis's multi-fidelity sampler
   (:func:`~tactile_envs.exploration.multi_fidelity_touch`, Eq. 3.21-3.23); any
   :class:`policies.Policy` is callable this way too.

The estimate (:func:`estimate_mug`, from the contacts, their normals and the GPIS surface):

* *body*: contacts whose normal is horizontal and faces away from the body axis (the cavity's
  inner wall faces towards it) are fitted by a circle with a soft-L1 loss (5 mm scale, then
  within 5 mm of it). Contacts more than 3 mm outside the body, or just outside it with a normal
  whose horizontal part is more than ~25 deg from radial (a side of the handle, its blend into
  the wall), are *handle* contacts; those inside are dropped. The handle direction and an
  ellipse with axes along and across it (fitted to the body contacts away from the handle's
  azimuth) are then refined in turn, the handle contacts re-classified against the ellipse each
  time: ``L = 2a`` along the handle, ``W = 2b`` across (``MugObject.dims``), or ``L = W = 2R``
  if fewer than 5 body contacts span the body or the ellipse fits them worse than the circle
  (or departs from it by more than 10%).
* ``H``: the highest contact within the body radius (the lip), minus the table height.
* *handle direction*: the principal horizontal direction (through the body axis) of the handle
  contacts, signed towards the ones that stand out most: for contacts on both faces of the
  handle (the tangent pair) it is the handle's mid-plane. Without handle contacts, the direction
  to the estimated-surface point (GPIS zero level set) furthest outside the body, else the
  world +x with ``handle_found=False``.

Coordinates are world metres; the handle direction is a horizontal unit vector.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from tactile_envs.estimation import EstimatorConfig
from tactile_envs.exploration import (
    ApproachLine,
    ExplorationTask,
    TaskSettings,
    multi_fidelity_touch,
    yaw_pose,
)
from tactile_envs.sim.scene import DEFAULT_OBJECT_POSITION, build_scene
from tactile_envs.sim.touch import TOUCH_MODES, TouchExecutor
from tactile_envs.validation import check_choice, finite_float, points_array, positive_int

__all__ = [
    "DEFAULT_PERCEPTION_CONFIG",
    "PERCEPTION_MODES",
    "MugEstimate",
    "MugPerception",
    "check_perception",
    "estimate_mug",
    "handle_angle_error_deg",
    "perceive_mug",
    "true_handle_direction",
]

#: Where a grasp env's object dims and handle direction come from: the ground truth or touch.
PERCEPTION_MODES: tuple[str, ...] = ("truth", "tactile")

#: GPIS settings of a perception episode: a 24^3 grid (the estimate does not read the grid; the
#: candidates do).
DEFAULT_PERCEPTION_CONFIG = EstimatorConfig(resolution=24)

#: Height (m) of the ring touches above the table: below any handle, above the rounded foot.
RING_HEIGHT = 0.012
#: Clearance (m) of the tangent lines outside the widest ring contact.
TANGENT_CLEARANCE = 0.0015
#: Heights of the tangent lines, as fractions of the measured lip height.
TANGENT_HEIGHTS = (0.3, 0.8)
#: A contact this far (m) outside the fitted body is a handle contact.
HANDLE_MARGIN = 0.003
#: Gate (m) of the first, circular body fit: within it of the circle a contact is the body.
BODY_GATE = 0.005
#: A contact normal within 60 deg of horizontal whose horizontal part is further than this
#: (cosine) from the radial direction, just outside the body, faces sideways: a side of the
#: handle or its blend into the wall (the body's own normals are within ~5 deg of radial for
#: L/W up to 1.1).
SIDEWAYS_COSINE = 0.9
#: Pads whose contact normals the estimate uses: the touching fingertip (F3; ray touches report
#: it). The ring's circle is fitted to fingertip contacts only.
FINGERTIP_PADS = ("f3",)
#: Lip touches aim this far (m) inside the fitted outer radius (on a wall of 3 mm or more).
LIP_INSET = 0.002


@dataclass(frozen=True)
class MugEstimate:
    """What touch says about a mug.

    Attributes
    ----------
    dims:
        (L, W, H) metres, main-body outer length (along the handle), width, height (as
        ``MugObject.dims``).
    handle_direction:
        Unit horizontal world vector from the body axis towards the handle.
    body_centre:
        World point of the body axis at table height.
    handle_found:
        Whether any contact or estimated-surface point stood out from the body.
    body_contacts, handle_contacts:
        Indices of the contacts classified as the body and as the handle.
    """

    dims: np.ndarray
    handle_direction: np.ndarray
    body_centre: np.ndarray
    handle_found: bool
    body_contacts: np.ndarray
    handle_contacts: np.ndarray

    @property
    def n_body_contacts(self) -> int:
        return len(self.body_contacts)

    @property
    def n_handle_contacts(self) -> int:
        return len(self.handle_contacts)


def _circle_fit(
    xy: np.ndarray, scale: float = 0.001, start: tuple[np.ndarray, float] | None = None
) -> tuple[np.ndarray, float]:
    """Robust circle (centre (2,), radius) through ``xy`` (n >= 3): soft-L1 loss of ``scale`` m,
    from ``start`` (default: the centroid and the median distance to it)."""
    if start is None:
        c0 = xy.mean(axis=0)
        r0 = float(np.median(np.linalg.norm(xy - c0, axis=1)))
    else:
        c0, r0 = np.asarray(start[0], dtype=float), float(start[1])

    def res(p: np.ndarray) -> np.ndarray:
        return np.linalg.norm(xy - p[:2], axis=1) - p[2]

    sol = least_squares(res, np.r_[c0, r0], loss="soft_l1", f_scale=scale)
    return sol.x[:2], float(abs(sol.x[2]))


def _consensus_circle(xy: np.ndarray, nxy: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """The circumcircle of three of the contacts ``xy`` (at most the first 16) that the most
    contacts lie on (within :data:`BODY_GATE`, normal within ~25 deg of radial), and which contacts
    do: a handle contact with a horizontal normal cannot drag the first body fit."""
    m = min(len(xy), 16)
    idx = np.array([(i, j, k) for i in range(m) for j in range(i + 1, m) for k in range(j + 1, m)])
    p1, p2, p3 = xy[idx[:, 0]], xy[idx[:, 1]], xy[idx[:, 2]]
    d = 2.0 * (
        p1[:, 0] * (p2[:, 1] - p3[:, 1])
        + p2[:, 0] * (p3[:, 1] - p1[:, 1])
        + p3[:, 0] * (p1[:, 1] - p2[:, 1])
    )
    ok = np.abs(d) > 1e-12
    if not ok.any():
        c = xy.mean(axis=0)
        return c, float(np.median(np.linalg.norm(xy - c, axis=1))), np.ones(len(xy), bool)
    p1, p2, p3, d = p1[ok], p2[ok], p3[ok], d[ok]
    s1, s2, s3 = (p1**2).sum(1), (p2**2).sum(1), (p3**2).sum(1)
    cx = (s1 * (p2[:, 1] - p3[:, 1]) + s2 * (p3[:, 1] - p1[:, 1]) + s3 * (p1[:, 1] - p2[:, 1])) / d
    cy = (s1 * (p3[:, 0] - p2[:, 0]) + s2 * (p1[:, 0] - p3[:, 0]) + s3 * (p2[:, 0] - p1[:, 0])) / d
    centres = np.column_stack([cx, cy])
    radii = np.linalg.norm(p1 - centres, axis=1)
    off = xy[None, :, :] - centres[:, None, :]  # (candidates, contacts, 2)
    dist = np.linalg.norm(off, axis=2)
    cos = np.einsum("cij,ij->ci", off, nxy) / np.maximum(
        dist * np.linalg.norm(nxy, axis=1)[None, :], 1e-12
    )
    on = (np.abs(dist - radii[:, None]) < BODY_GATE) & (cos > SIDEWAYS_COSINE)
    votes = on.sum(axis=1) - 1e-3 * np.abs(dist - radii[:, None]).mean(axis=1) / BODY_GATE
    best = int(np.argmax(votes))
    return centres[best], float(radii[best]), on[best]


def _ellipse_fit(uv: np.ndarray, r: float) -> tuple[np.ndarray, float, float]:
    """Ellipse with axes along u and v (centre (2,), a, b) through the body contacts ``uv``."""

    def res(p: np.ndarray) -> np.ndarray:
        d = uv - p[:2]
        a, b = abs(p[2]), abs(p[3])
        rho = np.sqrt((d[:, 0] / a) ** 2 + (d[:, 1] / b) ** 2)
        return (rho - 1.0) * math.sqrt(a * b)

    sol = least_squares(res, np.r_[0.0, 0.0, r, r], loss="soft_l1", f_scale=0.001)
    return sol.x[:2], float(abs(sol.x[2])), float(abs(sol.x[3]))


def _principal_direction(d: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Unit direction through the origin best fitting the 2-D offsets ``d`` (unweighted), signed
    towards their ``weights``-weighted sum."""
    w, v = np.linalg.eigh(d.T @ d)
    e = v[:, int(np.argmax(w))]
    if float(e @ (weights @ d)) < 0:
        e = -e
    return e


def _ellipse_radius(uv: np.ndarray, a: float, b: float) -> np.ndarray:
    """Radius of the ellipse (semi-axes a along u, b along v) in the directions of ``uv``."""
    th = np.arctan2(uv[:, 1], uv[:, 0])
    return a * b / np.sqrt((b * np.cos(th)) ** 2 + (a * np.sin(th)) ** 2)


def estimate_mug(
    points: Any,
    normals: Any,
    table_height: float,
    surface_points: Any = None,
) -> MugEstimate:
    """The mug estimate from contacts (see the module docstring).

    ``points``/``normals``: contact points and outward unit normals (n, 3), world; a zero normal
    means "not measured" (such contacts still count for the lip and the handle). ``table_height``:
    z of the table top. ``surface_points``: estimated-surface points (GPIS zero level set) for the
    handle fallback. Needs at least 3 side contacts with horizontal normals (ValueError
    otherwise).
    """
    p = points_array(points, "points")
    n = points_array(normals, "normals")
    if n.shape != p.shape:
        raise ValueError(f"normals must match points {p.shape}, got {n.shape}")
    z0 = finite_float(table_height, "table_height")
    nlen = np.linalg.norm(n, axis=1)
    nxy = np.linalg.norm(n[:, :2], axis=1)
    horizontal = (nlen > 0.5) & (np.abs(n[:, 2]) < 0.5 * np.maximum(nlen, 1e-12))
    tilted = (nlen > 0.5) & (nxy > 0.5 * nlen)  # within 60 deg of horizontal
    wall = horizontal & (p[:, 2] > z0 + 0.003)
    if wall.sum() < 3:
        raise ValueError(
            f"need at least 3 side contacts with measured horizontal normals, got {wall.sum()}"
        )
    above = p[:, 2] > z0 + 0.003
    # a circle first, with a loose gate (an elliptic body departs from its circle by ~2 mm),
    # started from the circumcircle of side contacts that most contacts agree with
    centre, radius, agree = _consensus_circle(p[wall, :2], n[wall, :2])
    if agree.sum() >= 3:
        centre, radius = _circle_fit(p[wall][agree, :2], scale=BODY_GATE, start=(centre, radius))
    a = b = radius
    u = np.array([1.0, 0.0])

    def classify(centre: np.ndarray, margin: float) -> tuple[np.ndarray, ...]:
        d = p[:, :2] - centre
        dist = np.linalg.norm(d, axis=1)
        uv = np.column_stack([d @ u, d @ np.array([-u[1], u[0]])])
        excess = dist - _ellipse_radius(uv, a, b)
        radial = np.einsum("ij,ij->i", n[:, :2], d) / np.maximum(dist * nxy, 1e-12)
        # stands out from the body, or faces sideways just outside it (a side of the handle)
        sideways = tilted & (radial < SIDEWAYS_COSINE) & (excess > -0.001)
        handle = ((excess > margin) | sideways) & above
        body = wall & (radial > 0.5) & (np.abs(excess) < margin) & ~handle
        return d, dist, excess, handle, body

    for _ in range(3):  # outward-facing contacts on (or near) the circle are the body
        _, _, _, _, body = classify(centre, BODY_GATE)
        if body.sum() < 3:
            break
        centre, radius = _circle_fit(p[body, :2], scale=BODY_GATE)
        a = b = radius
    inside = np.linalg.norm(p[:, :2] - centre, axis=1) < radius + 0.5 * HANDLE_MARGIN
    # lip: the highest contact within the body radius
    height = float(p[inside, 2].max() - z0) if inside.any() else float(p[:, 2].max() - z0)
    found = False
    for _ in range(3):  # handle direction <-> ellipse along / across it
        d, dist, excess, handle, body = classify(centre, HANDLE_MARGIN)
        found = bool(handle.any())
        if found:  # weighted by how far each contact stands out: the sign follows the handle
            w = np.maximum(excess[handle], 0.0) + 0.001
            h2 = _principal_direction(d[handle], w)
        else:
            h2 = None
            if surface_points is not None:
                sp = points_array(surface_points, "surface_points")
                if len(sp):
                    ds = sp[:, :2] - centre
                    out = np.linalg.norm(ds, axis=1) - max(a, b)
                    k = int(np.argmax(out))
                    if out[k] > 2 * HANDLE_MARGIN:
                        h2 = ds[k] / np.linalg.norm(ds[k])
                        found = True
            if h2 is None:
                h2 = u
        u = np.asarray(h2, dtype=float)
        v = np.array([-u[1], u[0]])
        cos_az = (d @ u) / np.maximum(dist, 1e-12)
        near_handle = (cos_az > math.cos(math.radians(30.0))) & (p[:, 2] > z0 + 0.2 * height)
        fit = body & ~near_handle
        if fit.sum() < 5:
            break
        uv = np.column_stack([d[fit] @ u, d[fit] @ v])
        ang = np.sort(np.arctan2(uv[:, 1], uv[:, 0]))
        if np.diff(np.r_[ang, ang[0] + 2 * np.pi]).max() > math.radians(150.0):
            break
        c_uv, ea, eb = _ellipse_fit(uv, radius)
        # the ellipse must fit the body contacts no worse than the circle, and stay near it
        rms_circle = float(np.sqrt(np.mean((dist[fit] - radius) ** 2)))
        rms_ellipse = float(
            np.sqrt(
                np.mean(
                    (np.linalg.norm(uv - c_uv, axis=1) - _ellipse_radius(uv - c_uv, ea, eb)) ** 2
                )
            )
        )
        if rms_ellipse > rms_circle or max(abs(ea - radius), abs(eb - radius)) > 0.1 * radius:
            break
        a, b = ea, eb
        centre = centre + c_uv[0] * u + c_uv[1] * v
    direction = np.array([u[0], u[1], 0.0])
    return MugEstimate(
        dims=np.array([2.0 * a, 2.0 * b, height]),
        handle_direction=direction / np.linalg.norm(direction),
        body_centre=np.array([centre[0], centre[1], z0]),
        handle_found=found,
        body_contacts=np.flatnonzero(body),
        handle_contacts=np.flatnonzero(handle),
    )


def true_handle_direction(obj: Any, yaw: float) -> np.ndarray:
    """World handle direction of ``obj`` (a :class:`~tactile_envs.objects.MugObject`) at ``yaw``."""
    h = np.asarray(obj.handle_direction, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * h[0] - s * h[1], s * h[0] + c * h[1], h[2]])


def handle_angle_error_deg(estimated: Any, true: Any) -> float:
    """Angle (deg, [0, 180]) between two horizontal directions (their xy parts)."""
    a = np.asarray(estimated, dtype=float).reshape(-1)[:2]
    b = np.asarray(true, dtype=float).reshape(-1)[:2]
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if na < 1e-12 or nb < 1e-12:
        raise ValueError(f"directions need a horizontal part, got {estimated!r} and {true!r}")
    return float(np.degrees(np.arccos(np.clip(a @ b / (na * nb), -1.0, 1.0))))


TouchPolicy = Callable[[ExplorationTask], int]


@dataclass
class _Record:
    points: list[np.ndarray] = field(default_factory=list)
    normals: list[np.ndarray] = field(default_factory=list)


class MugPerception:
    """One tactile perception episode of a mug (see the module docstring).

    Parameters
    ----------
    obj:
        The mug (a :class:`~tactile_envs.objects.MugObject` or any ``ShapeObject``); only its
        mesh enters the simulator, and the region of interest is the exploration task's.
    yaw:
        Rotation (rad) of the mug about the vertical; it stands at ``position`` (default
        :data:`~tactile_envs.sim.DEFAULT_OBJECT_POSITION`, on the table).
    touch_model:
        ``"ray"`` (default) or ``"physics"`` (the WAM's fingertip, :class:`TouchExecutor`).
    touch_policy:
        ``policy(task) -> candidate index``; ``None``: the multi-fidelity sampler.
    n_ring, n_lip, n_tangent:
        Initial touches: ring, lip and tangent-line directions (module docstring).
    n_candidates:
        K, candidates per policy decision (:class:`~tactile_envs.exploration.TaskSettings`).
    scene:
        A scene (:func:`~tactile_envs.sim.build_scene` of ``obj``) to reuse; built if None.
    config:
        GPIS settings (default :data:`DEFAULT_PERCEPTION_CONFIG`).
    """

    def __init__(
        self,
        obj: Any,
        yaw: float = 0.0,
        *,
        touch_model: str = "ray",
        touch_policy: TouchPolicy | None = None,
        n_ring: int = 6,
        n_lip: int = 3,
        n_tangent: int = 6,
        n_candidates: int = 48,
        position: Any = None,
        scene: Any = None,
        config: EstimatorConfig | None = None,
    ) -> None:
        self.touch_model = check_choice(touch_model, "touch_model", TOUCH_MODES)
        if touch_policy is not None and not callable(touch_policy):
            raise TypeError(
                "touch_policy must be None or a callable policy(task) -> candidate index (any "
                f"policies.Policy), got {type(touch_policy).__name__}"
            )
        self.touch_policy = touch_policy
        self.n_ring = positive_int(n_ring, "n_ring", minimum=3)
        self.n_lip = positive_int(n_lip, "n_lip")
        self.n_tangent = positive_int(n_tangent, "n_tangent", minimum=3)
        self.yaw = finite_float(yaw, "yaw")
        pos = np.asarray(DEFAULT_OBJECT_POSITION if position is None else position, dtype=float)
        self.pose = yaw_pose(self.yaw, pos)
        self.table_height = float(pos[2])
        self.obj = obj
        self.scene = build_scene(obj) if scene is None else scene
        self.scene.set_object_pose(self.pose)
        self.executor = TouchExecutor(self.scene, mode=self.touch_model)
        cfg = DEFAULT_PERCEPTION_CONFIG if config is None else config
        settings = TaskSettings(n_candidates=positive_int(n_candidates, "n_candidates", minimum=2))
        self.task = ExplorationTask(obj, self.pose, cfg, settings)
        self._record = _Record()
        self.n_initial = 0
        self.handle_lines = 0  # tangent lines tried
        self._estimate: MugEstimate | None = None

    # ------------------------------------------------------------------ touches
    @property
    def n_touches(self) -> int:
        """Every touch made so far (initial and policy touches)."""
        return self.n_initial + self.task.touches_taken

    def _touch(self, line: ApproachLine, *, count: bool) -> Any:
        res = self.executor.touch(
            line.target, line.direction, standoff=line.standoff, max_travel=line.length
        )
        self.task.apply(line, res, count=count)
        if not count:
            self.n_initial += 1
        # In physics mode a knuckle or the palm may touch first: its contact point is on the mug
        # but its contact frame is a poor normal, so it is recorded without one (it still counts
        # for the lip and the handle, not for the body fit).
        if res.status == "contact":
            self._record.points.append(np.asarray(res.point, dtype=float))
            normal = np.zeros(3) if res.normal is None else np.asarray(res.normal, dtype=float)
            if res.pad not in FINGERTIP_PADS:
                normal = np.zeros(3)
            if float(normal @ line.direction) > 0:
                normal = -normal
            self._record.normals.append(normal)
        self._estimate = None
        return res

    def initial_touches(self) -> None:
        """The handle-seeking initial touches (ring, lip, tangent lines); see the module doc."""
        if self.n_initial:
            raise RuntimeError("the initial touches were made already")
        region = self.task.region
        z_ring = self.table_height + RING_HEIGHT
        c = region.centre
        ring = []
        for k in range(self.n_ring):
            th = 2.0 * math.pi * k / self.n_ring
            u = -np.array([math.cos(th), math.sin(th), 0.0])
            res = self._touch(self.task.line(np.array([c[0], c[1], z_ring]), u), count=False)
            if res.status == "contact" and res.pad in FINGERTIP_PADS:
                ring.append(res.point[:2])
        if len(ring) < 3:
            return  # no body found by the ring: nothing more to aim at
        centre, radius = _circle_fit(np.array(ring))
        widest = float(np.max(np.linalg.norm(np.array(ring) - centre, axis=1)))
        top = region.hi[2]
        for k in range(self.n_lip):
            th = 2.0 * math.pi * (k + 0.5) / self.n_lip
            r = max(radius - LIP_INSET, 0.5 * radius)
            target = np.array([centre[0] + r * math.cos(th), centre[1] + r * math.sin(th), top])
            self._touch(self.task.line(target, np.array([0.0, 0.0, -1.0])), count=False)
        pts = np.array(self._record.points)
        near = np.linalg.norm(pts[:, :2] - centre, axis=1) < radius + 0.5 * HANDLE_MARGIN
        height = float(pts[near if near.any() else slice(None), 2].max() - self.table_height)
        rho = widest + TANGENT_CLEARANCE
        for frac in TANGENT_HEIGHTS:
            z = self.table_height + frac * height
            for k in range(self.n_tangent):
                th = 2.0 * math.pi * (k + 0.5 * TANGENT_HEIGHTS.index(frac)) / self.n_tangent
                e = np.array([math.cos(th), math.sin(th), 0.0])
                t = np.array([-e[1], e[0], 0.0])
                target = np.array([centre[0], centre[1], z]) + rho * e
                self.handle_lines += 1
                res = self._touch(self.task.line(target, t), count=False)
                if res.status == "contact":
                    self._touch(self.task.line(target, -t), count=False)
                    return

    def touch(self) -> str:
        """One policy touch (the candidate ``touch_policy`` picks); returns its outcome."""
        policy = multi_fidelity_touch if self.touch_policy is None else self.touch_policy
        k = policy(self.task)
        cand = self.task.candidates
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k < len(cand):
            raise ValueError(
                f"touch_policy must return a candidate index in [0, {len(cand)}), got {k!r}"
            )
        return self.touch_candidate(int(k))

    def touch_candidate(self, k: int) -> str:
        """Touch candidate ``k`` of the task's current candidate set; returns the outcome."""
        line = self.task.line_for_candidate(int(k))
        self._touch(line, count=True)
        return str(self.task.last_outcome)

    def run(self, budget: int) -> MugEstimate:
        """Initial touches (if not made yet), then ``budget`` policy touches; the estimate."""
        budget = positive_int(budget, "touch_budget", minimum=0)
        if self.n_initial == 0:
            self.initial_touches()
        for _ in range(budget):
            self.touch()
        return self.estimate()

    # ------------------------------------------------------------------ estimate
    @property
    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Contact points and measured normals so far, (n, 3) each (world)."""
        pts = np.array(self._record.points).reshape(-1, 3)
        return pts, np.array(self._record.normals).reshape(-1, 3)

    def estimate(self) -> MugEstimate:
        """The current :class:`MugEstimate` (cached until the next touch)."""
        if self._estimate is None:
            pts, normals = self.contacts
            self._estimate = estimate_mug(
                pts, normals, self.table_height, self.task.estimator.surface_points
            )
        return self._estimate

    def errors(self) -> dict[str, Any]:
        """Estimate vs ground truth (scoring only): dims error (mm, (3,)), handle angle (deg)."""
        est = self.estimate()
        true_dims = np.asarray(self.obj.dims, dtype=float)
        true_h = true_handle_direction(self.obj, self.yaw)
        return {
            "estimated_dims": est.dims.copy(),
            "true_dims": true_dims,
            "dims_error_mm": 1000.0 * (est.dims - true_dims),
            "handle_angle_error_deg": handle_angle_error_deg(est.handle_direction, true_h),
            "n_touches": int(self.n_touches),
        }

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.update(scene=None, executor=None)  # MuJoCo objects are rebuilt on unpickling
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.scene = build_scene(self.obj)
        self.scene.set_object_pose(self.pose)
        self.executor = TouchExecutor(self.scene, mode=self.touch_model)


def check_perception(perception: Any, touch_budget: Any, touch_policy: Any) -> str:
    """Check a grasp env's perception arguments (ValueError/TypeError naming the bad one)."""
    mode = check_choice(perception, "perception", PERCEPTION_MODES)
    positive_int(touch_budget, "touch_budget", minimum=0)
    if touch_policy is not None and not callable(touch_policy):
        raise TypeError(
            "touch_policy must be None (the thesis sampler) or a callable policy(task) -> "
            f"candidate index (any policies.Policy), got {type(touch_policy).__name__}"
        )
    return mode


def perceive_mug(
    obj: Any,
    yaw: float,
    touch_budget: int = 20,
    touch_policy: TouchPolicy | None = None,
    *,
    touch_model: str = "ray",
    scene: Any = None,
) -> MugPerception:
    """Explore ``obj`` at ``yaw`` by touch: the initial touches, then ``touch_budget`` touches of
    ``touch_policy``; the episode (``.estimate()``, ``.errors()``) is returned."""
    per = MugPerception(obj, yaw, touch_model=touch_model, touch_policy=touch_policy, scene=scene)
    per.run(touch_budget)
    return per
