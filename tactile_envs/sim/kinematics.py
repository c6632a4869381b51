"""Barrett WAM 7-DOF kinematics from the published Denavit-Hartenberg table.

The table is the WAM User's Manual's (Table 5) in the standard
(distal) convention: the transform from frame ``i-1`` to frame ``i`` is

    A_i(theta_i) = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i),

and the flange (tool plate) frame is ``T_0^7 = A_1 A_2 ... A_7``. Frame 0 is the WAM base frame:
origin at the shoulder (the intersection of the J1 and J2 axes), z along J1 (up).

The MJCF model in ``assets/wam7.xml`` is generated from this table
(:mod:`tactile_envs.sim.model_gen`) so that body ``link{i}`` has exactly the pose of DH frame ``i``;
``tests/test_sim_kinematics.py`` checks the MuJoCo flange pose against :func:`dh_forward_kinematics`
to 1e-6.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "WAM_CONTINUOUS_TORQUE",
    "WAM_DH",
    "WAM_JOINT_LIMITS",
    "WAM_LINK_MASS",
    "DHRow",
    "dh_forward_kinematics",
    "dh_transform",
]


class DHRow(NamedTuple):
    """One row of the standard DH table (metres, radians)."""

    a: float
    alpha: float
    d: float


#: WAM 7-DOF DH parameters (a, alpha, d), WAM User's Manual Table 5.
WAM_DH: tuple[DHRow, ...] = (
    DHRow(0.0, -np.pi / 2, 0.0),
    DHRow(0.0, np.pi / 2, 0.0),
    DHRow(0.045, -np.pi / 2, 0.55),
    DHRow(-0.045, np.pi / 2, 0.0),
    DHRow(0.0, -np.pi / 2, 0.30),
    DHRow(0.0, np.pi / 2, 0.0),
    DHRow(0.0, 0.0, 0.06),
)

#: Joint limits (rad), rows J1..J7, columns (lower, upper).
WAM_JOINT_LIMITS: np.ndarray = np.array(
    [[-2.6, 2.6], [-2.0, 2.0], [-2.8, 2.8], [-0.9, 3.1], [-4.76, 1.24], [-1.6, 1.6], [-3.0, 3.0]]
)
WAM_JOINT_LIMITS.setflags(write=False)

#: Link masses (kg), links 1..7.
WAM_LINK_MASS: tuple[float, ...] = (10.77, 3.87, 1.80, 2.17, 0.357, 0.409, 0.0755)

#: Approximate continuous joint torques (N m), J1..J7: the actuator force limits.
WAM_CONTINUOUS_TORQUE: tuple[float, ...] = (63.0, 84.0, 50.0, 27.0, 6.9, 6.9, 1.4)


def dh_transform(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Homogeneous transform ``A = Rz(theta) Tz(d) Tx(a) Rx(alpha)`` (standard DH), shape (4, 4)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_forward_kinematics(q: np.ndarray, *, all_frames: bool = False) -> np.ndarray:
    """Flange pose ``T_0^7(q)`` of the WAM in its base frame from the DH table.

    Args:
        q: joint angles (7,), radians.
        all_frames: if true, return the stack ``[T_0^1, ..., T_0^7]`` of shape (7, 4, 4).

    Returns:
        The (4, 4) homogeneous flange transform (or the (7, 4, 4) stack).
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (7,):
        raise ValueError(f"q must have shape (7,) (one angle per WAM joint), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"q must be finite, got {q}")
    frames = np.empty((7, 4, 4))
    t = np.eye(4)
    for i, (row, theta) in enumerate(zip(WAM_DH, q)):
        t = t @ dh_transform(row.a, row.alpha, row.d, theta)
        frames[i] = t
    return frames if all_frames else frames[-1]
