"""WAM kinematics: MJCF flange pose vs the DH table, generated assets, damped-least-squares IK."""

from __future__ import annotations

import re

import mujoco
import numpy as np
import pytest

from tactile_envs._paths import assets_dir
from tactile_envs.sim import (
    TABLE_TOP_Z,
    WAM_DH,
    WAM_JOINT_LIMITS,
    build_scene,
    default_roll,
    dh_forward_kinematics,
    solve_ik,
)
from tactile_envs.sim.model_gen import generate_bhand_xml, generate_wam_xml


@pytest.fixture(scope="module")
def scene():
    s = build_scene()
    yield s
    s.close()


def _flange_in_base(scene, q):
    m, d = scene.model, scene.kin_data
    d.qpos[scene.arm_qpos_adr] = q
    mujoco.mj_kinematics(m, d)
    base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "wam/base")
    fl = scene.site_id("flange")
    t0 = np.eye(4)
    t0[:3, :3] = d.xmat[base].reshape(3, 3)
    t0[:3, 3] = d.xpos[base]
    tf = np.eye(4)
    tf[:3, :3] = d.site_xmat[fl].reshape(3, 3)
    tf[:3, 3] = d.site_xpos[fl]
    return np.linalg.inv(t0) @ tf


def test_flange_pose_equals_dh_forward_kinematics(scene):
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(WAM_JOINT_LIMITS[:, 0], WAM_JOINT_LIMITS[:, 1])
        np.testing.assert_allclose(_flange_in_base(scene, q), dh_forward_kinematics(q), atol=1e-6)


def test_dh_known_configuration():
    # q = 0: the arm points straight up; flange at z = 0.55 + 0.30 + 0.06, x = 0.045 - 0.045.
    t = dh_forward_kinematics(np.zeros(7))
    np.testing.assert_allclose(t[:3, 3], [0.0, 0.0, 0.91], atol=1e-12)
    # J4 = pi/2 folds the forearm forward: x = a3 + d5 + d7, z = d3 - a4 (elbow offset turns up)
    q = np.zeros(7)
    q[3] = np.pi / 2
    t = dh_forward_kinematics(q)
    np.testing.assert_allclose(t[:3, 3], [0.045 + 0.36, 0.0, 0.55 + 0.045], atol=1e-12)
    np.testing.assert_allclose(t[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)
    assert len(WAM_DH) == 7


def test_dh_rejects_bad_input():
    with pytest.raises(ValueError, match="shape"):
        dh_forward_kinematics(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        dh_forward_kinematics(np.full(7, np.nan))


#: A number in an attribute value ("0.55", "-3.3677787e-17"), not a digit inside a name ("link1").
_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d*)?(?:e[-+]?\d+)?(?![\w.])")


def _assert_same_mjcf(committed: str, generated: str, name: str) -> None:
    """The committed MJCF file is the generator's output: the same text between the numbers, and
    the same numbers to the precision the generator prints. The committed file was written on
    another machine: its sines, cosines and matrix products may differ in the last bit, which
    moves a printed value by one unit of its last digit where it lies on a rounding boundary.
    The coarsest format is ``%g`` (6 significant digits): 1e-5 relative; values that are zero up
    to rounding (``cos(pi / 2)`` = 6.1e-17) within 1e-12. A real change of the model (a link
    1 mm longer, a gram more mass) moves a value by 1e-3 relative or more."""
    assert _NUMBER.split(committed) == _NUMBER.split(generated), f"{name}: text differs"
    want = [float(v) for v in _NUMBER.findall(committed)]
    got = [float(v) for v in _NUMBER.findall(generated)]
    assert len(got) == len(want) > 100, name
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-12, err_msg=name)


@pytest.mark.determinism
def test_committed_assets_equal_generator():
    for name, generate in (("wam7.xml", generate_wam_xml), ("bhand.xml", generate_bhand_xml)):
        _assert_same_mjcf((assets_dir() / name).read_text(), generate(), name)


def test_model_masses_limits_and_couplings(scene):
    m = scene.model
    mass = [m.body(f"wam/link{i}").mass[0] for i in range(1, 8)]
    np.testing.assert_allclose(mass, [10.77, 3.87, 1.80, 2.17, 0.357, 0.409, 0.0755], rtol=1e-5)
    np.testing.assert_allclose(scene.joint_range, WAM_JOINT_LIMITS)
    hand = sum(m.body_mass[b] for b in range(m.nbody) if m.body(b).name.startswith("wam/bhand/"))
    assert 1.1 < hand < 1.3
    frc = m.actuator_forcerange[scene.arm_actuator_ids]
    np.testing.assert_allclose(frc[:, 1], [63, 84, 50, 27, 6.9, 6.9, 1.4])
    # distal = proximal / 3 after the equality constraint settles
    d = mujoco.MjData(m)
    d.qpos[scene.arm_qpos_adr] = scene.arm_q
    d.ctrl[scene.arm_actuator_ids] = scene.arm_q
    d.ctrl[scene.hand_actuator_ids["f1"]] = 1.5
    for _ in range(1500):
        mujoco.mj_step(m, d)
    prox = d.qpos[m.jnt_qposadr[m.joint("wam/bhand/f1_prox").id]]
    dist = d.qpos[m.jnt_qposadr[m.joint("wam/bhand/f1_dist").id]]
    assert prox == pytest.approx(1.5, abs=0.02)
    assert dist == pytest.approx(prox / 3, abs=2e-3)
    # 24 touch cells per pad
    assert all(len(v) == 24 for v in scene.pad_readings().values())


def test_ik_grid_of_reachable_targets(scene):
    c = scene.object_centre
    failures = []
    for dx in (-0.06, 0.0, 0.06):
        for dy in (-0.06, 0.0, 0.06):
            for z in (TABLE_TOP_Z + 0.05, TABLE_TOP_Z + 0.15):
                target = np.array([c[0] + dx, c[1] + dy, z])
                for u in ([0, 0, -1.0], [1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]):
                    u = np.asarray(u)
                    r = solve_ik(scene, "fingertip", target, u, roll_dir=default_roll(u, target))
                    if not r.success:
                        failures.append((target, u, r.message))
                        continue
                    lo, hi = WAM_JOINT_LIMITS[:, 0], WAM_JOINT_LIMITS[:, 1]
                    assert np.all(r.q >= lo) and np.all(r.q <= hi)
                    # verify independently with forward kinematics
                    scene.kin_data.qpos[scene.arm_qpos_adr] = r.q
                    mujoco.mj_kinematics(scene.model, scene.kin_data)
                    sid = scene.site_id("fingertip")
                    assert np.linalg.norm(scene.kin_data.site_xpos[sid] - target) < 3e-4
                    z_axis = scene.kin_data.site_xmat[sid].reshape(3, 3)[:, 2]
                    assert np.dot(z_axis, u) > np.cos(3e-3)
    assert not failures, failures[:3]


def test_ik_palm_centre_position_only(scene):
    target = scene.object_centre + [0.0, 0.0, 0.25]
    r = solve_ik(scene, "palm_centre", target)
    assert r.success and r.position_error < 2e-4 and r.orientation_error == 0.0


def test_ik_reports_unreachable(scene):
    r = solve_ik(scene, "fingertip", [2.0, 0.0, 0.9], [1.0, 0.0, 0.0])
    assert not r.success
    assert "unreachable" in r.message and "mm" in r.message
    assert r.position_error > 0.5
    lo, hi = WAM_JOINT_LIMITS[:, 0], WAM_JOINT_LIMITS[:, 1]
    assert np.all(r.q >= lo) and np.all(r.q <= hi)


def test_ik_bad_input(scene):
    with pytest.raises(ValueError, match="unknown site"):
        solve_ik(scene, "nose", [0.5, 0, 0.9])
    with pytest.raises(ValueError, match="target_pos"):
        solve_ik(scene, "fingertip", [0.5, 0.9])
    with pytest.raises(ValueError, match="approach_dir"):
        solve_ik(scene, "fingertip", [0.5, 0, 0.9], [0, 0, 0])
