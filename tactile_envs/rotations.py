"""Rotation matrix <-> unit quaternion (and yaw/pitch -> quaternion) in MuJoCo's (w, x, y, z) order.

MuJoCo (MJCF ``quat=``, ``mocap_quat``, the grasp record's ``hand_quaternion``) writes a quaternion
scalar first, ``(w, x, y, z)``; :class:`scipy.spatial.transform.Rotation` defaults to scalar last,
``(x, y, z, w)``. These helpers are the one place that converts, always scalar first;
:func:`mat_to_quat` returns the quaternion on the ``w >= 0`` hemisphere (``q`` and ``-q`` are the
same rotation).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["mat_to_quat", "quat_to_mat", "yaw_pitch_to_quat"]


def quat_to_mat(q: object) -> np.ndarray:
    """The 3x3 rotation matrix of a quaternion ``(w, x, y, z)`` (normalised first)."""
    q = np.asarray(q, dtype=np.float64).reshape(4)
    return Rotation.from_quat(q / np.linalg.norm(q), scalar_first=True).as_matrix()


def mat_to_quat(r: object) -> np.ndarray:
    """The unit quaternion ``(w, x, y, z)``, ``w >= 0``, of a 3x3 rotation matrix.

    Components smaller than 1e-12 are set to exactly 0 (so that axis-aligned frames print as
    ``1 0 0 0`` in generated MJCF).
    """
    q = Rotation.from_matrix(np.asarray(r, dtype=np.float64).reshape(3, 3)).as_quat(
        scalar_first=True
    )
    q = q / np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    q[np.abs(q) < 1e-12] = 0.0
    return q


def yaw_pitch_to_quat(yaw: float, pitch: float | None = None) -> np.ndarray:
    """The quaternion ``(w, x, y, z)`` of ``Rz(yaw)`` or, with ``pitch``, ``Rz(yaw) Ry(pitch)``
    (intrinsic z-y angles, radians; not moved to ``w >= 0``)."""
    if pitch is None:
        return Rotation.from_euler("Z", yaw).as_quat(scalar_first=True)
    return Rotation.from_euler("ZY", [yaw, pitch]).as_quat(scalar_first=True)
