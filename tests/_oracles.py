"""Independent test oracles shared by the object-library tests."""

from __future__ import annotations

import numpy as np


def parity_inside(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Inside test by counting mesh crossings of the vertical ray above each point.

    A direct, brute-force oracle (every point against every face), independent of the library's
    analytic fields and of its grid parity vote.
    """
    tri = vertices[faces]
    ax, ay, az = tri[:, 0].T
    bx, by, bz = tri[:, 1].T
    cx, cy, cz = tri[:, 2].T
    det = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)
    ok = det != 0
    out = np.zeros(len(points), dtype=bool)
    for s in range(0, len(points), 50):
        p = points[s : s + 50]
        qx, qy = p[:, :1], p[:, 1:2]
        with np.errstate(divide="ignore", invalid="ignore"):
            wb = ((qx - ax) * (cy - ay) - (cx - ax) * (qy - ay)) / det
            wc = ((bx - ax) * (qy - ay) - (qx - ax) * (by - ay)) / det
            wa = 1 - wb - wc
            z = wa * az + wb * bz + wc * cz
        hit = ok & (wa >= 0) & (wb >= 0) & (wc >= 0)
        out[s : s + 50] = (np.sum(hit & (z > p[:, 2:3]), axis=1) % 2) == 1
    return out
