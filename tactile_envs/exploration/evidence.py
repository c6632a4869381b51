"""Richer touch evidence: the measured contact normal and free space along the approach.

A fingertip that touches a surface also senses which way it faces (the pad's contact frame, or the
true surface normal at a ray hit); the GPIS takes it as a gradient observation
``grad f(contact) = n`` (:meth:`~tactile_envs.gpis.GPISPosterior.add_surface_normals`). The
approach line before the contact passed through free space; with ``approach_evidence="segment"``
a few points of it become exterior observations. :class:`~tactile_envs.exploration.ExplorationTask`
uses these helpers in :meth:`~tactile_envs.exploration.ExplorationTask.apply`.
"""

from __future__ import annotations

import numpy as np

from ..validation import positive_float
from .lines import ApproachLine

__all__ = [
    "APPROACH_EVIDENCE",
    "check_normal_noise_deg",
    "measured_normal",
    "perturb_normal",
    "segment_points",
]

#: ``"miss"``: free space only from a missed line (and each line's start); ``"segment"``: also
#: points along the free part of every approach that made contact.
APPROACH_EVIDENCE: tuple[str, ...] = ("miss", "segment")


def check_normal_noise_deg(value: object) -> float:
    """``normal_noise_deg`` as a float in [0, 90), else ValueError/TypeError."""
    v = positive_float(value, "normal_noise_deg", allow_zero=True)
    if not v < 90.0:
        raise ValueError(f"normal_noise_deg must be in [0, 90) degrees, got {value!r}")
    return v


def measured_normal(normal: object, direction: np.ndarray) -> np.ndarray:
    """The touch's outward unit normal, checked and oriented against the approach ``direction``.

    A normal that is missing, not a finite 3-vector or of zero length raises ``ValueError``. A
    normal pointing into the object (``dot(normal, direction) > 0``: the approach moves against
    the outward normal) is **flipped**, not refused: a contact frame is an axis, defined up to its
    sign, and the approach direction says which side the fingertip came from.
    """
    if normal is None:
        raise ValueError(
            "contact_normals=True needs the touch result's normal (a finite 3-vector); got None"
        )
    try:
        n = np.asarray(normal, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"the contact normal must be a finite 3-vector, got {normal!r}") from None
    if n.shape != (3,) or not np.all(np.isfinite(n)):
        raise ValueError(f"the contact normal must be a finite 3-vector, got {normal!r}")
    length = float(np.linalg.norm(n))
    if not length > 1e-12:
        raise ValueError(f"the contact normal must have non-zero length, got {normal!r}")
    n = n / length
    if float(n @ np.asarray(direction, dtype=np.float64)) > 0.0:
        n = -n
    return n


def perturb_normal(normal: np.ndarray, noise_deg: float, rng: np.random.Generator) -> np.ndarray:
    """``normal`` tilted by an angle ``|N(0, noise_deg)|`` (clipped below 90 deg) towards a
    uniformly random tangent direction: the sensor's angular error. Two draws from ``rng``."""
    if noise_deg <= 0.0:
        return normal
    n = np.asarray(normal, dtype=np.float64)
    # An orthonormal tangent basis (t1, t2) of n.
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    angle = min(abs(float(rng.normal(0.0, np.deg2rad(noise_deg)))), np.deg2rad(89.0))
    phi = float(rng.uniform(0.0, 2.0 * np.pi))
    tangent = np.cos(phi) * t1 + np.sin(phi) * t2
    return np.cos(angle) * n + np.sin(angle) * tangent


def segment_points(
    line: ApproachLine, contact: np.ndarray, spacing: float
) -> tuple[np.ndarray, np.ndarray]:
    """Free-space points on the approach before ``contact`` and their distances to it (world).

    The points lie at distances ``spacing, 2 spacing, ...`` back from the contact towards the
    line's start (excluded: the start is added as free space already), so their number stays
    ``~ standoff / spacing``. Returns ``(points (k, 3), distances (k,))``.
    """
    contact = np.asarray(contact, dtype=np.float64)
    free = float(np.dot(contact - line.start, line.direction))  # free length before the contact
    if free <= spacing:
        return np.zeros((0, 3)), np.zeros(0)
    d = spacing * np.arange(1, int(np.floor(free / spacing - 1e-9)) + 1)
    d = d[d < free - 1e-9]
    return contact - d[:, None] * line.direction, d
