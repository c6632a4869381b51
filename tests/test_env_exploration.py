"""TactileExploration-v0: Gymnasium/SB3 conventions, determinism, pickling, learning signal."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

import tactile_envs
from tactile_envs.envs import TactileExplorationEnv

SMALL = dict(object="sphere", R=16, K=32, touch_budget=6)


def make(**kw) -> gym.Env:
    return gym.make("TactileExploration-v0", **{**SMALL, **kw})


def test_registered_ids() -> None:
    assert "TactileExploration-v0" in tactile_envs.ENV_IDS
    spec = gym.spec("TactileExploration-v0")
    assert spec.max_episode_steps == 50


@pytest.mark.parametrize("action_type", ["candidate", "point"])
def test_gymnasium_check_env(action_type: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = TactileExplorationEnv(**SMALL, action_type=action_type)
    check_env(env, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("action_type", ["candidate", "point"])
def test_sb3_check_env(action_type: str) -> None:
    from stable_baselines3.common.env_checker import check_env

    env = TactileExplorationEnv(**SMALL, action_type=action_type)
    check_env(env, warn=True)
    env.close()


def _rollout(env: gym.Env, seed: int, n: int) -> list:
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [(obs, None, info)]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        out.append((obs, r, info))
        if term or trunc:
            break
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b, equal_nan=True)
    if isinstance(a, float) and np.isnan(a):
        return isinstance(b, float) and np.isnan(b)
    return a == b


@pytest.mark.determinism
@pytest.mark.parametrize("action_type", ["candidate", "point"])
def test_same_seed_same_trajectory(action_type: str) -> None:
    kw = dict(action_type=action_type, randomize_pose=True, contact_noise=0.002)
    a = _rollout(make(**kw), seed=3, n=4)
    b = _rollout(make(**kw), seed=3, n=4)
    assert _same(a, b)
    c = _rollout(make(**kw), seed=4, n=4)
    assert not _same(a, c), "a different seed should change the trajectory (random pose/noise)"


def test_step_types_and_info_keys() -> None:
    env = make()
    obs, info = env.reset(seed=0)
    for key in (
        "hausdorff",
        "hausdorff_norm",
        "chamfer_norm",
        "featured_hausdorff_norm",
        "iou",
        "nu",
        "alpha",
        "is_success",
    ):
        assert key in info
    obs, reward, term, trunc, info = env.step(0)
    assert type(reward) is float and type(term) is bool and type(trunc) is bool
    assert type(info["is_success"]) is bool and type(info["miss"]) is bool
    assert info["reward_error"] + info["reward_travel"] == pytest.approx(reward)
    assert 0.0 <= info["alpha"] <= 1.0
    assert info["contact_point"].shape == (3,)
    assert obs["touch_count"][0] == 7  # 6 initial + 1
    assert env.observation_space.contains(obs)


def test_observations_do_not_share_memory() -> None:
    env = make()
    obs0, _ = env.reset(seed=0)
    obs1, *_ = env.step(1)
    for k in obs0:
        assert not np.shares_memory(obs0[k], obs1[k]), k
    before = {k: v.copy() for k, v in obs1.items()}
    env.step(2)
    for k in obs1:
        assert np.array_equal(obs1[k], before[k]), f"{k} changed after a later step"


def test_budget_terminates_and_reward_is_error_decrease() -> None:
    env = make(touch_budget=3)
    _, info = env.reset(seed=1)
    prev = info["chamfer_norm"]
    for i in range(3):
        _, r, term, trunc, info = env.step(i)
        assert r == pytest.approx(prev - info["chamfer_norm"])
        prev = info["chamfer_norm"]
        assert term == (i == 2)


class _LostSurface:
    """The task's reference, scoring every estimate as if it had no surface (empty point set)."""

    def __init__(self, reference) -> None:
        self.reference = reference

    def metrics(self, estimate, occupancy=None):
        return self.reference.metrics(np.empty((0, 3)), occupancy)


def test_a_lost_surface_costs_one_diagonal_and_the_reward_stays_finite(monkeypatch) -> None:
    env = make(touch_budget=3)
    _, info = env.reset(seed=1)
    task = env.unwrapped.task
    before = info["chamfer_norm"]
    monkeypatch.setattr(task, "metric_reference", _LostSurface(task.reference), raising=False)
    _, r, *_, info = env.step(0)
    assert info["chamfer_norm"] == float("inf")  # the metric itself says what happened
    assert r == pytest.approx(before - 1.0 - env.unwrapped.travel_cost * info["travel"])
    _, r, *_, info = env.step(1)  # lost again: no further error cost, never -inf or nan
    assert np.isfinite(r) and info["reward_error"] == 0.0
    assert r == pytest.approx(-env.unwrapped.travel_cost * info["travel"])


def test_bad_actions_raise_clear_errors() -> None:
    env = make()
    env.reset(seed=0)
    for bad in (-1, 32, 2.5, "a"):
        with pytest.raises(ValueError, match="candidate action"):
            env.step(bad)
    penv = make(action_type="point")
    penv.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        penv.step(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        penv.step(np.array([2.0, 0.0, 0.0]))


def test_unknown_object_lists_known_names() -> None:
    with pytest.raises(ValueError, match="duck"):
        TactileExplorationEnv(object="no_such_object")


def test_masked_candidate_is_handled() -> None:
    env = TactileExplorationEnv(object="sphere", R=8, K=400, touch_budget=2)
    obs, _ = env.reset(seed=0)
    mask = obs["candidate_mask"]
    assert mask.sum() < 400, "a coarse grid has fewer surface points than K"
    k = int(np.flatnonzero(mask == 0)[0])
    _, _, _, _, info = env.step(k)
    assert info["masked_action"] is True
    assert env.action_masks().dtype == bool


def test_env_pickles_and_continues_identically() -> None:
    env = TactileExplorationEnv(**SMALL)
    env.reset(seed=5)
    env.step(3)
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(7)
    b = clone.step(7)
    assert _same(a, b)


def test_async_vector_env_runs_an_episode() -> None:
    envs = gym.make_vec(
        "TactileExploration-v0",
        num_envs=2,
        vectorization_mode="async",
        **{**SMALL, "touch_budget": 3},
    )
    try:
        obs, _ = envs.reset(seed=0)
        assert obs["mean"].shape == (2, 16, 16, 16)
        done = np.zeros(2, bool)
        for _ in range(3):
            obs, r, term, trunc, info = envs.step(envs.action_space.sample())
            done |= term | trunc
        assert done.all()
    finally:
        envs.close()


def test_random_touches_reduce_chamfer_on_average() -> None:
    drops = []
    for seed in range(3):
        env = make(object="duck", R=24, K=64, touch_budget=15)
        _, info = env.reset(seed=seed)
        first = info["chamfer_norm"]
        env.action_space.seed(seed)
        term = False
        while not term:
            _, _, term, _, info = env.step(env.action_space.sample())
        drops.append(first - info["chamfer_norm"])
    assert np.mean(drops) > 0, drops


@pytest.mark.render
def test_render_rgb_array_not_blank() -> None:
    env = make(render_mode="rgb_array", render_size=(160, 120))
    env.reset(seed=0)
    env.step(0)
    img = env.render()
    env.close()
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert img.std() > 5.0


def test_save_reconstruction_png(tmp_path) -> None:
    env = make()
    env.reset(seed=0)
    path = env.unwrapped.save_reconstruction(str(tmp_path / "rec.png"))
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_extremes_protocol_uses_true_extreme_points() -> None:
    env = TactileExplorationEnv(**SMALL, initial_touches="extremes")
    env.reset(seed=0)
    obj = env.task.obj
    touches = env.estimator.touches
    ref = env.task.reference.points
    expected = obj.extreme_points() + (ref.mean(0) - obj.reference_points.mean(0))
    np.testing.assert_allclose(touches, expected, atol=1e-9)


@pytest.mark.slow
def test_physics_touch_model_runs_short_episode() -> None:
    env = make(touch_model="physics", touch_budget=2)
    _, info0 = env.reset(seed=0)
    statuses = [c["status"] for c in info0["initial_contacts"]]
    assert statuses.count("contact") >= 4, statuses
    term = False
    while not term:
        _, _, term, _, info = env.step(0)
    assert info["n_touches"] >= 6


def test_target_on_the_far_face_of_the_region_still_gets_a_line() -> None:
    """Regression: a target where the line leaves the region used to give max_travel = standoff."""
    env = TactileExplorationEnv(**SMALL)
    env.reset(seed=0)
    task = env.task
    region = task.region
    lo, hi = task.reference.points.min(0), task.reference.points.max(0)
    target = region.centre.copy()
    target[0] = region.hi[0]  # the +x line leaves the region exactly at the target
    res = env.simulate_touch(task.line(target, np.array([1.0, 0.0, 0.0])))
    # It starts on the -x face and passes through the object: contact on the object's -x side.
    assert res.status == "contact"
    assert res.point[0] == pytest.approx(lo[0], abs=2e-3)
    res = env.simulate_touch(task.line(target, np.array([-1.0, 0.0, 0.0])))
    assert res.status == "contact"
    assert res.point[0] == pytest.approx(hi[0], abs=2e-3)


def test_bad_point_actions_are_refused_not_reshaped() -> None:
    env = make(action_type="point")
    env.reset(seed=0)
    for bad in (
        np.zeros((3, 1)),
        np.zeros((1, 3)),
        np.array(["0.1", "0.2", "0.3"]),
        np.array([0.1 + 1j, 0.0, 0.0]),
        [0.1, 0.2],
    ):
        with pytest.raises(ValueError, match="point action"):
            env.step(bad)


def test_step_after_termination_raises() -> None:
    env = make(touch_budget=2)
    env.reset(seed=0)
    env.step(0)
    _, _, term, _, info = env.step(1)
    assert term and info["touches_taken"] == 2
    with pytest.raises(RuntimeError, match="terminated"):
        env.step(2)
    env.reset(seed=1)  # a new episode steps again
    env.step(0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"object_size": 150.0}, "object_size must be between"),
        ({"object_size": 0.00015}, "object_size must be between"),
        ({"R": 1000}, r"R=1000 needs about .* GiB .*limit is 8 GiB"),
        ({"exclusion_radius": -1.0}, "exclusion_radius"),
        ({"metric_points": 8}, "metric_points must be an integer >= 16"),
    ],
)
def test_bad_constructor_arguments_name_the_value(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        TactileExplorationEnv(**{**SMALL, **kwargs})


@pytest.mark.parametrize(
    "options, match",
    [
        ({"position_offset": [5.0, 0.0]}, r"within \+-0.1 m"),
        ({"position_offset": [0.0]}, "2 numbers"),
        ({"yaw": float("nan")}, "yaw must be finite"),
        ({"colour": "red"}, "unknown reset option"),
    ],
)
def test_bad_reset_options_name_the_value(options, match) -> None:
    env = TactileExplorationEnv(**SMALL)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_metric_points_reward_estimates_the_full_metric() -> None:
    """Measured (duck, teapot, torus; 25 random touches at R = 24): with 1000 of the 4000
    reference points the Chamfer distance is within 2.1% of the full one, the reward's
    correlation with the full reward 0.999; here the duck, within 5%."""
    env = make(object="duck", R=20, K=24, touch_budget=6, metric_points=1000)
    twin = make(object="duck", R=20, K=24, touch_budget=6, metric_points=1000)
    _, info = env.reset(seed=0)
    twin.reset(seed=0)
    task = env.unwrapped.task
    assert len(task.metric_reference.points) == 1000 and len(task.reference.points) == 4000
    for step in range(6):
        full = task.evaluate(task.estimator)
        assert info["chamfer_norm"] == pytest.approx(full["chamfer_norm"], rel=0.05)
        # the estimate -> reference side is exact, the reference side a subset
        assert info["precision"] == full["precision"]
        assert info["hausdorff"] <= full["hausdorff"]
        assert info["bbox_diagonal"] == full["bbox_diagonal"]
        _, reward, _, _, info = env.step(step)
        assert twin.step(step)[1] == reward  # the sample is fixed: deterministic
