"""TaskGrasp-v0 (TaskGraspEnv): API conformance, determinism, pickling, errors, codebook files."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

from tactile_envs.envs.task_grasp import TaskGraspEnv, load_codebook_records
from tactile_envs.sim.grasp import GraspConfig

# a short grasp (hold 0.3 s, no disturbances) keeps the API tests fast; scoring is tested in
# tests/test_sim_grasp.py and the planner comparison in tests/test_grasp_planner.py
FAST = GraspConfig(approach_time=0.2, close_time_max=0.8, lift_time=0.3, hold_time=0.3)


def _env(**kw) -> TaskGraspEnv:
    kw.setdefault("mugs", ["mug_black"])
    kw.setdefault("grasp_config", FAST)
    kw.setdefault("disturbance_scale", 0.0)
    return TaskGraspEnv(**kw)


@pytest.fixture(scope="module")
def env():
    e = _env(render_mode="rgb_array", render_size=(160, 120))
    yield e
    e.close()


def test_default_codebook_and_spaces(env):
    rec = load_codebook_records(
        __import__("tactile_envs._paths", fromlist=["assets_dir"]).assets_dir()
        / "grasps"
        / "codebook.npz"
    )
    assert isinstance(env.action_space, gym.spaces.Discrete)
    assert env.action_space.n == rec.shape[0] >= 20
    obs, info = env.reset(seed=1)
    assert set(obs) == {"task", "object_dims", "handle_direction"}
    assert all(v.dtype == np.float32 for v in obs.values())
    assert obs in env.observation_space
    np.testing.assert_allclose(obs["object_dims"], [0.082, 0.082, 0.096], atol=1e-6)
    assert np.linalg.norm(obs["handle_direction"]) == pytest.approx(1.0, abs=1e-6)
    assert obs["task"].sum() == 1.0
    assert info["mug"] == "mug_black" and info["task"] in ("transportation", "delivery")


@pytest.mark.render
def test_gymnasium_and_sb3_check_env():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    e = _env(render_mode="rgb_array", render_size=(96, 72))
    check_env(e, skip_render_check=False)
    sb3_check_env(e, warn=True)
    e.close()


@pytest.mark.render
def test_step_returns_plain_types_and_reward_parts(env):
    env.reset(seed=3, options={"task": "delivery"})
    obs, reward, terminated, truncated, info = env.step(0)
    assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
    assert terminated is True and truncated is False
    assert type(info["is_success"]) is bool
    parts = {k: v for k, v in info.items() if k.startswith("reward_")}
    assert set(parts) == {"reward_lift", "reward_task", "reward_disturbance"}
    assert reward == pytest.approx(sum(parts.values()))
    assert info["executed_record"].shape == (25,)
    np.testing.assert_allclose(info["executed_record"][5:8], obs["object_dims"], atol=1e-6)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 1.0


@pytest.mark.determinism
def test_seeded_determinism():
    a, b = _env(mugs="novel"), _env(mugs="novel")
    for seed in (0, 7):
        oa, ia = a.reset(seed=seed)
        ob, ib = b.reset(seed=seed)
        assert ia == ib
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k])
        ra, rb = a.step(3), b.step(3)
        assert ra[1] == rb[1]
        np.testing.assert_array_equal(ra[4]["executed_record"], rb[4]["executed_record"])
    # different seeds give different episodes
    yaws = {a.reset(seed=s)[1]["yaw"] for s in range(4)}
    assert len(yaws) == 4
    a.close()
    b.close()


def test_pickle_round_trip_continues_identically(env):
    env.reset(seed=5, options={"task": "transportation"})
    clone = pickle.loads(pickle.dumps(env))
    assert clone._scenes == {} or all(hasattr(s, "model") for s in clone._scenes.values())
    r1 = env.step(1)
    r2 = clone.step(1)
    assert r1[1] == r2[1]
    np.testing.assert_array_equal(r1[4]["executed_record"], r2[4]["executed_record"])
    clone.close()


def test_reset_options_and_mug_pools():
    e = _env(mugs="procedural")
    obs, info = e.reset(seed=2)
    assert info["mug"] == "procedural"
    L, W, H = obs["object_dims"]
    assert 0.078 <= L <= 0.110 and 0.9 * L - 1e-3 <= W <= L + 1e-3 and 0.088 <= H <= 0.155
    obs, info = e.reset(seed=2, options={"mug": "Sushi", "task": "delivery", "yaw": 0.5})
    assert {k: info[k] for k in ("mug", "task", "yaw")} == {
        "mug": "mug_sushi",
        "task": "delivery",
        "yaw": 0.5,
    }
    assert set(info) == {"mug", "task", "yaw", "friction", "mass"}
    np.testing.assert_allclose(obs["handle_direction"], [np.cos(0.5), np.sin(0.5), 0.0], atol=1e-6)
    with pytest.raises(ValueError, match="unknown reset options"):
        e.reset(options={"colour": "red"})
    with pytest.raises(ValueError, match="unknown mug"):
        TaskGraspEnv(mugs=["teacup"])
    with pytest.raises(ValueError, match="tasks must be"):
        TaskGraspEnv(tasks=("pouring",))
    with pytest.raises(ValueError, match="action_type"):
        TaskGraspEnv(action_type="joint")
    with pytest.raises(ValueError, match="disturbance_scale"):
        TaskGraspEnv(disturbance_scale=-1.0)
    e.close()


def test_bad_actions_raise_clear_errors(env):
    with pytest.raises(RuntimeError, match="reset"):
        _env().step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="out of range"):
        env.step(env.action_space.n)
    with pytest.raises(ValueError, match="out of range"):
        env.step(-1)
    with pytest.raises(TypeError, match="integer indices"):
        env.step(1.5)
    env.step(0)
    with pytest.raises(RuntimeError, match="one grasp per episode"):
        env.step(0)
    raw = _env(action_type="raw")
    assert raw.action_space.shape == (14,)
    raw.reset(seed=0)
    with pytest.raises(ValueError, match="14 numbers"):
        raw.step(np.zeros(5, dtype=np.float32))
    a = raw.action_space.sample()
    a[0] = 5.0
    with pytest.raises(ValueError, match="outside the action space"):
        raw.step(a)
    a = raw.action_space.sample()
    a[3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        raw.step(a)
    a = (raw.action_space.low + raw.action_space.high) / 2
    a[10:14] = 0.0
    with pytest.raises(ValueError, match="quaternion"):
        raw.step(a)
    raw.close()


def test_malformed_codebook_files_raise_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        TaskGraspEnv(codebook=tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"this is not a zip file")
    with pytest.raises(ValueError, match="not a readable grasp codebook"):
        TaskGraspEnv(codebook=junk)
    from policies.som import load_grasp_dataset
    from tactile_envs._paths import assets_dir

    ds = assets_dir() / "grasps" / "dataset.npz"
    with pytest.raises(ValueError, match="is not a grasp codebook file"):
        TaskGraspEnv(codebook=ds)  # a dataset, not a codebook
    np.savez(tmp_path / "plain.npz", leaf_records=np.zeros((3, 25)))
    with pytest.raises(ValueError, match="not a grasp codebook file"):
        TaskGraspEnv(codebook=tmp_path / "plain.npz")
    with pytest.raises(ValueError, match=r"shape \(K >= 1, 25\)"):
        TaskGraspEnv(codebook=np.zeros((4, 24)))
    bad = load_grasp_dataset(ds).records[:3].copy()
    bad[1, 18:22] = 0.0  # zero quaternion
    with pytest.raises(ValueError, match="codebook grasp 1 is invalid"):
        TaskGraspEnv(codebook=bad)
    with pytest.raises(TypeError, match="codebook must be"):
        TaskGraspEnv(codebook=42)
    # an in-memory codebook of dataset records is accepted
    ok = TaskGraspEnv(codebook=load_grasp_dataset(ds).records[:7])
    assert ok.action_space.n == 7


def test_codebook_schema_version_is_checked(tmp_path):
    import json

    path = tmp_path / "future.npz"
    header = json.dumps({"kind": "tactile_envs.grasp_codebook", "schema_version": 99})
    np.savez(path, header=np.asarray(header), leaf_records=np.zeros((2, 25)))
    with pytest.raises(ValueError, match="schema_version 99"):
        TaskGraspEnv(codebook=path)


def test_codebook_records_out_of_range_are_refused():
    from policies.som import load_grasp_dataset
    from tactile_envs._paths import assets_dir

    records = load_grasp_dataset(assets_dir() / "grasps" / "dataset.npz").records
    TaskGraspEnv(codebook=records)  # every recorded grasp is in range
    bad = records[:4].copy()
    bad[2, 15] = 1e6  # hand_position x
    with pytest.raises(ValueError, match=r"codebook grasp 2 has hand_position .*1000000\.0.*-0\.3"):
        TaskGraspEnv(codebook=bad)
    bad = records[:4].copy()
    bad[0, 12] = 40.0  # finger velocity
    with pytest.raises(ValueError, match=r"codebook grasp 0 has finger_velocity .* to \[4, 4, 4\]"):
        TaskGraspEnv(codebook=bad)
    bad = records[:4].copy()
    bad[3, 5] = 3.0  # a 3 m mug
    with pytest.raises(ValueError, match="codebook grasp 3 has object_dims"):
        TaskGraspEnv(codebook=bad)
    bad = records[:4].copy()
    bad[1, 0:2] = 0.5
    with pytest.raises(ValueError, match=r"codebook grasp 1 has task code \[0\.5, 0\.5\]"):
        TaskGraspEnv(codebook=bad)


def test_disturbance_scale_is_bounded():
    with pytest.raises(ValueError, match=r"disturbance_scale must be in \[0, 100\].*1000000000\.0"):
        TaskGraspEnv(disturbance_scale=1e9)
    TaskGraspEnv(disturbance_scale=100.0)


def test_an_unstable_simulation_is_reported_as_a_failure(monkeypatch):
    import mujoco

    import tactile_envs.envs.task_grasp as tg

    real = tg.execute_grasp

    def blow_up(scene, *args, **kwargs):
        out = real(scene, *args, **kwargs)
        scene.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number += 1
        return out

    e = _env()
    e.reset(seed=0)
    _, reward, *_, info = e.step(0)
    assert info["simulation_unstable"] == ""
    monkeypatch.setattr(tg, "execute_grasp", blow_up)
    e.reset(seed=0)
    _, reward, term, _, info = e.step(0)
    assert info["simulation_unstable"] == "mjWARN_BADQACC x1"
    assert reward == 0.0 and not info["is_success"] and term
    assert info["reward_lift"] == info["reward_task"] == info["reward_disturbance"] == 0.0
    e.close()


def test_non_finite_yaw_is_refused_clearly():
    e = _env()
    with pytest.raises(ValueError, match=r"options\['yaw'\] must be finite, got nan"):
        e.reset(seed=0, options={"yaw": float("nan")})
    e.reset(seed=0)
    scene = e._scene(e._episode["mug"])
    with pytest.raises(ValueError, match="yaw must be a finite angle in radians, got nan"):
        scene.place_object(float("nan"))
    e.close()


def test_scene_and_object_caches_are_bounded(monkeypatch):
    from tactile_envs.sim.grasp_scene import GraspScene

    closed: list[int] = []
    real_close = GraspScene.close

    def spy(self):
        closed.append(id(self))
        return real_close(self)

    monkeypatch.setattr(GraspScene, "close", spy)
    e = _env(mugs="procedural", scene_cache_size=2)
    for i in range(4):
        e.reset(seed=i)  # a new procedural mug each time
        assert len(e._scenes) <= 2 and len(e._objects) <= 2
    assert len(set(closed)) == 2  # the two evicted scenes were closed
    # The current episode's scene is the most recent one: stepping still works.
    e.step(0)
    e.close()
    with pytest.raises(ValueError, match="scene_cache_size must be an integer >= 1"):
        _env(scene_cache_size=0)


def test_friction_and_mass_are_drawn_per_episode_and_reported():
    a, b = _env(), _env()
    seen = []
    for seed in (0, 1, 2):
        _, ia = a.reset(seed=seed)
        _, ib = b.reset(seed=seed)
        assert (ia["friction"], ia["mass"]) == (ib["friction"], ib["mass"])  # from np_random
        scene = a._scene(a._episode["mug"])
        assert 0.5 <= ia["friction"] <= 1.0
        assert 0.8 * scene.nominal_mass <= ia["mass"] <= 1.25 * scene.nominal_mass
        # set on the compiled model: the hand and mug collision geoms, and the mug body
        hand = sorted(scene.hand_geom_finger)
        np.testing.assert_allclose(scene.model.geom_friction[hand, 0], ia["friction"])
        assert scene.model.body_mass[scene.object_body_id] == pytest.approx(ia["mass"])
        seen.append(ia["friction"])
    assert len(set(seen)) == 3
    _, _, _, _, info = a.step(0)
    assert info["friction"] == ia["friction"] and info["mass"] == ia["mass"]
    assert type(info["force_closure"]) is bool and type(info["upright_ok"]) is bool
    assert type(info["epsilon"]) is float and type(info["max_tilt_deg"]) is float
    assert info["epsilon"] >= 0.0 and (info["epsilon"] > 0) == info["force_closure"]
    # a fixed value is a range with equal ends
    e = _env(friction_range=(0.7, 0.7), mass_range=(1.0, 1.0))
    _, info = e.reset(seed=4)
    scene = e._scene(e._episode["mug"])
    assert info["friction"] == 0.7 and info["mass"] == scene.nominal_mass
    for env in (a, b, e):
        env.close()


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"friction_range": (1.0, 0.5)}, ValueError, r"friction_range must be a \(low, high\)"),
        ({"friction_range": (0.0, 0.5)}, ValueError, "0 < low <= high <= 2"),
        ({"friction_range": (0.5, 2.5)}, ValueError, "0 < low <= high <= 2"),
        ({"friction_range": 0.5}, TypeError, "friction_range must be a"),
        ({"mass_range": (0.5, float("nan"))}, ValueError, "mass_range must be finite"),
        ({"mass_range": (0.5, 20.0)}, ValueError, "0 < low <= high <= 10"),
    ],
)
def test_bad_friction_and_mass_ranges_are_refused(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        TaskGraspEnv(**kwargs)


def test_wam_arm_option_reports_reachability():
    e = _env(arm="wam", tasks=("transportation",))
    _, info = e.reset(seed=0)
    assert e._scene(e._episode["mug"]).arm == "wam"
    _, reward, _, _, info = e.step(0)
    assert type(info["reachable"]) is bool and type(info["ik_error"]) is float
    if info["reachable"]:
        assert info["ik_error"] < 2e-3 and info["joint_limit_margin"] > 0.0
    else:
        assert reward == 0.0 and not info["is_success"]
    e.close()
    with pytest.raises(ValueError, match="arm must be one of"):
        _env(arm="ur5")
