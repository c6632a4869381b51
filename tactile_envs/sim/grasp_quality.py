"""Analytic grasp quality: friction cones, the grasp wrench space, force closure, Ferrari-Canny.

A grasp touches the object at contacts ``p_i`` with inward unit normals ``n_i`` (the direction in
which the hand pushes the object) and Coulomb friction coefficient ``mu_i``. The quality measures
follow Ferrari & Canny (1992), as GraspIt! and DexGraspBench compute them:

* **Linearised friction cone.** The cone ``{f : |f_t| <= mu f_n}`` is replaced by the ``m`` edge
  forces ``f_ij = n_i + mu_i (cos(2 pi j / m) t1_i + sin(2 pi j / m) t2_i)`` (``t1``, ``t2`` an
  orthonormal tangent basis), each with a *unit normal component*; any force of the inscribed
  pyramid is a non-negative combination of them.
* **Contact wrenches.** ``w_ij = (f_ij, (p_i - c) x f_ij / L)`` with ``c`` the object's centre of
  mass and ``L`` a characteristic length that makes torques commensurate with forces (so that the
  measure does not change with the units of length). :func:`ferrari_canny` takes ``L`` as
  ``torque_length``; by default it is the largest distance from ``c`` to a contact. The grasp
  scene passes the object's radius about its centre of mass (largest distance from ``c`` to a
  point of the object's surface), as GraspIt! does, so that two grasps of one object are
  comparable.
* **Grasp wrench space, L1 variant** (Ferrari-Canny Q1: the total normal force of all contacts is
  at most 1): the convex hull of the union of all ``w_ij`` (``scipy.spatial.ConvexHull``, qhull).
* **Force closure**: the origin of wrench space lies strictly inside that hull (every external
  wrench can be resisted). When the wrenches span fewer than 6 dimensions (too few contacts,
  frictionless contacts, all contacts on one line) the hull is flat and the grasp is not force
  closure.
* **Epsilon** (Ferrari-Canny quality): the distance from the origin to the nearest facet of the
  hull when the grasp is force closure, 0 otherwise: the largest wrench (in every direction) the
  grasp resists per unit total normal force.

Pure numpy/scipy; the grasp trial (:func:`tactile_envs.sim.grasp.execute_grasp`) applies it to the
simulated hand-object contacts of the held grasp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

__all__ = [
    "DEFAULT_CONE_EDGES",
    "FORCE_CLOSURE_TOLERANCE",
    "GraspQuality",
    "contact_wrenches",
    "ferrari_canny",
    "friction_cone_edges",
]

#: Edges of the linearised friction cone (GraspIt! uses 8).
DEFAULT_CONE_EDGES = 8
#: The origin counts as strictly inside the wrench hull when it is farther than this from every
#: facet (wrench units: force per unit total normal force).
FORCE_CLOSURE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class GraspQuality:
    """Result of :func:`ferrari_canny`.

    ``force_closure``: the origin is strictly inside the grasp wrench space; ``epsilon``: the
    Ferrari-Canny L1 quality (0 when not force closure); ``n_contacts``: contacts used;
    ``rank``: dimension of the hull of the contact wrenches (6 is needed for force closure);
    ``torque_length``: the characteristic length ``L`` (m) dividing the torques.
    """

    force_closure: bool
    epsilon: float
    n_contacts: int
    rank: int
    torque_length: float


def _as_points(x: object, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a numeric (N, 3) array, got {type(x).__name__}") from None
    if a.ndim == 1 and a.shape == (3,):
        a = a[None]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return a


def _check_edges(m: object) -> int:
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 3:
        raise ValueError(f"the number of friction cone edges must be an integer >= 3, got {m!r}")
    return int(m)


def _check_mu(mu: object, n: int) -> np.ndarray:
    try:
        a = np.asarray(mu, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"mu must be a number or one number per contact, got {mu!r}") from None
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(
            f"mu must be a number or {n} numbers (one per contact), got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"mu must be finite and >= 0, got {a.tolist()}")
    return a


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal tangents (N, 3) x 2 of unit normals (N, 3)."""
    helper = np.where(np.abs(n[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(n, t1)


def friction_cone_edges(
    normals: object, mu: object, n_edges: int = DEFAULT_CONE_EDGES
) -> np.ndarray:
    """Edge forces ``(N, n_edges, 3)`` of the linearised friction cones (module docstring).

    ``normals``: inward contact normals (N, 3), normalised here (a zero normal is an error);
    ``mu``: a friction coefficient or one per contact (>= 0; 0 gives ``n_edges`` copies of the
    normal). Each edge has unit normal component and tangential component ``mu``.
    """
    n = _as_points(normals, "normals")
    norm = np.linalg.norm(n, axis=1)
    if np.any(norm < 1e-12):
        bad = int(np.argmin(norm))
        raise ValueError(f"normals must be non-zero, got a zero normal at row {bad}")
    n = n / norm[:, None]
    m = _check_edges(n_edges)
    mus = _check_mu(mu, len(n))
    t1, t2 = _tangent_basis(n)
    ang = 2.0 * np.pi * np.arange(m) / m
    tang = np.cos(ang)[None, :, None] * t1[:, None] + np.sin(ang)[None, :, None] * t2[:, None]
    return n[:, None, :] + mus[:, None, None] * tang


def contact_wrenches(
    positions: object,
    normals: object,
    mu: object,
    centre: object,
    torque_length: float,
    n_edges: int = DEFAULT_CONE_EDGES,
) -> np.ndarray:
    """The primitive contact wrenches ``(N * n_edges, 6)``: ``(f, (p - c) x f / L)`` per edge."""
    p = _as_points(positions, "positions")
    f = friction_cone_edges(normals, mu, n_edges)
    if len(p) != len(f):
        raise ValueError(f"positions ({len(p)}) and normals ({len(f)}) must have as many rows")
    c = _as_points(centre, "centre")
    if len(c) != 1:
        raise ValueError(f"centre must be one point (3,), got shape {np.shape(centre)}")
    if not (np.isfinite(torque_length) and torque_length > 0):
        raise ValueError(f"torque_length must be a positive length (m), got {torque_length!r}")
    r = (p - c[0])[:, None, :]
    tau = np.cross(np.broadcast_to(r, f.shape), f) / float(torque_length)
    return np.concatenate([f, tau], axis=2).reshape(-1, 6)


def ferrari_canny(
    positions: object,
    normals: object,
    mu: object,
    centre: object,
    *,
    torque_length: float | None = None,
    n_edges: int = DEFAULT_CONE_EDGES,
) -> GraspQuality:
    """Force closure and the Ferrari-Canny L1 epsilon of a grasp (module docstring).

    Args:
        positions: contact points (N, 3), world frame.
        normals: inward contact normals (N, 3) (need not be unit).
        mu: friction coefficient, a number or one per contact.
        centre: the object's centre of mass (3,), the reference point of the torques.
        torque_length: ``L`` (m) dividing the torques; default the largest contact distance from
            ``centre``.
        n_edges: edges of each linearised friction cone (>= 3).

    No contact gives ``GraspQuality(False, 0.0, 0, 0, ...)``. Invariant to rotating and
    translating the whole grasp (positions, normals and centre together).
    """
    p = _as_points(positions, "positions") if np.size(positions) else np.zeros((0, 3))
    if len(p) == 0:
        _check_edges(n_edges)
        return GraspQuality(False, 0.0, 0, 0, float(torque_length or 0.0))
    c = _as_points(centre, "centre")
    if torque_length is None:
        torque_length = float(np.max(np.linalg.norm(p - c[0], axis=1)))
        if torque_length <= 0:  # every contact at the centre: no torque at all
            torque_length = 1.0
    w = contact_wrenches(p, normals, mu, c[0], torque_length, n_edges)
    # the hull's dimension: fewer than 7 affinely independent wrenches span a flat hull
    spread = w - w.mean(axis=0)
    sv = np.linalg.svd(spread, compute_uv=False)
    tol = 1e-9 * max(float(np.max(np.abs(w))), 1e-300) * math.sqrt(len(w))
    rank = int(np.sum(sv > tol))
    if rank < 6:
        return GraspQuality(False, 0.0, len(p), rank, float(torque_length))
    try:
        hull = ConvexHull(w)
    except QhullError:  # nearly degenerate (e.g. many nearly coplanar wrenches): joggle
        try:
            hull = ConvexHull(w, qhull_options="QJ")
        except QhullError:
            return GraspQuality(False, 0.0, len(p), rank, float(torque_length))
    # facets: a . x + b <= 0 inside, |a| = 1, so the origin's distance to each is -b
    dist = float(np.min(-hull.equations[:, -1]))
    closure = dist > FORCE_CLOSURE_TOLERANCE
    return GraspQuality(closure, dist if closure else 0.0, len(p), rank, float(torque_length))
