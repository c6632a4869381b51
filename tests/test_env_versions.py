"""The registered versions: ``-v1`` today's envs, ``-v0`` the first release's ids
(tactile_envs.env_versions), and the checkpoints' manifests that name them."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tactile_envs
from tactile_envs.env_versions import (
    TASK_GRASP_V0_KWARGS,
    TOUCH_THEN_GRASP_V0_KWARGS,
    V0_DIFFERENCES,
    V0_KWARGS,
)

REPO = Path(__file__).resolve().parent.parent
EXPLORATION = "tactile_envs.envs.tactile_exploration:TactileExplorationEnv"
EXPLORATION_VECTOR = "tactile_envs.envs.tactile_exploration_vector:TactileExplorationVectorEnv"
TASK_GRASP = "tactile_envs.envs.task_grasp:TaskGraspEnv"
TOUCH_THEN_GRASP = "tactile_envs.envs.touch_then_grasp:TouchThenGraspEnv"
SMALL = {"object": "sphere", "R": 12, "K": 8, "touch_budget": 2}


def _ours(caught: list[warnings.WarningMessage]) -> list[str]:
    """The messages of the deprecations this package emits (not Gymnasium's own)."""
    return [
        str(w.message)
        for w in caught
        if issubclass(w.category, DeprecationWarning) and "is out of date" not in str(w.message)
    ]


def _make(env_id: str, **kwargs) -> tuple[gym.Env, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(env_id, **kwargs)
    return env, _ours(caught)


def test_every_id_is_registered_with_its_entry_points_and_limits() -> None:
    assert tactile_envs.LATEST_ENV_IDS == (
        "TactileExploration-v1",
        "TaskGrasp-v1",
        "TouchThenGrasp-v1",
    )
    assert tactile_envs.ENV_IDS == (*tactile_envs.LATEST_ENV_IDS, *V0_KWARGS)
    expected = {
        # id: (entry point, vector entry point, max_episode_steps)
        "TactileExploration-v1": (EXPLORATION, EXPLORATION_VECTOR, 50),
        "TaskGrasp-v1": (TASK_GRASP, None, None),
        "TouchThenGrasp-v1": (TOUCH_THEN_GRASP, None, None),
        "TactileExploration-v0": (
            "tactile_envs.env_versions:tactile_exploration_v0",
            "tactile_envs.env_versions:tactile_exploration_vector_v0",
            50,
        ),
        "TaskGrasp-v0": (TASK_GRASP, None, None),
        "TouchThenGrasp-v0": ("tactile_envs.env_versions:touch_then_grasp_v0", None, None),
    }
    assert set(expected) == set(tactile_envs.ENV_IDS)
    for env_id, (entry, vector, steps) in expected.items():
        spec = gym.spec(env_id)
        assert (spec.entry_point, spec.vector_entry_point, spec.max_episode_steps) == (
            entry,
            vector,
            steps,
        ), env_id
        assert spec.kwargs == V0_KWARGS.get(env_id, {}), env_id  # -v1: the class defaults
        json.loads(spec.to_json())  # plain data: datasets and loggers can store the spec
    assert gym.spec("TaskGrasp-v0").kwargs == {
        "codebook": "thesis",
        "arm": "floating",
        "handle_azimuth_range": None,
        "adapt_grasps": False,
        "friction_range": (1.0, 1.0),
        "mass_range": (1.0, 1.0),
        "grasp_config": {"transportation_tilt_limit_deg": 180.0, "delivery_tilt_limit_deg": 180.0},
        "fingertip_radius": 0.0,  # zero-radius ray touches
    }
    # what TouchThenGraspEnv has kwargs for (it has no friction_range or mass_range)
    assert TOUCH_THEN_GRASP_V0_KWARGS == {
        k: v for k, v in TASK_GRASP_V0_KWARGS.items() if k not in ("friction_range", "mass_range")
    }


def test_exploration_v0_is_v1_and_warns_naming_the_differences() -> None:
    from tactile_envs.envs.tactile_exploration import TactileExplorationEnv

    v1, ours1 = _make("TactileExploration-v1", **SMALL)
    v0, ours0 = _make("TactileExploration-v0", **SMALL)
    try:
        assert ours1 == []
        assert len(ours0) == 1 and V0_DIFFERENCES["TactileExploration-v0"] in ours0[0]  # in colour
        assert "'last_touch'" in ours0[0] and "TactileExploration-v1" in ours0[0]
        assert type(v0.unwrapped) is type(v1.unwrapped) is TactileExplorationEnv
        assert v0.spec.max_episode_steps == v1.spec.max_episode_steps == 50
        obs1, _ = v1.reset(seed=3)
        obs0, _ = v0.reset(seed=3)
        assert obs0.keys() == obs1.keys()
        for key in obs1:
            np.testing.assert_array_equal(obs0[key], obs1[key])
        with pytest.warns(DeprecationWarning, match="TactileExploration-v1"):
            gym.make("TactileExploration-v0", render_mode="rgb_array", **SMALL).close()
    finally:
        v0.close()
        v1.close()
    with pytest.warns(DeprecationWarning, match="'last_touch'"):
        vec = gym.make_vec("TactileExploration-v0", num_envs=2, **SMALL)
    try:
        assert vec.num_envs == 2 and vec.max_episode_steps == 50
        vec.reset(seed=0)
    finally:
        vec.close()


def test_task_grasp_v0_is_the_first_release_and_v1_today() -> None:
    from tactile_envs.envs.task_grasp import TaskGraspEnv

    v1, ours1 = _make("TaskGrasp-v1", mugs="mug_black")
    v0, ours0 = _make("TaskGrasp-v0", mugs="mug_black")
    try:
        assert ours1 == ours0 == []  # v0's settings are kwargs (Gymnasium says it is out of date)
        e1, e0 = v1.unwrapped, v0.unwrapped
        assert isinstance(e1, TaskGraspEnv) and isinstance(e0, TaskGraspEnv)
        assert (e1.arm, e1.adapt_grasps, e1.handle_azimuth_range) == ("wam", True, (30.0, 120.0))
        assert (e0.arm, e0.adapt_grasps, e0.handle_azimuth_range) == ("floating", False, None)
        thesis = TaskGraspEnv(mugs="mug_black", codebook="thesis").codebook_records
        np.testing.assert_array_equal(e0.codebook_records, thesis)
        assert e1.codebook_records.shape != thesis.shape  # the mug families' codebook
        assert e0.friction_range == e0.mass_range == (1.0, 1.0)
        assert e0.grasp_config.tilt_limit_deg("delivery") == 180.0  # no upright test
        assert e1.grasp_config.tilt_limit_deg("delivery") == 20.0
        assert e0.grasp_config.disturbance_scale == e1.grasp_config.disturbance_scale == 2.0
        _, info = v0.reset(seed=2)
        assert info["friction"] == 1.0 and info["mass"] == pytest.approx(
            e0._scene(info["mug"]).nominal_mass
        )
        obs, _ = v1.reset(seed=2)
        assert obs in v1.observation_space
    finally:
        v0.close()
        v1.close()
    # a kwarg given to make overrides the registered one; a mapping is a GraspConfig's fields
    e, _ = _make("TaskGrasp-v0", mugs="mug_black", arm="wam", grasp_config={"hold_time": 0.3})
    try:
        assert e.unwrapped.arm == "wam" and e.unwrapped.grasp_config.hold_time == 0.3
        assert e.unwrapped.grasp_config.tilt_limit_deg("transportation") == 15.0
    finally:
        e.close()
    with pytest.raises(ValueError, match=r"\['hold_s'\] are not GraspConfig fields"):
        TaskGraspEnv(mugs="mug_black", grasp_config={"hold_s": 1.0})


def test_touch_then_grasp_v0_registers_its_kwargs_and_warns_about_the_rest() -> None:
    from tactile_envs.envs.touch_then_grasp import TouchThenGraspEnv

    v1, ours1 = _make("TouchThenGrasp-v1", mugs="mug_sushi", K=4)
    v0, ours0 = _make("TouchThenGrasp-v0", mugs="mug_sushi", K=4)
    try:
        assert ours1 == []
        assert len(ours0) == 1 and V0_DIFFERENCES["TouchThenGrasp-v0"] in ours0[0]  # in colour
        assert "initial touches" in ours0[0] and "TouchThenGrasp-v1" in ours0[0]
        assert type(v0.unwrapped) is type(v1.unwrapped) is TouchThenGraspEnv
        g0, g1 = v0.unwrapped.grasp_env, v1.unwrapped.grasp_env
        assert (g0.arm, g0.adapt_grasps, g0.handle_azimuth_range) == ("floating", False, None)
        assert (g1.arm, g1.adapt_grasps) == ("wam", True)
        assert g0.grasp_config.tilt_limit_deg("transportation") == 180.0
        assert v0.action_space == gym.spaces.Discrete(5) == v1.action_space
        assert g0.codebook_records.shape != g1.codebook_records.shape
    finally:
        v0.close()
        v1.close()


def test_checkpoint_manifests_name_a_v0_id_and_load_under_any_version(tmp_path: Path) -> None:
    from policies.learned import LearnedGraspPlanner, read_manifest

    for path in sorted((REPO / "assets" / "checkpoints").glob("*.zip")):
        manifest = read_manifest(path)
        assert manifest["env_id"] in V0_KWARGS, path.name  # trained before -v1 existed
        parent = manifest.get("init_from") or {}
        if "env_kwargs" in parent:  # a parent record with its settings names its env too
            assert parent["env_id"] == manifest["env_id"]
    shipped = REPO / "assets" / "checkpoints" / "taskgrasp_ppo.zip"
    manifest = read_manifest(shipped)
    planner = LearnedGraspPlanner.load(shipped)
    try:
        assert planner.env.action_space.n == 203  # the thesis codebook of the manifest
    finally:
        planner.close()
    for env_id, kwargs in (("TaskGrasp-v0", {}), ("TaskGrasp-v1", {"codebook": "thesis"})):
        # TaskGrasp-v0's registered codebook is the thesis one: the manifest need not name it
        copy = tmp_path / env_id / "tg.zip"
        copy.parent.mkdir()
        shutil.copyfile(shipped, copy)
        copy.with_suffix(".json").write_text(
            json.dumps({**manifest, "env_id": env_id, "env_kwargs": {"mugs": "training", **kwargs}})
        )
        planner = LearnedGraspPlanner.load(copy)
        try:
            assert planner.env.action_space.n == 203, env_id
        finally:
            planner.close()
    bad = tmp_path / "bad" / "tg.zip"
    bad.parent.mkdir()
    shutil.copyfile(shipped, bad)
    bad.with_suffix(".json").write_text(json.dumps({**manifest, "env_id": "TaskGrasp-v7"}))
    with pytest.raises(ValueError, match="'TaskGrasp-v7', not TaskGrasp-v0 or TaskGrasp-v1"):
        LearnedGraspPlanner.load(bad)
