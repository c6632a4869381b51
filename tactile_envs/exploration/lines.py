"""Approach lines: where a touch starts, which way it moves and how far (thesis Section 3.3.3).

The fingertip approaches a target ``p`` along a direction ``u`` (normally the inward estimated
normal). Every line starts on the boundary of the region of interest, which is free space by
construction, so a target inside the object gives a contact before ``p``, one outside a contact
beyond it, and a line that meets nothing within the region is a miss.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gpis import Region

__all__ = ["ApproachLine", "approach_line", "line_box"]


@dataclass(frozen=True)
class ApproachLine:
    """A straight approach ``s(t) = start + t * direction``, ``0 <= t <= length`` (world, metres).

    ``target`` is the chosen touch point on the line, ``standoff`` its distance from ``start``.
    """

    target: np.ndarray
    direction: np.ndarray
    start: np.ndarray
    standoff: float
    length: float

    @property
    def end(self) -> np.ndarray:
        """The last point of the line (where a miss is declared)."""
        return self.start + self.length * self.direction

    @property
    def midpoint(self) -> np.ndarray:
        return self.start + 0.5 * self.length * self.direction


def line_box(p: np.ndarray, u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """Parameters ``t_in <= t_out`` where the line ``p + t u`` enters and leaves the box."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - p) / u
        t2 = (hi - p) / u
    tmin = np.where(np.abs(u) > 1e-12, np.minimum(t1, t2), -np.inf)
    tmax = np.where(np.abs(u) > 1e-12, np.maximum(t1, t2), np.inf)
    return float(np.max(tmin)), float(np.min(tmax))


def approach_line(region: Region, target: np.ndarray, direction: np.ndarray) -> ApproachLine:
    """The line through ``target`` along ``direction`` from the region boundary.

    A target on (or beyond) the far face of the region still gets a short line past it (1 mm),
    and so does one on the near face (a 1 mm standoff).
    """
    p = np.asarray(target, dtype=np.float64)
    u = np.asarray(direction, dtype=np.float64)
    u = u / max(float(np.linalg.norm(u)), 1e-12)
    t_in, t_out = line_box(p, u, region.lo, region.hi)
    standoff = max(-t_in, 1e-3)
    length = standoff + max(t_out, 1e-3)
    start = p - standoff * u
    if standoff == -t_in:
        # The start is the line's entry into the region, on its boundary up to rounding; one
        # last bit outside would drop the start's free-space evidence (the estimate keeps only
        # points inside the region) on some machines and not others: clip it onto the boundary.
        # (The 1 mm standoff of a target on the near face starts outside, as it always did.)
        start = np.clip(start, region.lo, region.hi)
    return ApproachLine(target=p.copy(), direction=u, start=start, standoff=standoff, length=length)
