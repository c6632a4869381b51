"""BarrettHand BH8-282 hand poses and palm geometry (thesis Section 4.4.1, Fig. 4.2).

A preshape is the spread angle and the initial proximal angles the hand takes before closing; the
four hand poses of Fig. 4.2 are :data:`PRESHAPES`, and :data:`TASK_PRESHAPE` names the one used for
each task (wrap from the side for delivery, ball from the top for pick-and-place). The palm-frame
constants below are read from ``bhand.xml`` (palm frame: ``+z`` the palm normal, F3 the thumb at
``-y``, F1 at ``+y``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tactile_envs.grasp_records import PROX_MAX

__all__ = [
    "BHAND_SIZE",
    "FINGER_REACH",
    "F3_BASE_Y",
    "KNUCKLE_RADIUS",
    "PRESHAPES",
    "PROX_MAX",
    "TASK_PRESHAPE",
    "HandPreshape",
]

#: Size of the BarrettHand for the "upper part" rule of Section 4.7.3 (palm length, m).
BHAND_SIZE = 0.10
#: y of F3's proximal joint in the palm frame (m).
F3_BASE_Y = -0.050
#: Radius of a finger's knuckle (m).
KNUCKLE_RADIUS = 0.0105
#: Proximal + distal link + tip radius of a straight finger (m).
FINGER_REACH = 0.134


@dataclass(frozen=True)
class HandPreshape:
    """A BarrettHand preshape (Section 4.4.1): spread angle and initial proximal angles (rad)."""

    name: str
    spread: float
    prox: tuple[float, float, float]
    description: str

    @property
    def joint_init(self) -> np.ndarray:
        """``(spread, F1, F2, F3)`` as stored in the grasp record's ``joint_init`` field."""
        return np.array([self.spread, *self.prox])


_HALF_CLOSED = 0.5 * PROX_MAX
#: The four hand poses of Fig. 4.2. Readings: "spread out" = 90 deg (F1 and F2 opposite each other,
#: the lateral opening between their knuckles is 129 mm, enough for every mug body of Tables
#: 4.5/4.7; F3 at right angles), "fully spread out" = 180 deg (F1, F2 beside F3, all three curling
#: the same way: a hook for elongated parts), "a certain angle" = 60 deg (the three fingers at
#: ~120 deg, the classic spherical preshape). "Half close" = half of the proximal range (70 deg)
#: for the two-finger thumb pose; for the disk pose the tips of a 60-deg hand would meet at ~21 deg,
#: so half of that (0.18 rad) is used.
PRESHAPES: dict[str, HandPreshape] = {
    "wrap": HandPreshape(
        "wrap",
        0.5 * math.pi,
        (0.0, 0.0, 0.0),
        "F1/F2 spread out at 90 deg, hand fully open: box or cylinder bodies from the side",
    ),
    "two_finger_thumb": HandPreshape(
        "two_finger_thumb",
        math.pi,
        (_HALF_CLOSED, _HALF_CLOSED, _HALF_CLOSED),
        "F1/F2 fully spread (180 deg, beside F3), half closed: elongated parts (handles)",
    ),
    "ball": HandPreshape(
        "ball",
        math.pi / 3.0,
        (0.0, 0.0, 0.0),
        "F1/F2 at 60 deg, hand fully open: balls and cylinders from the top (mug pick-and-place)",
    ),
    "disk": HandPreshape(
        "disk",
        math.pi / 3.0,
        (0.18, 0.18, 0.18),
        "F1/F2 at 60 deg, half closed: small disks (caps) and bottlenecks",
    ),
}
#: Preshape used for each task (Section 4.4.1: wrap from the side for delivery, ball from the top
#: for pick-and-place).
TASK_PRESHAPE: dict[str, str] = {"delivery": "wrap", "transportation": "ball"}
