"""Honest grasp physics: held-grasp quality, friction and mass on the compiled model, the upright
test and untrustworthy simulations (tactile_envs.sim.grasp / grasp_scene)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from policies.grasping import collect_demonstrations
from tactile_envs.objects import make_object
from tactile_envs.sim.grasp import GraspConfig, execute_grasp, with_config
from tactile_envs.sim.grasp_quality import ferrari_canny
from tactile_envs.sim.grasp_scene import build_grasp_scene

FAST = GraspConfig(hold_time=0.5, disturbance_time=0.2)


@pytest.fixture(scope="module")
def demo():
    """The black mug's scene and one demonstrated grasp per task (record, yaw)."""
    mug = make_object("mug_black")
    scene = build_grasp_scene(mug)
    grasps = {}
    for task in ("delivery", "transportation"):
        recs, stats = collect_demonstrations(mug, task, 1, seed=5, config=FAST)
        grasps[task] = (recs[0], stats["yaws"][0])
    yield mug, scene, grasps
    scene.set_contact_friction(1.0)
    scene.close()


@pytest.fixture
def held_delivery(demo):
    """The demonstrated delivery grasp executed at friction 1.0, the scene left in the held state:
    (scene, record, yaw, outcome)."""
    _, scene, grasps = demo
    scene.set_contact_friction(1.0)
    rec, yaw = grasps["delivery"]
    return scene, rec, yaw, execute_grasp(scene, rec, "delivery", yaw=yaw, config=FAST)


def test_held_grasp_quality_is_that_of_the_simulated_contacts(held_delivery):
    scene, rec, yaw, out = held_delivery
    assert out.success and out.force_closure and out.epsilon > 0.01 and out.n_contacts >= 4
    # the scene is left in the held state: recompute from its contacts directly
    p, n, mu = scene.hand_object_contacts()
    assert len(p) == out.n_contacts
    np.testing.assert_allclose(mu, 1.0)
    q = ferrari_canny(p, n, mu, scene.object_com(), torque_length=scene.object_radius)
    assert q.epsilon == pytest.approx(out.epsilon, rel=1e-9)
    # inward normals: each points from the contact towards the mug's axis
    radial = scene.object_com() - p
    radial[:, 2] = 0.0
    assert np.all(np.sum(n * radial, axis=1) > 0)
    # a grasp that closes on air: no contact, no closure
    miss = np.array(rec, dtype=float)
    miss[16] += 0.25  # hand_position y (record columns 15-17)
    out = execute_grasp(scene, miss, "delivery", yaw=yaw, config=FAST)
    assert not out.lifted and not out.force_closure and out.epsilon == 0.0 and out.n_contacts == 0


def test_contact_friction_is_set_on_the_model_and_less_friction_holds_less(demo):
    _, scene, grasps = demo
    rec, yaw = grasps["transportation"]
    resisted = {}
    for mu in (1.0, 0.3):
        scene.set_contact_friction(mu)
        out = execute_grasp(scene, rec, "transportation", yaw=yaw, config=FAST)
        assert out.friction == mu
        resisted[mu] = int(out.disturbance_resisted.sum()) if out.lifted else 0
        if out.n_contacts:
            np.testing.assert_allclose(scene.hand_object_contacts()[2], mu)
    # a top grasp held by friction alone: all six pushes resisted at 1.0, not at 0.3
    assert resisted[1.0] == 6 and resisted[0.3] < 6
    scene.set_contact_friction(1.0)
    with pytest.raises(ValueError, match=r"contact friction must be in \(0, 5\], got -1"):
        scene.set_contact_friction(-1.0)


def test_object_mass_scales_the_weight_on_the_table(demo):
    mug = demo[0]
    scene = build_grasp_scene(mug)
    m, d = scene.model, scene.data
    inertia0 = m.body_inertia[scene.object_body_id].copy()
    for k in (1.0, 1.5):
        scene.set_object_mass(k * scene.nominal_mass)
        assert scene.mass == pytest.approx(k * scene.nominal_mass)
        np.testing.assert_allclose(m.body_inertia[scene.object_body_id], k * inertia0)
        mujoco.mj_resetData(m, d)
        scene.place_object(0.0)
        scene.set_palm_pose(np.array([0.5, 0.0, 1.3]), np.diag([1.0, -1.0, -1.0]), teleport=True)
        for _ in range(300):
            mujoco.mj_step(m, d)
        # the table carries the mug's weight: total normal force of the mug-table contacts
        f6, total = np.zeros(6), 0.0
        for i in range(d.ncon):
            g = {int(d.contact[i].geom1), int(d.contact[i].geom2)}
            if g & set(scene.part_of_geom) and not g & set(scene.hand_geom_finger):
                mujoco.mj_contactForce(m, d, i, f6)
                total += f6[0]
        assert total == pytest.approx(scene.mass * 9.81, rel=0.02)
    with pytest.raises(ValueError, match="object mass must be a positive number of kg"):
        scene.set_object_mass(0.0)
    scene.close()


def test_tilt_is_tracked_through_the_hold_and_limits_success(held_delivery):
    scene, rec, yaw, out = held_delivery
    assert out.success and out.upright_ok and 0.0 < out.max_tilt_deg < 20.0
    _, r = scene.object_pose()  # the held state: its tilt is one of those tracked
    assert np.degrees(np.arccos(r[2, 2])) <= out.max_tilt_deg + 1e-9
    strict = with_config(FAST, delivery_tilt_limit_deg=0.5 * out.max_tilt_deg)
    out2 = execute_grasp(scene, rec, "delivery", yaw=yaw, config=strict)
    assert out2.max_tilt_deg == out.max_tilt_deg  # same physics, stricter rule
    assert out2.lifted and out2.task_ok and not out2.upright_ok and not out2.success
    assert strict.tilt_limit_deg("delivery") == 0.5 * out.max_tilt_deg
    assert FAST.tilt_limit_deg("transportation") == 15.0
    with pytest.raises(ValueError, match="delivery_tilt_limit_deg"):
        GraspConfig(delivery_tilt_limit_deg=200.0)


def test_untrustworthy_simulations_fail_and_say_why(demo):
    mug, _, grasps = demo
    rec, yaw = grasps["delivery"]
    # an absurd timestep: the state diverges (MuJoCo's bad-qacc reset)
    scene = build_grasp_scene(mug)
    scene.model.opt.timestep = 0.2
    out = execute_grasp(scene, rec, "delivery", yaw=yaw, config=FAST)
    assert "mjWARN_BADQACC" in out.simulation_unstable and not out.success
    scene.close()
    # a massless mug: singular inertia
    scene = build_grasp_scene(mug)
    scene.model.body_mass[scene.object_body_id] = 0.0
    scene.model.body_inertia[scene.object_body_id] = 0.0
    out = execute_grasp(scene, rec, "delivery", yaw=yaw, config=FAST)
    assert "mjWARN_INERTIA" in out.simulation_unstable and not out.success
    scene.close()
    # too little memory for the contacts: MuJoCo's stack overflows mid-trial (an error, caught)
    scene = build_grasp_scene(mug, memory="40K")
    out = execute_grasp(scene, rec, "delivery", yaw=yaw, config=FAST)
    assert out.simulation_unstable.startswith("MuJoCo error: mj_stackAlloc") and not out.success
    scene.close()
    with pytest.raises(ValueError, match="memory must be a size such as '64M'"):
        build_grasp_scene(mug, memory="lots")


@pytest.fixture(scope="module")
def wam_scene(demo):
    scene = build_grasp_scene(demo[0], arm="wam")
    yield scene
    scene.close()


def test_the_wam_executes_a_reachable_grasp_along_its_ik_path(demo, wam_scene):
    _, floating, grasps = demo
    rec, yaw = grasps["transportation"]
    out = execute_grasp(wam_scene, rec, "transportation", yaw=yaw, config=FAST)
    info = out.info
    assert info["reachable"] and info["reach_message"] == ""
    assert info["ik_error"] < 2e-3 and 0.0 < info["joint_limit_margin"] < 3.0
    assert out.success and out.lifted and out.force_closure
    # the arm really carries the hand: its joints moved from the pre-grasp posture to the lift
    q_lift = wam_scene.arm_q
    res = wam_scene.solve_palm_ik(*wam_scene.palm_pose(), q0=q_lift)
    assert res.success and np.max(np.abs(res.q - q_lift)) < 0.05
    # the floating wrist has no arm: no joints, infinite joint-limit margin
    out_f = execute_grasp(floating, rec, "transportation", yaw=yaw, config=FAST)
    assert out_f.info["reachable"] and np.isinf(out_f.info["joint_limit_margin"])
    with pytest.raises(ValueError, match="has no arm"):
        floating.arm_q  # noqa: B018


def test_an_unreachable_grasp_fails_and_says_why(demo, wam_scene):
    _, _, grasps = demo
    rec, yaw = grasps["transportation"]
    far = np.array(rec, dtype=float)
    far[15:18] = [0.3, 0.3, 0.3]  # 52 cm beside and above the mug: beyond the arm
    out = execute_grasp(wam_scene, far, "transportation", yaw=yaw, config=FAST)
    assert not out.info["reachable"] and not out.success and out.sim_time == 0.0
    assert "out of the WAM's reach" in out.info["reach_message"]
    assert out.info["ik_error"] > 2e-3 or "table" in out.info["reach_message"]
    with pytest.raises(ValueError, match=r"arm must be one of \('wam', 'floating'\)"):
        build_grasp_scene(demo[0], arm="ur5")
