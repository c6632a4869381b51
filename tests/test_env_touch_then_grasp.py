"""TouchThenGrasp-v0 and TaskGrasp-v0's perception="tactile": API, determinism, pickling."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

import tactile_envs
from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.envs.touch_then_grasp import TouchThenGraspEnv
from tactile_envs.grasp_adaptation import adapt_grasp_record
from tactile_envs.grasp_query import codebook_choice
from tactile_envs.grasp_records import (
    FIELD_SLICES,
    KINEMATICS_FIELDS,
    TASK_NAMES,
    field_columns,
)
from tactile_envs.sim.grasp import GraspConfig

FAST = GraspConfig(approach_time=0.2, close_time_max=0.8, lift_time=0.3, hold_time=0.3)
PERCEPTION_KEYS = {
    "estimated_dims",
    "true_dims",
    "dims_error_mm",
    "handle_angle_error_deg",
    "n_touches",
}


def _env(**kw) -> TouchThenGraspEnv:
    kw.setdefault("mugs", "mug_sushi")
    kw.setdefault("grasp_config", FAST)
    kw.setdefault("disturbance_scale", 0.0)
    kw.setdefault("K", 8)
    kw.setdefault("touch_budget", 3)
    return TouchThenGraspEnv(**kw)


@pytest.fixture(scope="module")
def env():
    e = _env()
    yield e
    e.close()


def test_registered():
    assert "TouchThenGrasp-v0" in tactile_envs.ENV_IDS
    e = gym.make("TouchThenGrasp-v0", mugs="mug_sushi", K=4)
    assert isinstance(e.unwrapped, TouchThenGraspEnv)
    assert e.action_space == gym.spaces.Discrete(5)


def test_touch_costs_and_the_grasp_action_terminates(env):
    obs, info = env.reset(seed=4)
    assert obs in env.observation_space
    assert PERCEPTION_KEYS <= set(info) and info["touches_taken"] == 0
    n0 = info["n_touches"]
    obs, reward, term, trunc, info = env.step(0)
    assert (reward, term, trunc) == (-0.01, False, False)
    assert type(reward) is float and type(term) is bool
    assert info["n_touches"] == n0 + 1 and info["touches_taken"] == 1
    assert obs["touch_count"][0] == 1.0 and obs["last_touch"].sum() == 1
    expected = env.grasp_choice()
    est = env.perception.estimate()
    obs, reward, term, trunc, info = env.step(env.K)
    assert term is True and trunc is False
    assert info["grasp_index"] == expected and "is_success" in info
    # the grasp was fitted to what touch found, not to the true mug
    fitted = adapt_grasp_record(
        env.codebook_records[expected],
        np.asarray(est.dims, dtype=np.float32).astype(float),
        np.asarray(est.handle_direction, dtype=np.float32).astype(float),
    )
    cols = field_columns(KINEMATICS_FIELDS)
    np.testing.assert_allclose(info["executed_record"][cols], fitted[cols], atol=1e-6)
    parts = info["reward_lift"] + info["reward_task"] + info["reward_disturbance"]
    assert reward == pytest.approx(parts)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_spent_budget_forces_the_grasp():
    e = _env(touch_budget=1)
    e.reset(seed=0)
    _, reward, term, _, info = e.step(1)
    assert term is True and "is_success" in info
    parts = info["reward_lift"] + info["reward_task"] + info["reward_disturbance"]
    assert reward == pytest.approx(parts - 0.01)
    e.close()


def test_seeding_is_deterministic_and_pickling_keeps_the_episode(env):
    other = _env()
    a, _ = env.reset(seed=11)
    b, _ = other.reset(seed=11)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    env.step(2)
    copy = pickle.loads(pickle.dumps(env))
    o1, r1, t1, _, i1 = env.step(3)
    o2, r2, t2, _, i2 = copy.step(3)
    for key in o1:
        np.testing.assert_array_equal(o1[key], o2[key])
    assert (r1, t1, i1["n_touches"]) == (r2, t2, i2["n_touches"])
    other.close()
    copy.close()


def test_gymnasium_and_sb3_check_env():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    e = _env(touch_budget=2)
    check_env(e, skip_render_check=True)
    with pytest.warns(UserWarning, match="unconventional shape"):  # the (K, 9) candidate table
        sb3_check_env(e, warn=True)
    e.close()


def test_codebook_query_keeps_task_then_direction_then_dims(env):
    rec = env.codebook_records
    rng = np.random.default_rng(0)
    for _ in range(5):
        task = TASK_NAMES[int(rng.integers(2))]
        h = rng.normal(size=3)
        h[2] = 0.0
        h /= np.linalg.norm(h)
        dims = rng.uniform(0.08, 0.12, 3)
        k = codebook_choice(rec, task, dims, h, direction_tolerance_deg=0.0)
        # tolerance 0: the record of the task whose approach is nearest the preferred one
        rows = np.flatnonzero(rec[:, TASK_NAMES.index(task)] == 1)
        want = h if task == "delivery" else -h
        best = rows[np.argmax(rec[rows, FIELD_SLICES["approach"]] @ want)]
        assert rec[k, TASK_NAMES.index(task)] == 1
        np.testing.assert_allclose(
            rec[k, FIELD_SLICES["approach"]] @ want, rec[best, FIELD_SLICES["approach"]] @ want
        )
        wide = codebook_choice(rec, task, dims, h, direction_tolerance_deg=180.0)
        gaps = np.linalg.norm(rec[rows, FIELD_SLICES["object_dims"]] - dims, axis=1)
        assert np.linalg.norm(rec[wide, FIELD_SLICES["object_dims"]] - dims) == pytest.approx(
            gaps.min(), abs=1e-12
        )
    with pytest.raises(ValueError, match="object_dims"):
        codebook_choice(rec, "delivery", [0.1, 0.1], [1, 0, 0])


def test_task_grasp_tactile_perception_info_and_observation():
    e = TaskGraspEnv(
        mugs="mug_sushi",
        perception="tactile",
        touch_budget=2,
        grasp_config=FAST,
        disturbance_scale=0.0,
    )
    truth = TaskGraspEnv(mugs="mug_sushi", grasp_config=FAST, disturbance_scale=0.0)
    obs, info = e.reset(seed=5)
    tobs, _ = truth.reset(seed=5)
    assert PERCEPTION_KEYS <= set(info)
    assert obs in e.observation_space
    # estimates, not the truth: close, never equal
    assert not np.array_equal(obs["object_dims"], tobs["object_dims"])
    assert not np.array_equal(obs["handle_direction"], tobs["handle_direction"])
    np.testing.assert_allclose(obs["object_dims"], tobs["object_dims"], atol=0.002)
    assert info["handle_angle_error_deg"] < 5.0
    np.testing.assert_allclose(info["true_dims"], tobs["object_dims"], atol=1e-6)
    np.testing.assert_allclose(
        info["dims_error_mm"], 1000 * (info["estimated_dims"] - info["true_dims"])
    )
    assert isinstance(info["handle_angle_error_deg"], float)
    _, _, term, _, sinfo = e.step(0)
    assert term and PERCEPTION_KEYS <= set(sinfo)
    assert sinfo["n_touches"] == info["n_touches"]
    with pytest.raises(ValueError, match="perception"):
        TaskGraspEnv(perception="vision")
    with pytest.raises(TypeError, match="touch_policy"):
        TaskGraspEnv(perception="tactile", touch_policy="random")
    e.close()
    truth.close()


class _Recorder:
    """A grasp_choice that records what it was given and picks the task's last grasp."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def __call__(self, indices, records, task, dims, handle, query):
        self.calls.append((indices, records, task, dims, handle, query))
        return int(indices[-1])


def test_a_grasp_choice_callable_picks_the_grasp_from_the_estimate_only():
    """grasp_choice sees the task's codebook rows as they would be executed (fitted to the
    estimate as the grasp env observes it), the estimate and the query's choice, and its pick
    is executed; a pick outside the task and a non-callable are refused."""
    chooser = _Recorder()
    e = _env(grasp_choice=chooser)
    obs, _ = e.reset(seed=3)
    _, _, term, _, info = e.step(e.K)  # grasp now
    assert term and len(chooser.calls) == 1
    indices, records, task, dims, handle, query = chooser.calls[0]
    rec = e.codebook_records
    assert np.array_equal(indices, np.flatnonzero(rec[:, TASK_NAMES.index(task)] == 1))
    np.testing.assert_array_equal(dims, obs["object_dims"].astype(np.float64))
    np.testing.assert_array_equal(handle, obs["handle_direction"].astype(np.float64))
    want = np.stack([adapt_grasp_record(rec[i], dims, handle) for i in indices])
    np.testing.assert_array_equal(records, want)
    est = e.perception.estimate()
    assert query == codebook_choice(rec, task, est.dims, est.handle_direction)
    assert info["grasp_index"] == indices[-1]
    np.testing.assert_allclose(
        info["executed_record"][FIELD_SLICES["finger_velocity"]],
        want[-1][FIELD_SLICES["finger_velocity"]],
        atol=1e-6,
    )
    e.close()
    bad = _env(grasp_choice=lambda indices, *rest: -1)
    bad.reset(seed=3)
    with pytest.raises(ValueError, match="grasp_choice returned -1, not a codebook index"):
        bad.step(bad.K)
    bad.close()
    with pytest.raises(ValueError, match="grasp_choice must be None"):
        _env(grasp_choice="predictor")


def test_predictor_choice_takes_the_most_probable_and_the_query_on_ties():
    from policies.grasping import PredictorChoice

    class Fixed:
        def __init__(self, p):
            self.p = np.asarray(p, dtype=float)

        def predict_proba(self, records, dims, handle, task):
            assert len(records) == len(self.p)
            return self.p

    indices = np.array([4, 7, 9, 12])
    records = np.zeros((4, 25))
    args = (records, "delivery", np.array([0.1, 0.1, 0.1]), np.array([1.0, 0.0, 0.0]))
    assert PredictorChoice(Fixed([0.1, 0.9, 0.3, 0.2]))(indices, *args, 4) == 7
    assert PredictorChoice(Fixed([0.5, 0.2, 0.5, 0.5]))(indices, *args, 12) == 12  # the query
    assert PredictorChoice(Fixed([0.5, 0.2, 0.5, 0.5]))(indices, *args, 7) == 4  # first of ties
