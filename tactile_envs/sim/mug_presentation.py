"""How a mug is presented to the robot: the yaw it stands at on the table.

The thesis's grasp experiments place the mugs "on a flat surface with different orientations"
(Section 4.7.4) and record the approach directions "that are performed in the experiments" as a
finite set (Section 4.4.2): the mug is turned to orientations the WAM can serve. With the arm in
the loop this matters for delivery: the side approach points at the handle (Section 4.7.3), and
with the mug in front of the shoulder (:data:`~tactile_envs.sim.grasp_scene.GRASP_OBJECT_POSITION`)
the WAM cannot hold its palm horizontal close to its own base (the handle pointing away from the
robot) or reach round the mug and point back at itself (the handle pointing at the robot).
Measured on the mug families' test split (100 demonstrated delivery grasps, 4 mugs, uniform yaws):
39 of 100 palm paths were in the WAM's reach, those with the handle's azimuth between about 30
and 120 deg either side of straight ahead; transportation (top approach) was reachable at every
yaw (100 of 100).

:func:`mug_yaw` maps one uniform draw to a yaw whose handle azimuth (deg, in the WAM base frame,
0 = pointing straight away from the robot, counter-clockwise positive) lies in
``+-[lo, hi]`` (:data:`WAM_HANDLE_AZIMUTH_RANGE` = (30, 120) deg by default with the WAM), or to
any yaw (``azimuth_range=None``: the floating wrist reaches every side). The same draw is used
either way, so the random stream does not depend on the setting.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "WAM_HANDLE_AZIMUTH_RANGE",
    "check_azimuth_range",
    "handle_azimuth_deg",
    "mug_yaw",
    "presentation_range",
]

#: Handle azimuths (deg, either side of straight ahead) at which the mug is presented to the WAM:
#: there both tasks' demonstrated approaches are in the arm's reach (module docstring).
WAM_HANDLE_AZIMUTH_RANGE = (30.0, 120.0)


def check_azimuth_range(
    value: Any, name: str = "handle_azimuth_range"
) -> tuple[float, float] | None:
    """``None`` or ``(lo, hi)`` degrees with ``0 <= lo <= hi <= 180``, as floats."""
    if value is None:
        return None
    if isinstance(value, str) or not isinstance(value, Sequence | np.ndarray) or len(value) != 2:
        raise ValueError(f"{name} must be None or (lo, hi) degrees, got {value!r}")
    try:
        lo, hi = float(value[0]), float(value[1])
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be None or (lo, hi) degrees, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi <= 180.0):
        raise ValueError(f"{name} must satisfy 0 <= lo <= hi <= 180 degrees, got {value!r}")
    return lo, hi


def presentation_range(arm: str, value: Any = "auto") -> tuple[float, float] | None:
    """The handle azimuth range of a setting: ``"auto"`` is :data:`WAM_HANDLE_AZIMUTH_RANGE` with
    ``arm="wam"`` and None (any yaw) with the floating wrist; anything else is checked by
    :func:`check_azimuth_range`."""
    if isinstance(value, str):
        if value != "auto":
            raise ValueError(
                f"handle_azimuth_range must be 'auto', None or (lo, hi) degrees, got {value!r}"
            )
        return WAM_HANDLE_AZIMUTH_RANGE if arm == "wam" else None
    return check_azimuth_range(value)


def handle_azimuth_deg(handle_direction: Any, yaw: float) -> float:
    """Azimuth (deg, (-180, 180]) of the handle of a mug whose local handle direction is
    ``handle_direction`` (its x, y) when it stands at ``yaw`` (rad)."""
    h = np.asarray(handle_direction, dtype=float).reshape(-1)
    local = math.atan2(float(h[1]), float(h[0]))
    a = local + float(yaw)
    return float(math.degrees(math.atan2(math.sin(a), math.cos(a))))


def mug_yaw(u: float, handle_direction: Any, azimuth_range: tuple[float, float] | None) -> float:
    """The mug's yaw (rad) for a uniform draw ``u`` in [-pi, pi) (module docstring).

    ``azimuth_range=None``: ``u`` itself (any orientation). Otherwise the handle's azimuth is
    ``sign(u) * (lo + |u| / pi * (hi - lo))`` degrees, and the yaw turns the mug's local handle
    direction onto it.
    """
    u = float(u)
    if not (math.isfinite(u) and -math.pi <= u <= math.pi):
        raise ValueError(f"u must be a uniform draw in [-pi, pi], got {u!r}")
    rng = check_azimuth_range(azimuth_range)
    if rng is None:
        return u
    lo, hi = rng
    side = 1.0 if u >= 0.0 else -1.0
    az = side * (lo + abs(u) / math.pi * (hi - lo))
    h = np.asarray(handle_direction, dtype=float).reshape(-1)
    local = math.atan2(float(h[1]), float(h[0]))
    yaw = math.radians(az) - local
    return float((yaw + math.pi) % (2.0 * math.pi) - math.pi)
