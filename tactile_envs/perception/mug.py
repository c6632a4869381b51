"""Tactile perception of a mug standing on the table: main-body dims and handle direction by touch.

The grasp planner of thesis Chapter 4 is given the mug's main-body dimensions psi^O = (L, W, H)
and the handle direction (the approach direction psi^D follows from it,
:func:`~tactile_envs.grasp_records.preferred_approach`). This module measures both by touch with
the exploration machinery of Chapter 3 (:class:`~tactile_envs.exploration.ExplorationTask`, its
GPIS and contact/miss rule, ray touches or physics touches of the WAM's fingertip), reading
nothing of the ground truth: the region of interest is a fixed workspace box on the table around
where mugs are presented (:data:`MUG_WORKSPACE`), not the mug's own box, and the table height is
the robot's.

Why not the GPIS level set alone: with 20-60 touches (thesis sampler or random) the zero level set
of the posterior mean is a smooth blob with neither the handle (a ~1 cm thick loop) nor the
cavity, so the estimate uses what the touches themselves show. An episode has two parts:

1. **Handle-seeking initial touches** (:meth:`MugPerception.initial_touches`, not counted in the
   touch budget, like the thesis's initial touches). A mug's body need not be a circular
   cylinder (an ellipse, a rounded square, a cone frustum wider at the top or the foot, a
   barrel), nor its handle a C at one height, so the touches first measure the body and then
   look for the handle outside it:

   * a *ring* of ``n_ring`` horizontal touches towards the workspace's centre, 12 mm above the
     table: the body axis (the circle most ring contacts agree with); if it touches the body
     fewer than three times (the lines passed a body standing off the centre), a second ring
     30 mm above the table aimed at what the first touched;
   * the *lip* by bisection: :data:`LIP_BISECTIONS` horizontal touches towards the axis, each
     halving the height interval between a contact (below the lip) and a miss (above it; a
     handle ends below the lip);
   * *profile rings* of ``n_ring`` touches at mid height and 4 mm below the bisected lip (above
     any handle), their directions offset from the first ring's: with the first ring, sections
     at three heights for the body model (below);
   * ``n_lip`` touches from above, 2 mm inside the fitted wall at the lip: the height ``H``;
   * *tangent lines*: horizontal lines that pass the fitted body's section 2 mm outside it, in
     ``n_tangent`` directions at each of the heights :data:`TANGENT_HEIGHTS` (a handle's centre
     lies at 0.4-0.65 H and its arms up to a quarter of H above and below it; a line through a
     large gap between handle and body at one height meets the handle's arm at another). A
     contact standing out of the body is the handle; the line is repeated reversed (the other
     face of the handle), then the *mirror pair*: the same two lines reflected about the first
     pair's azimuth, whose chord through the handle's section is offset from the handle's
     mid-plane by the opposite amount. Lines stop after the first handle hit.
2. **Policy touches** (:meth:`MugPerception.touch`): ``touch_policy(task) -> candidate index``
   over the task's K candidates; the default is the thesis's multi-fidelity sampler
   (:func:`~tactile_envs.exploration.multi_fidelity_touch`, Eq. 3.21-3.23); any
   :class:`policies.Policy` is callable this way too.

The estimate (:func:`estimate_mug`, from the contacts, their normals and the GPIS surface):

* *body* (:class:`BodyModel`): a vertical cylinder whose cross-section is a superellipse
  ``|x'/a s|^n + |y'/b s|^n = 1`` (n = 2: an ellipse; n near 4: a rounded square) scaled with
  the height by ``s = 1 + k1 zeta + k2 zeta^2`` (a taper, a barrel; zeta the height from -1/2 at
  the table to 1/2 at the lip). Contacts whose normal is horizontal and faces away from the body
  (the cavity's inner wall faces towards it) start it: the circle most of them agree with, then
  robust fits (soft-L1, 1 mm) of the circle, the ellipse and the superellipse with a gate
  closing from 5 to 3 mm; the superellipse is kept only where it fits clearly better (residual
  below 70% of the ellipse's), the ellipse only where it stays within 12% of the circle.
  Contacts more than 3 mm outside the model, or just outside it with a normal more than ~25 deg
  from the model's normal (a side of the handle, its blend into the wall), are *handle*
  contacts. The handle direction and the body refit with its axes along and across it (the
  contacts within 30 deg of the handle's azimuth above 0.15 H left out) are then refined in
  turn: ``L = 2 a s_max`` along the handle, ``W = 2 b s_max`` across, ``s_max`` the widest
  section's scale between table and lip (``MugObject.dims``: the widest section's size; the side
  lengths of a rounded square).
* ``H``: the highest contact (the lip: a handle ends below it), minus the table height.
* *handle direction*: the azimuth window of +-35 deg holding the most handle contacts (weighted
  by how far they stand out), so that a stray contact elsewhere cannot turn it round; the
  principal horizontal direction (through the body axis) of the contacts in it, signed towards
  them: for the tangent and mirror pairs, the handle's mid-plane. Without handle contacts, the
  direction to the estimated-surface point (GPIS zero level set) furthest outside the body, else
  the world +x with ``handle_found=False``.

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
    transform_points,
    yaw_pose,
)
from tactile_envs.sim.model_gen import FINGERTIP_RADIUS
from tactile_envs.sim.scene import DEFAULT_OBJECT_POSITION, build_scene
from tactile_envs.sim.touch import TOUCH_MODES, RayTouch, TouchExecutor
from tactile_envs.validation import (
    check_choice,
    finite_float,
    points_array,
    positive_float,
    positive_int,
)

__all__ = [
    "DEFAULT_PERCEPTION_CONFIG",
    "PERCEPTION_MODES",
    "BodyModel",
    "MugEstimate",
    "MugPerception",
    "check_perception",
    "estimate_mug",
    "fingertip_radius_for",
    "handle_angle_error_deg",
    "perceive_mug",
    "true_handle_direction",
]

#: Where a grasp env's object dims and handle direction come from: the ground truth or touch.
PERCEPTION_MODES: tuple[str, ...] = ("truth", "tactile")

#: GPIS settings of a perception episode: a 24^3 grid (the estimate does not read the grid; the
#: candidates do).
DEFAULT_PERCEPTION_CONFIG = EstimatorConfig(resolution=24)
#: The workspace box (m) the robot searches for the mug: ``(half width, height)`` about where
#: mugs are presented, from the table up. It holds a mug of the families' or the thesis's sizes
#: (body up to 11 cm across and 16 cm tall, the handle up to 5 cm out) at any yaw, its body axis
#: up to 5.5 cm from the presentation point (``TaskGrasp-v0`` turns a mug about its mesh origin).
MUG_WORKSPACE = (0.17, 0.20)

#: Height (m) of the first ring above the table: above a rounded foot, below most handles (a
#: ring contact on a low handle is outvoted by the others).
RING_HEIGHT = 0.012
#: Height (m) above the table of the second ring, tried only when the first found fewer than three
#: body contacts (a body standing off the workspace centre, or narrow at its foot).
SECOND_RING_HEIGHT = 0.03
#: Clearance (m) of the tangent lines outside the widest ring contact.
TANGENT_CLEARANCE = 0.002
#: Heights of the tangent lines, as fractions of the measured lip height, in the order tried
#: (a handle's centre lies at 0.4-0.65 H, its arms up to a quarter of H above and below).
TANGENT_HEIGHTS = (0.55, 0.35, 0.7, 0.45, 0.25, 0.8)
#: Heights of the profile rings (fractions of the bisected lip height; above 1: 4 mm below it).
PROFILE_HEIGHTS = (0.5, 2.0)
#: Bisection steps of the lip search.
LIP_BISECTIONS = 6
#: A contact this far (m) outside the fitted body is a handle contact.
HANDLE_MARGIN = 0.003
#: Gate (m) of the first, circular body fit: within it of the circle a contact is the body.
BODY_GATE = 0.005
#: The body radii (m) a circle through three contacts may have. No mug the BarrettHand can hold
#: is wider than 0.3 m (its fully spread fingers) or narrower than 3 cm. Contacts on one flat
#: side of a rounded-square body are nearly collinear, and contacts on a handle that points at
#: the workspace centre nearly coincide; their circumcircles, metres or millimetres wide, would
#: otherwise win the vote, and a robust fit started there runs away.
MIN_BODY_RADIUS, MAX_BODY_RADIUS = 0.015, 0.15
#: A contact normal within 60 deg of horizontal whose horizontal part is further than this
#: (cosine) from the radial direction, just outside the body, faces sideways: a side of the
#: handle or its blend into the wall (the body's own normals are within ~5 deg of radial for
#: L/W up to 1.1).
SIDEWAYS_COSINE = 0.9
#: A tangent line's contact counts as the handle only if its normal faces the line within 60 deg
#: (cosine): a handle's side faces the line, while a body bulging past the first fit (a barrel
#: profile) is grazed with its normal across the line.
HANDLE_FACING = 0.5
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
    from ``start`` (default: the centroid and the median distance to it). A fit from ``start``
    whose radius leaves [:data:`MIN_BODY_RADIUS`, :data:`MAX_BODY_RADIUS`] returns ``start``."""
    if start is None:
        c0 = xy.mean(axis=0)
        r0 = float(np.median(np.linalg.norm(xy - c0, axis=1)))
    else:
        c0, r0 = np.asarray(start[0], dtype=float), float(start[1])

    def res(p: np.ndarray) -> np.ndarray:
        return np.linalg.norm(xy - p[:2], axis=1) - p[2]

    sol = least_squares(res, np.r_[c0, r0], loss="soft_l1", f_scale=scale)
    radius = float(abs(sol.x[2]))
    if start is not None and not MIN_BODY_RADIUS <= radius <= MAX_BODY_RADIUS:
        return c0, r0  # the fit left the radii a mug can have: keep the start
    return sol.x[:2], radius


def _consensus_circle(xy: np.ndarray, nxy: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """The circumcircle of three of the contacts ``xy`` (at most the first 16), at most
    :data:`MAX_BODY_RADIUS` wide, that the most contacts lie on (within :data:`BODY_GATE`, normal
    within ~25 deg of radial), and which contacts do: a handle contact with a horizontal normal
    cannot drag the first body fit."""
    m = min(len(xy), 16)
    idx = np.array([(i, j, k) for i in range(m) for j in range(i + 1, m) for k in range(j + 1, m)])
    p1, p2, p3 = xy[idx[:, 0]], xy[idx[:, 1]], xy[idx[:, 2]]
    d = 2.0 * (
        p1[:, 0] * (p2[:, 1] - p3[:, 1])
        + p2[:, 0] * (p3[:, 1] - p1[:, 1])
        + p3[:, 0] * (p1[:, 1] - p2[:, 1])
    )
    ok = np.abs(d) > 1e-12
    p1, p2, p3, d = p1[ok], p2[ok], p3[ok], d[ok]
    s1, s2, s3 = (p1**2).sum(1), (p2**2).sum(1), (p3**2).sum(1)
    cx = (s1 * (p2[:, 1] - p3[:, 1]) + s2 * (p3[:, 1] - p1[:, 1]) + s3 * (p1[:, 1] - p2[:, 1])) / d
    cy = (s1 * (p3[:, 0] - p2[:, 0]) + s2 * (p1[:, 0] - p3[:, 0]) + s3 * (p2[:, 0] - p1[:, 0])) / d
    centres = np.column_stack([cx, cy])
    radii = np.linalg.norm(p1 - centres, axis=1)
    keep = (radii >= MIN_BODY_RADIUS) & (radii <= MAX_BODY_RADIUS)
    if not keep.any():
        c = xy.mean(axis=0)
        return c, float(np.median(np.linalg.norm(xy - c, axis=1))), np.ones(len(xy), bool)
    centres, radii, p1 = centres[keep], radii[keep], p1[keep]
    off = xy[None, :, :] - centres[:, None, :]  # (candidates, contacts, 2)
    dist = np.linalg.norm(off, axis=2)
    cos = np.einsum("cij,ij->ci", off, nxy) / np.maximum(
        dist * np.linalg.norm(nxy, axis=1)[None, :], 1e-12
    )
    on = (np.abs(dist - radii[:, None]) < BODY_GATE) & (cos > SIDEWAYS_COSINE)
    votes = on.sum(axis=1) - 1e-3 * np.abs(dist - radii[:, None]).mean(axis=1) / BODY_GATE
    best = int(np.argmax(votes))
    return centres[best], float(radii[best]), on[best]


def _profile_scale(zeta: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """Scale of the body's cross-section at normalised height ``zeta`` in [-0.5, 0.5] (table to
    lip) relative to mid height: ``1 + k1 zeta + k2 zeta^2`` (a cylinder 1, a tapered body
    linear, a barrel a parabola)."""
    return 1.0 + k1 * zeta + k2 * zeta**2


@dataclass(frozen=True)
class BodyModel:
    """The main body as touch sees it: a vertical superellipse cylinder whose cross-section scales
    with height (the body's generator: ``|x'/a s|^n + |y'/b s|^n = 1`` in axes ``x'`` along
    ``axis``, ``s`` = :func:`_profile_scale` of the height); world metres."""

    centre: np.ndarray  # (2,) body axis
    angle: float  # azimuth of the semi-axis a
    a: float
    b: float
    exponent: float
    k1: float
    k2: float
    z0: float  # table height
    height: float

    def _local(self, xy: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, ...]:
        c, s_ = math.cos(self.angle), math.sin(self.angle)
        d = np.asarray(xy, dtype=float) - self.centre
        zeta = np.clip((np.asarray(z, dtype=float) - self.z0) / self.height, 0.0, 1.0) - 0.5
        sc = np.maximum(_profile_scale(zeta, self.k1, self.k2), 0.2)
        return d @ np.array([c, s_]), d @ np.array([-s_, c]), sc

    def excess(self, xy: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Approximate horizontal distance (m) of points outside the body surface (negative
        inside)."""
        x, y, sc = self._local(xy, z)
        n = self.exponent
        g = (np.abs(x / (self.a * sc)) ** n + np.abs(y / (self.b * sc)) ** n) ** (1.0 / n)
        return (g - 1.0) * np.minimum(self.a, self.b) * sc

    def normal_cosine(self, xy: np.ndarray, z: np.ndarray, nxy: np.ndarray) -> np.ndarray:
        """Cosine between the horizontal part of measured normals and the body's outward
        horizontal normal at the same azimuth and height."""
        x, y, sc = self._local(xy, z)
        n = self.exponent
        gx = np.sign(x) * np.abs(x / (self.a * sc)) ** (n - 1) / self.a
        gy = np.sign(y) * np.abs(y / (self.b * sc)) ** (n - 1) / self.b
        c, s_ = math.cos(self.angle), math.sin(self.angle)
        g = np.column_stack([gx * c - gy * s_, gx * s_ + gy * c])
        den = np.linalg.norm(g, axis=1) * np.linalg.norm(nxy, axis=1)
        return np.einsum("ij,ij->i", g, nxy) / np.maximum(den, 1e-12)

    def section(self, z: float, m: int = 180) -> np.ndarray:
        """``m`` world xy points of the cross-section at height ``z``."""
        zeta = float(np.clip((z - self.z0) / self.height, 0.0, 1.0)) - 0.5
        sc = max(float(_profile_scale(np.array(zeta), self.k1, self.k2)), 0.2)
        t = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
        ct, st = np.cos(t), np.sin(t)
        e = 2.0 / self.exponent
        x = self.a * sc * np.sign(ct) * np.abs(ct) ** e
        y = self.b * sc * np.sign(st) * np.abs(st) ** e
        c, s_ = math.cos(self.angle), math.sin(self.angle)
        return self.centre + np.column_stack([x * c - y * s_, x * s_ + y * c])

    def widest_scale(self) -> float:
        """The largest cross-section scale between the table and the lip."""
        zeta = np.linspace(-0.5, 0.5, 101)
        return float(np.max(_profile_scale(zeta, self.k1, self.k2)))


def _fit_body(
    p: np.ndarray,
    z0: float,
    height: float,
    start: BodyModel,
    *,
    fixed_angle: bool = False,
    superellipse: bool = True,
) -> tuple[BodyModel, float]:
    """Robust (soft-L1, 1 mm) fit of a :class:`BodyModel` to body contacts ``p`` (n, 3) from
    ``start``; the angle held at ``start.angle`` if ``fixed_angle``; the exponent held at 2 (an
    ellipse) unless ``superellipse``. Returns the model and its RMS residual (m)."""
    z = p[:, 2]
    zeta = np.clip((z - z0) / height, 0.0, 1.0) - 0.5
    # a profile needs contacts spread in height: otherwise a cylinder
    spread = float(np.ptp(zeta)) if len(zeta) else 0.0
    use_k1 = spread > 0.3
    use_k2 = spread > 0.5 and len(p) >= 10

    def unpack(q: np.ndarray) -> tuple[float, ...]:
        cx, cy, a, b, th, n, k1, k2 = start_vec.copy()
        it = iter(q)
        cx, cy, a, b = next(it), next(it), next(it), next(it)
        if not fixed_angle:
            th = next(it)
        if superellipse:
            n = next(it)
        if use_k1:
            k1 = next(it)
        if use_k2:
            k2 = next(it)
        return cx, cy, a, b, th, n, k1, k2

    def res(q: np.ndarray) -> np.ndarray:
        cx, cy, a, b, th, n, k1, k2 = unpack(q)
        c, s_ = math.cos(th), math.sin(th)
        d = p[:, :2] - np.array([cx, cy])
        x, y = d @ np.array([c, s_]), d @ np.array([-s_, c])
        sc = np.maximum(_profile_scale(zeta, k1, k2), 0.2)
        g = (np.abs(x / (a * sc)) ** n + np.abs(y / (b * sc)) ** n + 1e-18) ** (1.0 / n)
        return (g - 1.0) * min(a, b) * sc

    start_vec = np.array(
        [*start.centre, start.a, start.b, start.angle, start.exponent, start.k1, start.k2]
    )
    x0 = [start.centre[0], start.centre[1], start.a, start.b]
    lo = [-np.inf, -np.inf, 0.005, 0.005]
    hi = [np.inf, np.inf, 0.2, 0.2]
    if not fixed_angle:
        x0.append(start.angle)
        lo.append(start.angle - math.pi)
        hi.append(start.angle + math.pi)
    if superellipse:
        x0.append(min(max(start.exponent, 2.0), 6.0))
        lo.append(2.0)
        hi.append(6.0)
    if use_k1:
        x0.append(start.k1 if start.k1 != 0.0 else 1e-6)
        lo.append(-1.0)
        hi.append(1.0)
    if use_k2:
        x0.append(start.k2 if start.k2 != 0.0 else -1e-6)
        lo.append(-2.0)
        hi.append(2.0)
    x0 = np.clip(np.array(x0), np.array(lo) + 1e-9, np.array(hi) - 1e-9)
    sol = least_squares(res, x0, bounds=(lo, hi), loss="soft_l1", f_scale=0.001)
    cx, cy, a, b, th, n, k1, k2 = unpack(sol.x)
    model = BodyModel(np.array([cx, cy]), float(th), float(a), float(b), float(n), float(k1),
                      float(k2), z0, height)  # fmt: skip
    return model, float(np.sqrt(np.mean(res(sol.x) ** 2)))


def _best_body(
    p: np.ndarray, z0: float, height: float, centre: np.ndarray, radius: float
) -> BodyModel:
    """The body model of contacts ``p`` from a circle (``centre``, ``radius``): an elliptic and a
    superellipse fit from a few axis angles; the superellipse only where it fits clearly better
    (a rounded-square body), the ellipse only where it stays near the circle's size."""
    circle = BodyModel(centre, 0.0, radius, radius, 2.0, 0.0, 0.0, z0, height)
    best, best_rms = _fit_body(p, z0, height, circle, fixed_angle=True, superellipse=False)
    base = best
    for th in (0.0, math.pi / 4):
        for sup in (False, True):
            if len(p) < 8 and sup:
                continue
            start = BodyModel(centre, th, radius, radius * 0.98, 3.0 if sup else 2.0, 0.0, 0.0,
                              z0, height)  # fmt: skip
            m, rms = _fit_body(p, z0, height, start, superellipse=sup)
            if sup and m.exponent > 2.3 and rms > 0.7 * best_rms:
                continue  # a square needs to earn its extra parameter
            if not sup and max(abs(m.a - base.a), abs(m.b - base.b)) > 0.12 * base.a:
                continue
            if rms < best_rms:
                best, best_rms = m, rms
    return best


#: Half-width (deg) of the azimuth cluster of handle contacts.
HANDLE_CLUSTER_DEG = 35.0


def _handle_cluster(d: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The handle direction from the offsets ``d`` (n, 2) of contacts standing out of the body
    (from its axis) and how far they do: the azimuth window of +-:data:`HANDLE_CLUSTER_DEG` that
    holds the most weight, its members' principal direction. Returns (unit direction, member
    mask)."""
    az = np.arctan2(d[:, 1], d[:, 0])
    diff = np.abs(np.angle(np.exp(1j * (az[:, None] - az[None, :]))))
    within = diff < math.radians(HANDLE_CLUSTER_DEG)
    score = within.astype(float) @ weights
    k = int(np.argmax(score))
    members = within[k]
    dm = d[members]
    # the principal direction through the axis of the members (the tangent pair's mid-plane)
    w, v = np.linalg.eigh(dm.T @ dm)
    e = v[:, int(np.argmax(w))]
    if float(e @ dm.sum(axis=0)) < 0:
        e = -e
    return e / np.linalg.norm(e), members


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
    est, _ = _estimate(points, normals, table_height, surface_points)
    return est


def _estimate(
    points: Any, normals: Any, table_height: float, surface_points: Any = None
) -> tuple[MugEstimate, BodyModel]:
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
    # the lip: the highest contact (a handle ends below the lip)
    height = max(float(p[:, 2].max() - z0), 0.01)
    # a circle first, started from the circumcircle of side contacts that most contacts agree
    # with: a handle contact cannot drag it
    centre, radius, agree = _consensus_circle(p[wall, :2], n[wall, :2])
    if agree.sum() >= 3:
        centre, radius = _circle_fit(p[wall][agree, :2], scale=BODY_GATE, start=(centre, radius))
    fit_zone = wall & (p[:, 2] > z0 + 0.006) & (p[:, 2] < z0 + height - 0.003)
    if fit_zone.sum() < 3:
        fit_zone = wall
    model = BodyModel(centre, 0.0, radius, radius, 2.0, 0.0, 0.0, z0, height)

    def classify(model: BodyModel, gate: float) -> tuple[np.ndarray, ...]:
        excess = model.excess(p[:, :2], p[:, 2])
        cos = model.normal_cosine(p[:, :2], p[:, 2], n[:, :2])
        sideways = tilted & (cos < SIDEWAYS_COSINE) & (excess > -0.001)
        handle = ((excess > HANDLE_MARGIN) | sideways) & above
        body = fit_zone & (cos > 0.5) & (np.abs(excess) < gate) & ~handle
        return excess, handle, body

    gates = (BODY_GATE, BODY_GATE, 0.5 * BODY_GATE + 0.5 * HANDLE_MARGIN, HANDLE_MARGIN)
    for gate in gates:  # outward-facing contacts near the body are the body
        _, _, body = classify(model, gate)
        if body.sum() < 4:
            break
        model = _best_body(p[body], z0, height, model.centre, 0.5 * (model.a + model.b))
    found = False
    u = np.array([math.cos(model.angle), math.sin(model.angle)])
    for _ in range(2):  # handle direction <-> body axes along / across it
        excess, handle, body = classify(model, HANDLE_MARGIN)
        d = p[:, :2] - model.centre
        found = bool(handle.any())
        h2 = None
        if found:
            w = np.maximum(excess[handle], 0.0) + 0.001
            h2, _ = _handle_cluster(d[handle], w)
        elif surface_points is not None:
            sp = points_array(surface_points, "surface_points")
            if len(sp):
                out = model.excess(sp[:, :2], sp[:, 2])
                k = int(np.argmax(out))
                if out[k] > 2 * HANDLE_MARGIN:
                    ds = sp[k, :2] - model.centre
                    h2 = ds / np.linalg.norm(ds)
                    found = True
        if h2 is None:
            break
        u = np.asarray(h2, dtype=float)
        dist = np.linalg.norm(d, axis=1)
        cos_az = (d @ u) / np.maximum(dist, 1e-12)
        near_handle = (cos_az > math.cos(math.radians(30.0))) & (p[:, 2] > z0 + 0.15 * height)
        fit = body & ~near_handle
        if fit.sum() < 4:
            break
        # the body's axes along and across the handle (L along it)
        ang = math.atan2(u[1], u[0])
        a_, b_ = model.a, model.b
        if abs(math.cos(model.angle - ang)) < math.sqrt(0.5):
            a_, b_ = b_, a_
        start = BodyModel(model.centre, ang, a_, b_, model.exponent, model.k1, model.k2, z0,
                          height)  # fmt: skip
        m2, _ = _fit_body(
            p[fit], z0, height, start, fixed_angle=True, superellipse=model.exponent > 2.3
        )
        if max(abs(m2.a - model.a), abs(m2.b - model.b), abs(m2.a - model.b)) < 0.3 * model.a:
            model = m2
        else:
            model = start
    if not found:
        u = np.array([1.0, 0.0])
    excess, handle, body = classify(model, HANDLE_MARGIN)
    # dims along / across the handle direction
    ang = math.atan2(u[1], u[0])
    ax, bx = model.a, model.b
    if abs(math.cos(model.angle - ang)) < math.sqrt(0.5):
        ax, bx = bx, ax
    sc = model.widest_scale()
    direction = np.array([u[0], u[1], 0.0])
    est = MugEstimate(
        dims=np.array([2.0 * ax * sc, 2.0 * bx * sc, height]),
        handle_direction=direction / np.linalg.norm(direction),
        body_centre=np.array([model.centre[0], model.centre[1], z0]),
        handle_found=found,
        body_contacts=np.flatnonzero(body),
        handle_contacts=np.flatnonzero(handle),
    )
    return est, model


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
        mesh enters the simulator; the region of interest is :data:`MUG_WORKSPACE` about
        ``position``.
    yaw:
        Rotation (rad) of the mug about the vertical; it stands at ``position`` (default
        :data:`~tactile_envs.sim.DEFAULT_OBJECT_POSITION`, on the table).
    touch_model:
        ``"ray"`` (default) or ``"physics"`` (the WAM's fingertip, :class:`TouchExecutor`).
    fingertip_radius:
        Ray touches: the radius (m) of the fingertip swept along each line
        (:class:`~tactile_envs.sim.touch.RayTouch`'s ``tip_radius``). None, the default: the
        BarrettHand's, :data:`~tactile_envs.sim.model_gen.FINGERTIP_RADIUS` (9 mm). 0 is a
        zero-radius line, the idealised touch of earlier releases: a line that passes a surface
        closer than the fingertip's radius does not touch it. The handle-seeking tangent lines
        pass the fitted body by the radius more. Physics touches touch with the fingertip's own
        geometry (None or 0 only).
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
    workspace_centre:
        World (x, y) of the centre of the workspace box searched (:data:`MUG_WORKSPACE`): where
        mugs are presented, known to the robot. None: ``position``'s.
    """

    def __init__(
        self,
        obj: Any,
        yaw: float = 0.0,
        *,
        touch_model: str = "ray",
        touch_policy: TouchPolicy | None = None,
        fingertip_radius: float | None = None,
        n_ring: int = 6,
        n_lip: int = 3,
        n_tangent: int = 6,
        n_candidates: int = 48,
        position: Any = None,
        scene: Any = None,
        config: EstimatorConfig | None = None,
        workspace_centre: Any = None,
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
        self.fingertip_radius = fingertip_radius_for(self.touch_model, fingertip_radius)
        self.executor = self._executor()
        cfg = DEFAULT_PERCEPTION_CONFIG if config is None else config
        half, height = MUG_WORKSPACE
        c = pos[:2] if workspace_centre is None else np.asarray(workspace_centre, float).reshape(2)
        settings = TaskSettings(
            n_candidates=positive_int(n_candidates, "n_candidates", minimum=2),
            region=(
                (c[0] - half, c[1] - half, self.table_height),
                (c[0] + half, c[1] + half, self.table_height + height),
            ),
        )
        self.task = ExplorationTask(obj, self.pose, cfg, settings)
        self._record = _Record()
        self.n_initial = 0
        self.handle_lines = 0  # tangent lines tried
        self._estimate: MugEstimate | None = None

    def _executor(self) -> Any:
        """The touch executor: the scene's (ray or physics) or, with a fingertip radius, a swept
        sphere on the object's mesh at the episode's pose."""
        if self.fingertip_radius == 0.0:
            return TouchExecutor(self.scene, mode=self.touch_model)
        return RayTouch(self.obj.ray_caster, self.pose, tip_radius=self.fingertip_radius)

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

    def _ring(self, centre: np.ndarray, z: float, phase: float) -> list[np.ndarray]:
        """``n_ring`` horizontal touches towards the axis through ``centre`` at height ``z``,
        directions offset by ``phase`` of a step; the fingertip contacts' xy."""
        out = []
        for k in range(self.n_ring):
            th = 2.0 * math.pi * (k + phase) / self.n_ring
            u = -np.array([math.cos(th), math.sin(th), 0.0])
            res = self._touch(self.task.line(np.array([centre[0], centre[1], z]), u), count=False)
            if res.status == "contact" and res.pad in FINGERTIP_PADS:
                out.append(np.asarray(res.point[:2], dtype=float))
        return out

    def initial_touches(self) -> None:
        """The handle-seeking initial touches (ring, lip, profile rings, tangent lines); see the
        module doc."""
        if self.n_initial:
            raise RuntimeError("the initial touches were made already")
        region = self.task.region
        z0 = self.table_height
        ring = self._ring(region.centre, z0 + RING_HEIGHT, 0.0)
        if len(ring) < 3:
            # the lines towards the workspace centre passed the body: aim a second ring, higher
            # and half a step turned, at what the first touched
            aim = np.mean(ring, axis=0) if ring else np.asarray(region.centre[:2], dtype=float)
            ring += self._ring(np.array([aim[0], aim[1], 0.0]), z0 + SECOND_RING_HEIGHT, 0.5)
        if len(ring) < 3:
            return  # no body found by the rings: nothing more to aim at
        xy = np.array(ring)
        centre, radius, agree = _consensus_circle(xy, np.zeros_like(xy) + (xy - xy.mean(0)))
        if agree.sum() >= 3:
            centre, radius = _circle_fit(xy[agree], start=(centre, radius))
        # the lip height by bisection: a horizontal line towards the axis touches the body below
        # the lip and passes over it above (a handle ends below the lip)
        lo, hi = z0 + RING_HEIGHT, float(region.hi[2])
        th = math.pi / self.n_ring
        e = np.array([math.cos(th), math.sin(th), 0.0])
        r_top = radius
        for _ in range(LIP_BISECTIONS):
            z = 0.5 * (lo + hi)
            res = self._touch(self.task.line(np.array([*centre, z]), -e), count=False)
            if res.status == "contact":
                lo = z
                nz = 1.0 if res.normal is None else abs(float(np.asarray(res.normal)[2]))
                if nz < 0.3:  # on the wall, not on the lip's rounding
                    r_top = float(np.linalg.norm(np.asarray(res.point[:2]) - centre))
            else:
                hi = z
        # the profile: rings at mid height and just below the lip (above any handle)
        top = lo - 0.004
        for j, frac in enumerate(PROFILE_HEIGHTS):
            z = z0 + frac * (top - z0) if frac <= 1.0 else top
            self._ring(centre, z, (j + 1) / (len(PROFILE_HEIGHTS) + 1))
        # lip touches from above, LIP_INSET inside the fitted wall at the top
        pts, nrm = self.contacts
        try:
            _, model = _estimate(pts, nrm, z0)
            section = model.section(lo)
        except ValueError:
            model, section = None, None
        for k in range(self.n_lip):
            th = 2.0 * math.pi * (k + 0.5) / self.n_lip
            e = np.array([math.cos(th), math.sin(th)])
            if section is not None:
                rel = section - model.centre
                j = int(np.argmax(rel @ e / np.linalg.norm(rel, axis=1)))
                xy = model.centre + rel[j] * max(1.0 - LIP_INSET / np.linalg.norm(rel[j]), 0.5)
            else:
                xy = centre + max(r_top - LIP_INSET, 0.5 * r_top) * e
            target = np.array([xy[0], xy[1], hi])
            self._touch(self.task.line(target, np.array([0.0, 0.0, -1.0])), count=False)
        pts, nrm = self.contacts
        height = float(pts[:, 2].max() - z0)
        try:
            _, model = _estimate(pts, nrm, z0)
        except ValueError:
            return
        clearance = TANGENT_CLEARANCE + self.fingertip_radius  # the fingertip passes clear
        for j, frac in enumerate(TANGENT_HEIGHTS):
            z = z0 + frac * height
            section = model.section(z)
            for k in range(self.n_tangent):
                th = 2.0 * math.pi * (k + j / len(TANGENT_HEIGHTS)) / self.n_tangent
                e = np.array([math.cos(th), math.sin(th), 0.0])
                t = np.array([-e[1], e[0], 0.0])
                rho = float(np.max((section - model.centre) @ e[:2])) + clearance
                target = np.array([model.centre[0], model.centre[1], z]) + rho * e
                self.handle_lines += 1
                res = self._touch(self.task.line(target, t), count=False)
                if res.status != "contact":
                    continue
                out = float(model.excess(np.asarray(res.point[:2])[None], np.array([z]))[0])
                if out < HANDLE_MARGIN:
                    continue  # grazed the body: not the handle
                if res.normal is not None and float(np.asarray(res.normal) @ -t) < HANDLE_FACING:
                    continue  # grazed a bulge the body fit missed: its normal is across the line
                hits = [np.asarray(res.point[:2], dtype=float)]
                back = self._touch(self.task.line(target, -t), count=False)
                if back.status == "contact":
                    hits.append(np.asarray(back.point[:2], dtype=float))
                # the mirror line: the same handle passed on its other side about the pair's
                # azimuth, whose chord's offset from the handle's mid-plane is mirrored too
                mid = np.mean(hits, axis=0) - model.centre
                psi = math.atan2(mid[1], mid[0])
                th2 = 2.0 * psi - th
                e2 = np.array([math.cos(th2), math.sin(th2), 0.0])
                h = np.array([math.cos(psi), math.sin(psi), 0.0])
                t2 = 2.0 * float(t @ h) * h - t  # t reflected about the pair's azimuth
                rho2 = float(np.max((section - model.centre) @ e2[:2])) + clearance
                target2 = np.array([model.centre[0], model.centre[1], z]) + rho2 * e2
                self.handle_lines += 1
                if self._touch(self.task.line(target2, t2), count=False).status == "contact":
                    self._touch(self.task.line(target2, -t2), count=False)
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
        """Estimate vs ground truth (scoring only): dims error (mm, (3,)), handle angle (deg),
        horizontal distance of the estimated body axis from the true one (mm)."""
        est = self.estimate()
        true_dims = np.asarray(self.obj.dims, dtype=float)
        true_h = true_handle_direction(self.obj, self.yaw)
        axis = np.asarray(getattr(self.obj, "body_center", np.zeros(3)), dtype=float)
        true_axis = transform_points(axis[None, :], self.pose)[0]
        return {
            "estimated_dims": est.dims.copy(),
            "true_dims": true_dims,
            "dims_error_mm": 1000.0 * (est.dims - true_dims),
            "handle_angle_error_deg": handle_angle_error_deg(est.handle_direction, true_h),
            "centre_error_mm": float(1000.0 * np.linalg.norm(est.body_centre[:2] - true_axis[:2])),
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
        self.executor = self._executor()


def fingertip_radius_for(touch_model: str, radius: float | None) -> float:
    """The fingertip radius (m) that touches of ``touch_model`` sweep (:class:`MugPerception`):
    ``radius``, or for None the BarrettHand's for ray touches and 0 for physics touches (which
    touch with the fingertip's own geometry: a radius > 0 is refused there)."""
    if radius is None:
        return FINGERTIP_RADIUS if touch_model == "ray" else 0.0
    r = positive_float(radius, "fingertip_radius", allow_zero=True)
    if r > 0 and touch_model != "ray":
        raise ValueError(
            "fingertip_radius applies to ray touches; physics touches already touch with the "
            f"fingertip's own geometry (got touch_model={touch_model!r})"
        )
    return r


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
    fingertip_radius: float | None = None,
    scene: Any = None,
    position: Any = None,
    workspace_centre: Any = None,
) -> MugPerception:
    """Explore ``obj`` at ``yaw`` by touch: the initial touches, then ``touch_budget`` touches of
    ``touch_policy``; the episode (``.estimate()``, ``.errors()``) is returned. ``position``: the
    world position of the object's resting-frame origin, ``workspace_centre`` the (x, y) of the
    workspace searched, ``fingertip_radius`` that of ray touches (:class:`MugPerception`)."""
    per = MugPerception(
        obj, yaw, touch_model=touch_model, touch_policy=touch_policy, scene=scene,
        position=position, workspace_centre=workspace_centre, fingertip_radius=fingertip_radius,
    )  # fmt: skip
    per.run(touch_budget)
    return per
