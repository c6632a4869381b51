"""TaskGrasp-v0 on family mugs: mugs='suite:train' / 'suite:test', options, determinism."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.objects import grasp_mugs
from tactile_envs.objects import mug_families as F
from tactile_envs.sim.grasp import GraspConfig

FAST = GraspConfig(approach_time=0.2, close_time_max=0.8, lift_time=0.3, hold_time=0.3)


_BUILT: dict[int, F.FamilyMugObject] = {}


@pytest.fixture(autouse=True)
def coarse_family_mugs(monkeypatch):
    """Family mugs on a 2 mm grid (the split and attributes do not depend on the mesh)."""
    built = _BUILT

    def coarse(i: int) -> F.FamilyMugObject:
        if i not in built:
            params = F.family_mug_parameters(i)
            built[i] = F.make_family_mug(params, spacing=0.002, max_faces=None, n_points=200)
        return built[i]

    monkeypatch.setattr(grasp_mugs, "family_mug", coarse)


def _env(**kw) -> TaskGraspEnv:
    kw.setdefault("grasp_config", FAST)
    kw.setdefault("disturbance_scale", 0.0)
    return TaskGraspEnv(**kw)


def test_suite_splits_draw_their_own_ids_deterministically() -> None:
    train = _env(mugs="suite:train", scene_cache_size=2)
    drawn = []
    for seed in range(3):
        obs, info = train.reset(seed=seed)
        i = int(info["mug"].split(":")[1])
        assert i in F.mug_suite_ids("train")
        p = F.family_mug_parameters(i)
        np.testing.assert_allclose(obs["object_dims"], (p["length"], p["width"], p["height"]))
        drawn.append(info["mug"])
    assert len(set(drawn)) == 3
    again = _env(mugs="suite:train")
    assert [again.reset(seed=s)[1]["mug"] for s in range(3)] == drawn
    test = _env(mugs="suite:test")
    _, info = test.reset(seed=0)
    assert int(info["mug"].split(":")[1]) in F.mug_suite_ids("test")
    # one grasp on a family mug runs and returns plain types
    obs, reward, terminated, truncated, info = train.step(0)
    assert isinstance(reward, float) and terminated is True and truncated is False
    assert info["mug"] == drawn[-1] and isinstance(info["is_success"], bool)
    clone = pickle.loads(pickle.dumps(train))
    assert clone.mug_pool == train.mug_pool
    for e in (train, again, test, clone):
        e.close()


def test_suite_mug_options_and_errors() -> None:
    env = _env(mugs="suite:val")
    obs, info = env.reset(seed=1, options={"mug": "suite:9001", "yaw": 0.0})
    assert info["mug"] == "suite:9001"
    np.testing.assert_allclose(obs["handle_direction"], [1.0, 0.0, 0.0], atol=1e-7)
    with pytest.raises(ValueError, match="not one mug"):
        env.reset(options={"mug": "suite:test"})
    with pytest.raises(ValueError, match="unknown mug suite split"):
        TaskGraspEnv(mugs="suite:holdout")
    with pytest.raises(ValueError, match="not in split 'train'"):
        TaskGraspEnv(mugs="suite:train:9001")
    with pytest.raises(ValueError, match="unknown mug"):
        TaskGraspEnv(mugs=["teacup"])
    with pytest.raises(FileNotFoundError, match="does not exist"):
        TaskGraspEnv(mugs="no_such_mug.stl")
    env.close()


def test_check_env_on_family_mugs() -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = _env(mugs="suite:9001")  # one mug: check_env resets many times
    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)
    env.close()
