"""Grasp physics: preshapes, execution and scoring, demonstrator replay (thesis Chapter 4)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from policies.grasping import collect_demonstrations, demonstration_trial
from tactile_envs.grasp_records import (
    grasp_from_record,
    grasp_record,
    preferred_approach,
    record_approach,
)
from tactile_envs.objects import grasp_mug, make_object
from tactile_envs.rotations import quat_to_mat
from tactile_envs.sim.grasp import GraspConfig, execute_grasp
from tactile_envs.sim.grasp_scene import build_grasp_scene
from tactile_envs.sim.hand import PRESHAPES

# shorter hold/disturbance for the scoring tests (the lift test stays > 4 cm)
FAST = GraspConfig(hold_time=0.5, disturbance_time=0.2)


@pytest.fixture(scope="module")
def black():
    mug = make_object("mug_black")
    scene = build_grasp_scene(mug)
    yield mug, scene
    scene.close()


def _settle_preshape(scene, name):
    pre = PRESHAPES[name]
    m, d = scene.model, scene.data
    mujoco.mj_resetData(m, d)
    scene.place_object(0.0)
    # hand in free space, 40 cm above the mug, palm down
    scene.set_palm_pose(np.array([0.5, 0.0, 1.25]), np.diag([1.0, -1.0, -1.0]), teleport=True)
    scene.set_hand_joints(pre.spread, pre.prox)
    for _ in range(250):
        mujoco.mj_step(m, d)
    p, r = scene.palm_pose()
    tips = {k: r.T @ (scene.site_position(f"f{k}_tip") - p) for k in (1, 2, 3)}
    return pre, scene.hand_joint_positions(), tips


@pytest.mark.parametrize("name", sorted(PRESHAPES))
def test_preshape_joint_angles_and_coupling(black, name):
    pre, q, _ = _settle_preshape(black[1], name)
    assert q["f1_spread"] == pytest.approx(pre.spread, abs=0.02)
    assert q["f2_spread"] == pytest.approx(pre.spread, abs=0.02)
    for k in (1, 2, 3):
        assert q[f"f{k}_prox"] == pytest.approx(pre.prox[k - 1], abs=0.02)
        assert q[f"f{k}_dist"] == pytest.approx(pre.prox[k - 1] / 3.0, abs=0.01)


def test_preshape_finger_configurations(black):
    scene = black[1]
    _, _, wrap = _settle_preshape(scene, "wrap")
    # spread 90 deg: F1 and F2 face each other across the palm (+-75 mm), F3 at -y
    assert wrap[1][0] == pytest.approx(0.075, abs=0.003)
    assert wrap[2][0] == pytest.approx(-0.075, abs=0.003)
    assert abs(wrap[1][1]) < 0.005 and abs(wrap[2][1]) < 0.005
    assert wrap[3][1] == pytest.approx(-0.05, abs=0.003)
    # fully open: every tip 125-130 mm out along the palm normal
    for k in (1, 2, 3):
        assert 0.120 < wrap[k][2] < 0.135
    _, _, tft = _settle_preshape(scene, "two_finger_thumb")
    # spread 180 deg: F1, F2 beside F3, all curled the same way (same y, x = +-25 mm)
    assert tft[1][1] == pytest.approx(tft[3][1], abs=0.005)
    assert tft[2][1] == pytest.approx(tft[3][1], abs=0.005)
    assert sorted([tft[1][0], tft[2][0]]) == pytest.approx([-0.025, 0.025], abs=0.004)
    assert tft[3][2] < 0.09  # half closed: tips well short of the open 125 mm
    _, _, ball = _settle_preshape(scene, "ball")
    _, _, disk = _settle_preshape(scene, "disk")
    ang = sorted(math.degrees(math.atan2(t[1], t[0])) % 360 for t in ball.values())
    gaps = np.diff(ang + [ang[0] + 360])
    assert gaps.min() > 100.0  # three fingers spread round the palm axis
    for k in (1, 2, 3):  # the half-closed disk pose brings every tip nearer the palm axis
        assert np.hypot(*disk[k][:2]) < np.hypot(*ball[k][:2]) - 0.01


def test_record_round_trip_and_approach():
    rng = np.random.default_rng(3)
    mug = make_object("mug_black")
    for task in ("delivery", "transportation"):
        _, g = demonstration_trial(mug, task, rng)
        rec = grasp_record(task, mug.dims, g, (0.1, 0.2, 0.3))
        assert rec.shape == (25,)
        back = grasp_from_record(rec)
        for key in ("joint_init", "finger_velocity", "hand_position"):
            np.testing.assert_allclose(back[key], g[key])
        assert back["finger_velocity"][2] < back["finger_velocity"][0]  # the thumb is slower
        r = quat_to_mat(back["hand_quaternion"])
        np.testing.assert_allclose(rec[2:5], record_approach(task, r))
    h = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(preferred_approach("delivery", h), h)
    np.testing.assert_allclose(preferred_approach("transportation", h), -h)


def test_demonstrated_grasp_replays_identically(black):
    mug, _ = black
    recs, stats = collect_demonstrations(mug, "delivery", 1, seed=5, config=FAST)
    assert len(recs) == 1 and stats["successes"] == 1
    scene = build_grasp_scene(mug)  # a fresh model: replay does not depend on cached state
    out1 = execute_grasp(scene, recs[0], "delivery", yaw=stats["yaws"][0], config=FAST)
    out2 = execute_grasp(scene, recs[0], "delivery", yaw=stats["yaws"][0], config=FAST)
    assert out1.success and out2.success
    assert out1.lift_height > 0.04
    np.testing.assert_allclose(out1.strain_gauge, recs[0][22:25], atol=1e-9)
    np.testing.assert_array_equal(out1.strain_gauge, out2.strain_gauge)
    assert out1.lift_height == out2.lift_height


def test_scoring_detects_misses_and_broken_task_rules(black):
    mug, scene = black
    recs, stats = collect_demonstrations(mug, "delivery", 1, seed=13, config=FAST)
    g, yaw = grasp_from_record(recs[0]), stats["yaws"][0]
    good = execute_grasp(scene, g, "delivery", yaw=yaw, config=FAST)
    assert good.lifted and good.task_ok and good.approach_ok
    # the same side grasp scored for transportation: not a top approach
    wrong_task = execute_grasp(scene, g, "transportation", yaw=yaw, config=FAST)
    assert not wrong_task.approach_ok and not wrong_task.task_ok and not wrong_task.success
    # the same grasp 25 cm to the side closes on air: nothing lifted
    miss = dict(g, hand_position=g["hand_position"] + np.array([0.0, 0.25, 0.0]))
    out = execute_grasp(scene, miss, "delivery", yaw=yaw, config=FAST)
    assert not out.lifted and not out.success and out.lift_height < 0.01
    # rotate the mug by 180 deg: the hand now reaches in from the handle side and touches it
    flipped = execute_grasp(scene, g, "delivery", yaw=yaw + math.pi, config=FAST)
    assert flipped.handle_contact and not flipped.task_ok


def test_bad_grasp_inputs_raise_clear_errors(black):
    _, scene = black
    with pytest.raises(ValueError, match="25-number record psi or 14 raw numbers"):
        grasp_from_record(np.zeros(7))
    raw = np.r_[PRESHAPES["ball"].joint_init, 2.0, 2.0, 1.6, 0, 0, 0.1, 0, 0, 0, 0]
    with pytest.raises(ValueError, match="hand_quaternion must be non-zero"):
        grasp_from_record(raw)
    raw[-4] = 1.0
    bad = raw.copy()
    bad[5] = -1.0
    with pytest.raises(ValueError, match="finger_velocity"):
        grasp_from_record(bad)
    bad = raw.copy()
    bad[0] = 4.0
    with pytest.raises(ValueError, match="joint_init"):
        grasp_from_record(bad)
    with pytest.raises(ValueError, match="NaN"):
        grasp_from_record(np.r_[raw[:-1], np.nan])
    with pytest.raises(ValueError, match="task must be one of"):
        execute_grasp(scene, raw, "pouring")
    with pytest.raises(ValueError, match="hold_time"):
        GraspConfig(hold_time=-1.0)
    with pytest.raises(ValueError, match="n_wall"):
        build_grasp_scene(make_object("mug_black"), n_wall=3)


#: Strain-gauge agreement (N m) of a replayed demonstration with the one recorded in the shipped
#: dataset, on another machine. The replay is a contact simulation of thousands of steps: the
#: last bits of its inputs (the arm's IK through BLAS, NumPy's and libm's vector loops) grow to
#: 4e-8 (measured between OpenBLAS's Haswell, Sandybridge and Prescott kernels, with and without
#: NumPy's AVX-512 loops and glibc's FMA/AVX2 libm). 1e-6 is 25 times that, and 14-65 times
#: less than the 1.4e-5 - 6.5e-5 that turning the mug by 1e-4 rad (4 um at its wall) makes.
REPLAY_STRAIN_ATOL = 1e-6


@pytest.mark.determinism
def test_shipped_demonstrations_replay_as_recorded():
    from policies.som import load_grasp_dataset
    from tactile_envs._paths import assets_dir
    from tactile_envs.sim.grasp import DEFAULT_GRASP_CONFIG

    ds = load_grasp_dataset(assets_dir() / "grasps" / "dataset.npz")
    assert len(ds.metadata["yaws"]) == len(ds)
    cfg = GraspConfig(**ds.metadata["grasp_config"])
    assert cfg == DEFAULT_GRASP_CONFIG  # the shipped data was scored as the env scores
    rng = np.random.default_rng(0)
    for i in rng.choice(len(ds), size=2, replace=False):
        rec, name, yaw = ds.records[i], ds.object_names[i], ds.metadata["yaws"][i]
        task = ("transportation", "delivery")[int(np.argmax(rec[:2]))]
        scene = build_grasp_scene(grasp_mug(str(name)))
        out = execute_grasp(scene, rec, task, yaw=yaw, config=cfg)
        # recorded before the upright test: each still lifts, keeps the task and resists every
        # push; success now also needs the mug upright (some side grasps tilt it 20-25 deg)
        assert out.lifted and out.task_ok and out.disturbance_resisted.all(), (name, task)
        assert out.success == out.upright_ok
        np.testing.assert_allclose(out.strain_gauge, rec[22:25], rtol=0, atol=REPLAY_STRAIN_ATOL)
        scene.close()
