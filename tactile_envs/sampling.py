"""Farthest-point sampling: an evenly spread subset of a point set (numpy only; every layer may
import it).

Used for the objects' reference points (thinning area-weighted surface samples) and for the
candidate touch points (spreading candidates over the estimated surface).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import DTypeLike

__all__ = ["farthest_point_sampling"]


def farthest_point_sampling(
    points: np.ndarray, k: int, *, start: int = 0, dtype: DTypeLike = np.float64
) -> np.ndarray:
    """Indices of ``k`` points of ``points`` (n, 3) chosen greedily, each farthest from those
    already chosen, starting at index ``start``.

    Deterministic given ``start``; returns all ``n`` indices (in FPS order) when ``k >= n``.
    Distances are computed in ``dtype`` (``np.float32`` halves the time on large sets). Cost
    O(k n), with in-place per-coordinate updates (no (n, 3) temporaries).
    """
    pts = np.asarray(points)
    n = len(pts)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got shape {pts.shape}")
    k = min(int(k), n)
    x, y, z = (np.ascontiguousarray(pts[:, i], dtype=dtype) for i in range(3))
    chosen = np.empty(k, dtype=np.int64)
    j = chosen[0] = int(start) % n
    dist = (x - x[j]) ** 2 + (y - y[j]) ** 2 + (z - z[j]) ** 2
    tmp = np.empty_like(dist)
    tmp2 = np.empty_like(dist)
    for i in range(1, k):
        j = int(dist.argmax())
        chosen[i] = j
        np.subtract(x, x[j], out=tmp)
        np.multiply(tmp, tmp, out=tmp)
        np.subtract(y, y[j], out=tmp2)
        np.multiply(tmp2, tmp2, out=tmp2)
        tmp += tmp2
        np.subtract(z, z[j], out=tmp2)
        np.multiply(tmp2, tmp2, out=tmp2)
        tmp += tmp2
        np.minimum(dist, tmp, out=dist)
    return chosen
