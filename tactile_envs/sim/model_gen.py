"""Generator of the robot MJCF in ``assets/`` from the published Barrett data.

Run ``python -m tactile_envs.sim.model_gen`` to (re)write ``assets/wam7.xml`` and
``assets/bhand.xml``; ``tests/test_sim_kinematics.py`` checks that the committed files equal what
this module generates, so the XML can never drift from the tables.

WAM 7-DOF (``wam7.xml``)
    Body ``link{i}`` has the pose of DH frame ``i`` (Eq. ``A_i = Rz Tz Tx Rx`` of
    :mod:`tactile_envs.sim.kinematics`): it sits in its parent at ``C_i = Tz(d_i) Tx(a_i)
    Rx(alpha_i)`` and its hinge passes through the origin of frame ``i-1`` along ``z_{i-1}``, both
    expressed in frame ``i`` (``-R_i^T t_i`` and ``R_i^T e_z``, constants because ``Rz(theta)``
    fixes the z axis). The flange site of ``link7`` is therefore ``T_0^7`` exactly. Geometry is
    primitive (capsules, cylinders, spheres, boxes) along the real link segments; each link's
    published mass is split over its geoms in proportion to their volumes and MuJoCo derives the
    inertia tensor and centre of mass from them (the published inertia matrices are not reproduced;
    these are the inertias of the primitive shapes). Position actuators use the libbarrett default
    joint-space PD gains (kp = 900, 2500, 600, 500, 50, 50, 8 N m/rad; kd = 10, 20, 5, 2, 0.5, 0.5,
    0.05 N m s/rad) with force limits at the continuous torques; viscous damping and reflected rotor
    inertia (armature) are estimates of the cable-drive values. All bodies have ``gravcomp="1"``:
    MuJoCo applies the exact gravity compensation force, as the WAM's controller does, so the
    position servos track accurately.

BarrettHand BH8-282 (``bhand.xml``)
    Hand frame = flange frame (z out of the palm). F3 is fixed at ``y = -50 mm``; F1 and F2 pivot
    about the palm normal at ``x = +-25 mm`` and rotate symmetrically by the spread angle (0..pi, F2
    coupled to F1 by an equality constraint); each finger has a proximal joint 50 mm from its spread
    axis (0..140 deg) and a distal joint 70 mm further (0..48 deg) coupled at 1/3 of the proximal
    angle by an equality constraint (the gear ratios 125:1 and 93.75:1 before breakaway; the
    actuators ``f{k}_dist`` have zero gain in the file and drive the distal joint only after the
    TorqueSwitch breakaway that :func:`tactile_envs.sim.grasp.execute_grasp` models). At zero
    the fingers point straight out along the palm normal; positive angles curl them towards the palm
    centre. Each distal link ends in a rounded tip 55 mm from the distal joint (site ``f{k}_tip``: z
    = finger axis, x = radial outward, so ``-x`` is the pad normal). Tactile pads are grids of
    touch-sensor site volumes, 24 cells each: fingertip pads 8 rows (along the finger, the last row
    wrapping the rounded tip, as the real sensor covers the tip) x 3 columns, the palm pad 6 x 4;
    cell index = row * ncols + col. One strain gauge per finger: a torque sensor at the distal joint
    (site ``f{k}_sg``, y = joint axis).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tactile_envs.io import atomic_write_text
from tactile_envs.rotations import mat_to_quat
from tactile_envs.sim.kinematics import (
    WAM_CONTINUOUS_TORQUE,
    WAM_DH,
    WAM_JOINT_LIMITS,
    WAM_LINK_MASS,
)

__all__ = [
    "FINGER_DISTAL_LENGTH",
    "FINGER_PROXIMAL_LENGTH",
    "FINGERTIP_RADIUS",
    "PAD_SHAPE",
    "PALM_HEIGHT",
    "generate_bhand_xml",
    "generate_wam_xml",
    "write_assets",
]

WAM_KP = (900.0, 2500.0, 600.0, 500.0, 50.0, 50.0, 8.0)
WAM_KD = (10.0, 20.0, 5.0, 2.0, 0.5, 0.5, 0.05)
WAM_DAMPING = (1.5, 1.5, 0.8, 0.8, 0.1, 0.1, 0.02)
WAM_ARMATURE = (0.11, 0.11, 0.06, 0.035, 0.005, 0.005, 0.001)

PALM_HEIGHT = 0.084  # flange to the proximal joint axes (m)
SPREAD_TO_PROXIMAL = 0.050
FINGER_PROXIMAL_LENGTH = 0.070
FINGER_DISTAL_LENGTH = 0.055  # distal joint to fingertip
FINGERTIP_RADIUS = 0.009
PAD_SHAPE = {"finger": (8, 3), "palm": (6, 4)}


@dataclass(frozen=True)
class _Geom:
    kind: str  # capsule | cylinder | sphere | box
    size: tuple[float, ...]
    fromto: tuple[float, ...] | None = None
    pos: tuple[float, ...] = (0.0, 0.0, 0.0)
    euler: tuple[float, ...] | None = None
    dark: bool = False

    def volume(self) -> float:
        r = self.size[0]
        if self.kind == "sphere":
            return 4.0 / 3.0 * np.pi * r**3
        if self.kind == "box":
            return 8.0 * float(np.prod(self.size))
        if self.fromto is not None:
            half = 0.5 * float(np.linalg.norm(np.subtract(self.fromto[3:], self.fromto[:3])))
        else:
            half = self.size[1]
        cyl = np.pi * r**2 * 2.0 * half
        return cyl + (4.0 / 3.0 * np.pi * r**3 if self.kind == "capsule" else 0.0)


def _fmt(values) -> str:
    out = []
    for v in np.ravel(values):
        s = f"{float(v):.9g}"
        out.append("0" if s in ("-0", "0") else s)
    return " ".join(out)


def _rx(alpha: float) -> np.ndarray:
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _geom_xml(g: _Geom, mass: float, indent: str, name: str) -> str:
    cls = "wam_dark" if g.dark else "wam"
    attrs = [f'name="{name}"', f'class="{cls}"', f'type="{g.kind}"', f'size="{_fmt(g.size)}"']
    if g.fromto is not None:
        attrs.append(f'fromto="{_fmt(g.fromto)}"')
    else:
        attrs.append(f'pos="{_fmt(g.pos)}"')
        if g.euler is not None:
            attrs.append(f'euler="{_fmt(g.euler)}"')
    attrs.append(f'mass="{mass:.6g}"')
    return f"{indent}<geom {' '.join(attrs)}/>\n"


def _wam_link_geoms() -> list[list[_Geom]]:
    """Primitive geometry of links 1..7, each in its own DH frame (see module docstring)."""
    return [
        # link 1: rotating shoulder base (down along J1 = +y1) and the J2 housing (along z1).
        [
            _Geom("box", (0.085, 0.11, 0.085), pos=(0.0, 0.13, 0.0)),
            _Geom("cylinder", (0.075, 0.11), pos=(0.0, 0.0, 0.0), dark=True),
        ],
        # link 2: shoulder pitch bracket and the first part of the upper arm (along z2 = J3).
        [
            _Geom("sphere", (0.075,), dark=True),
            _Geom("capsule", (0.055,), fromto=(0.0, 0.0, 0.08, 0.0, 0.0, 0.25)),
        ],
        # link 3: upper arm tube down to the elbow; elbow housing along z3 = J4.
        [
            _Geom("capsule", (0.05,), fromto=(-0.045, 0.32, 0.0, -0.045, 0.08, 0.0)),
            _Geom("cylinder", (0.055, 0.055), pos=(-0.01, 0.0, 0.0), dark=True),
        ],
        # link 4: elbow and the forearm start (along z4 = J5).
        [
            _Geom("cylinder", (0.05, 0.05), pos=(0.045, 0.0, 0.0), euler=(np.pi / 2, 0, 0)),
            _Geom("capsule", (0.042,), fromto=(0.0, 0.0, 0.06, 0.0, 0.0, 0.17)),
        ],
        # link 5: rest of the forearm (along -y5) and the wrist housing at the wrist centre.
        [
            _Geom("capsule", (0.04,), fromto=(0.0, 0.13, 0.0, 0.0, 0.05, 0.0)),
            _Geom("sphere", (0.048,), dark=True),
        ],
        # link 6: wrist pitch housing (a short cylinder across the wrist).
        [_Geom("cylinder", (0.042, 0.03), pos=(0.0, 0.0, 0.0), euler=(np.pi / 2, 0, 0))],
        # link 7: tool plate in front of the wrist.
        [_Geom("cylinder", (0.04,), fromto=(0.0, 0.0, -0.035, 0.0, 0.0, -0.002), dark=True)],
    ]


def generate_wam_xml() -> str:
    """MJCF text of the WAM 7-DOF arm (worldbody = base frame 0 at the shoulder)."""
    links = _wam_link_geoms()
    lines = [
        '<mujoco model="wam">\n',
        "  <!-- Generated by tactile_envs/sim/model_gen.py from the WAM DH table. -->\n",
        '  <compiler angle="radian" autolimits="true"/>\n',
        "  <default>\n",
        '    <default class="wam">\n',
        '      <joint type="hinge" limited="true"/>\n',
        '      <geom contype="1" conaffinity="2" condim="3" friction="1 0.005 0.0001"'
        ' rgba="0.86 0.86 0.84 1"/>\n',
        '      <site group="4" size="0.005"/>\n',
        '      <default class="wam_dark">\n',
        '        <geom rgba="0.16 0.16 0.18 1"/>\n',
        "      </default>\n",
        "    </default>\n",
        "  </default>\n",
        "  <worldbody>\n",
        '    <body name="base" childclass="wam">\n',
        '      <site name="frame0" pos="0 0 0"/>\n',
        '      <geom name="base_housing" type="box" size="0.1 0.1 0.13" pos="0 0 -0.216"'
        ' mass="9.97" class="wam_dark"/>\n',
        '      <geom name="base_plate" type="cylinder" size="0.13 0.008" pos="0 0 -0.338"'
        ' mass="1"/>\n',
    ]
    indent = "      "
    for i, (row, geoms) in enumerate(zip(WAM_DH, links)):
        rot = _rx(row.alpha)
        t = np.array([row.a, 0.0, row.d])
        joint_pos = -rot.T @ t
        joint_axis = rot.T @ np.array([0.0, 0.0, 1.0])
        lo, hi = WAM_JOINT_LIMITS[i]
        lines.append(
            f'{indent}<body name="link{i + 1}" pos="{_fmt(t)}" quat="{_fmt(mat_to_quat(rot))}"'
            f' gravcomp="1">\n'
        )
        sub = indent + "  "
        lines.append(
            f'{sub}<joint name="j{i + 1}" pos="{_fmt(joint_pos)}" axis="{_fmt(joint_axis)}"'
            f' range="{_fmt((lo, hi))}" damping="{WAM_DAMPING[i]:g}"'
            f' armature="{WAM_ARMATURE[i]:g}"/>\n'
        )
        vols = np.array([g.volume() for g in geoms])
        masses = WAM_LINK_MASS[i] * vols / vols.sum()
        for k, (g, m) in enumerate(zip(geoms, masses)):
            lines.append(_geom_xml(g, float(m), sub, f"link{i + 1}_g{k}"))
        indent = sub
    lines.append(f'{indent}<site name="flange" pos="0 0 0"/>\n')
    for _ in range(7):
        indent = indent[:-2]
        lines.append(f"{indent}</body>\n")
    lines.append("    </body>\n")
    lines.append("  </worldbody>\n  <actuator>\n")
    for i in range(7):
        lo, hi = WAM_JOINT_LIMITS[i]
        tau = WAM_CONTINUOUS_TORQUE[i]
        lines.append(
            f'    <position name="a{i + 1}" joint="j{i + 1}" kp="{WAM_KP[i]:g}" kv="{WAM_KD[i]:g}"'
            f' ctrlrange="{_fmt((lo, hi))}" forcerange="{_fmt((-tau, tau))}"/>\n'
        )
    lines.append("  </actuator>\n</mujoco>\n")
    return "".join(lines)


def _frame_rot(x_axis: np.ndarray, z_axis: np.ndarray) -> np.ndarray:
    x = np.asarray(x_axis, float)
    z = np.asarray(z_axis, float)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _finger_xml(k: int, indent: str) -> str:
    """Proximal and distal links of finger ``k`` (finger frame: x radial out, z along finger)."""
    rows, cols = PAD_SHAPE["finger"]
    lp, ld, r = FINGER_PROXIMAL_LENGTH, FINGER_DISTAL_LENGTH, FINGERTIP_RADIUS
    s = indent
    out = [
        f'{s}<body name="f{k}_prox" pos="0 0 0" gravcomp="1">\n',
        f'{s}  <joint name="f{k}_prox" axis="0 -1 0" range="0 2.443"/>\n',
        f'{s}  <geom name="f{k}_knuckle" type="cylinder" size="0.0105 0.0125" euler="1.5708 0 0"'
        ' mass="0.02" class="bh_dark"/>\n',
        f'{s}  <geom name="f{k}_prox" type="box" size="0.0085 0.0105 {lp / 2 - 0.008:g}"'
        f' pos="0 0 {lp / 2:g}" mass="0.06"/>\n',
        f'{s}  <body name="f{k}_dist" pos="0 0 {lp:g}" gravcomp="1">\n',
        f'{s}    <joint name="f{k}_dist" axis="0 -1 0" range="0 0.8378"/>\n',
        f'{s}    <site name="f{k}_sg" pos="0 0 0" size="0.004"/>\n',
        f'{s}    <geom name="f{k}_joint" type="cylinder" size="0.0095 0.0115" euler="1.5708 0 0"'
        ' mass="0.008" class="bh_dark"/>\n',
        f'{s}    <geom name="f{k}_dist" type="capsule" size="{r:g}"'
        f' fromto="0 0 0.008 0 0 {ld - r:g}" mass="0.026"/>\n',
        f'{s}    <site name="f{k}_tip" pos="0 0 {ld:g}" size="0.003"/>\n',
    ]
    z0, z1 = 0.007, ld + 0.003
    dz = (z1 - z0) / rows
    w = 0.0105
    dy = 2 * w / cols
    for i in range(rows):
        for j in range(cols):
            c = i * cols + j
            pos = (-0.0045, -w + (j + 0.5) * dy, z0 + (i + 0.5) * dz)
            out.append(
                f'{s}    <site name="f{k}_pad_{c:02d}" class="bh_cell" type="box"'
                f' size="0.0085 {dy / 2:.6g} {dz / 2:.6g}" pos="{_fmt(pos)}"/>\n'
            )
    out.append(f"{s}  </body>\n{s}</body>\n")
    return "".join(out)


def generate_bhand_xml() -> str:
    """MJCF text of the BarrettHand BH8-282 (worldbody = hand frame at the WAM flange)."""
    rows, cols = PAD_SHAPE["palm"]
    h = PALM_HEIGHT
    lines = [
        '<mujoco model="bhand">\n',
        "  <!-- Generated by tactile_envs/sim/model_gen.py from the BH8-282 data. -->\n",
        '  <compiler angle="radian" autolimits="true"/>\n',
        "  <default>\n",
        '    <default class="bh">\n',
        '      <joint type="hinge" damping="0.02" armature="0.0005" limited="true"/>\n',
        '      <geom contype="1" conaffinity="2" condim="3" friction="1 0.005 0.0001"'
        ' rgba="0.2 0.2 0.22 1"/>\n',
        '      <site group="4" size="0.003"/>\n',
        '      <default class="bh_dark">\n',
        '        <geom rgba="0.05 0.05 0.06 1"/>\n',
        "      </default>\n",
        '      <default class="bh_cell">\n',
        '        <site group="5" rgba="0.1 0.8 0.2 0.4"/>\n',
        "      </default>\n",
        "    </default>\n",
        "  </default>\n",
        "  <worldbody>\n",
        '    <body name="palm" childclass="bh" gravcomp="1">\n',
        '      <geom name="wrist" type="cylinder" size="0.045 0.034" pos="0 0 0.034"'
        ' mass="0.5" rgba="0.75 0.75 0.74 1"/>\n',
        f'      <geom name="palm_body" type="box" size="0.038 0.05 0.0105" pos="0 0 {h - 0.0165:g}"'
        ' mass="0.25"/>\n',
        f'      <geom name="palm_plate" type="box" size="0.023 0.038 0.003" pos="0 0 {h - 0.003:g}"'
        ' mass="0.05" class="bh_dark"/>\n',
        f'      <site name="palm_centre" pos="0 0 {h:g}" size="0.004"/>\n',
    ]
    px, py = 0.046, 0.072
    for i in range(rows):
        for j in range(cols):
            c = i * cols + j
            pos = (-px / 2 + (j + 0.5) * px / cols, -py / 2 + (i + 0.5) * py / rows, h)
            lines.append(
                f'      <site name="palm_pad_{c:02d}" class="bh_cell" type="box"'
                f' size="{px / cols / 2:.6g} {py / rows / 2:.6g} 0.004" pos="{_fmt(pos)}"/>\n'
            )
    # F3: fixed finger at y = -SPREAD_TO_PROXIMAL, radial direction -y.
    rot3 = _frame_rot((0.0, -1.0, 0.0), (0.0, 0.0, 1.0))
    lines.append(
        f'      <body name="f3_base" pos="0 {-SPREAD_TO_PROXIMAL:g} {h:g}"'
        f' quat="{_fmt(mat_to_quat(rot3))}" gravcomp="1">\n'
    )
    lines.append(_finger_xml(3, "        "))
    lines.append("      </body>\n")
    # F1 (x > 0) and F2 (x < 0): spread about the palm normal, radial +y at zero spread.
    rot12 = _frame_rot((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    for k, x, sign in ((1, 0.025, -1), (2, -0.025, 1)):
        lines += [
            f'      <body name="f{k}_spread" pos="{x:g} 0 {h:g}" quat="{_fmt(mat_to_quat(rot12))}"'
            ' gravcomp="1">\n',
            f'        <joint name="f{k}_spread" axis="0 0 {sign}" range="0 3.1416"/>\n',
            '        <geom type="cylinder" size="0.012 0.004" pos="0 0 0.002" mass="0.03"'
            ' class="bh_dark"/>\n',
            f'        <body name="f{k}_base" pos="{SPREAD_TO_PROXIMAL:g} 0 0">\n',
            _finger_xml(k, "          "),
            "        </body>\n",
            "      </body>\n",
        ]
    lines += ["    </body>\n", "  </worldbody>\n", "  <equality>\n"]
    lines.append('    <joint name="spread_coupling" joint1="f2_spread" joint2="f1_spread"/>\n')
    for k in (1, 2, 3):
        lines.append(
            f'    <joint name="f{k}_coupling" joint1="f{k}_dist" joint2="f{k}_prox"'
            ' polycoef="0 0.333333333 0 0 0"/>\n'
        )
    lines += ["  </equality>\n", "  <actuator>\n"]
    lines.append(
        '    <position name="spread" joint="f1_spread" kp="3" kv="0.05" ctrlrange="0 3.1416"'
        ' forcerange="-2 2"/>\n'
    )
    for k in (1, 2, 3):
        lines.append(
            f'    <position name="f{k}" joint="f{k}_prox" kp="3" kv="0.03" ctrlrange="0 2.443"'
            ' forcerange="-2 2"/>\n'
        )
    for k in (1, 2, 3):  # the distal drive after TorqueSwitch breakaway: off (zero gain) until
        lines.append(  # tactile_envs.sim.grasp sets its gains when the proximal link is stopped
            f'    <position name="f{k}_dist" joint="f{k}_dist" kp="0" kv="0" ctrlrange="0 0.8378"'
            ' forcerange="-2 2"/>\n'
        )
    lines += ["  </actuator>\n", "  <sensor>\n"]
    for pad in ("f1", "f2", "f3", "palm"):
        n = int(np.prod(PAD_SHAPE["palm" if pad == "palm" else "finger"]))
        for c in range(n):
            lines.append(f'    <touch name="{pad}_pad_{c:02d}" site="{pad}_pad_{c:02d}"/>\n')
    for k in (1, 2, 3):
        lines.append(f'    <torque name="f{k}_strain" site="f{k}_sg"/>\n')
    lines += ["  </sensor>\n", "</mujoco>\n"]
    return "".join(lines)


def write_assets(directory: str | os.PathLike | None = None) -> list[Path]:
    """Write ``wam7.xml`` and ``bhand.xml`` atomically into ``directory`` (default: assets)."""
    from tactile_envs._paths import assets_dir

    out = Path(directory) if directory is not None else assets_dir()
    paths = []
    for name, text in (("wam7.xml", generate_wam_xml()), ("bhand.xml", generate_bhand_xml())):
        p = out / name
        atomic_write_text(p, text)
        paths.append(p)
    return paths


if __name__ == "__main__":
    for p in write_assets():
        print(f"wrote {p}")
