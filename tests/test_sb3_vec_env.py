"""The SB3 ``VecEnv`` adapter over Gymnasium 1.x vector envs (tactile_envs.envs.sb3_vec_env).

Every adapter test runs on each vector env factory of :data:`FACTORIES` (the ``vector_env``
fixture): a ``SyncVectorEnv(autoreset_mode=SAME_STEP)`` of single envs now, and the batched env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``) once
``tactile_envs.envs.tactile_exploration_vector`` imports and registers (skipped until then).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.utils import check_for_correct_spaces
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.util import obs_space_info

import tactile_envs  # noqa: F401 - registers the env ids
from tactile_envs.envs.sb3_vec_env import (
    BatchedTactileExplorationVecEnv,
    SB3VecEnv,
    batched_vec_env,
    unbatch_info,
)
from tactile_envs.wrappers import EndOnTouchError, ScaleReward

ENV_ID = "TactileExploration-v0"
#: small and fast: an episode is 3 touches of a 16^3 grid with 16 candidates
SMALL: dict[str, Any] = {"object": "duck", "R": 16, "K": 16, "touch_budget": 3}
REPO = Path(__file__).resolve().parent.parent
CONFIGS = REPO / "scripts" / "configs"
HOOK = "tactile_envs.envs.sb3_vec_env.batched_vec_env"


def _sync(num_envs: int, autoreset_mode: AutoresetMode = AutoresetMode.SAME_STEP, **kwargs: Any):
    return gym.vector.SyncVectorEnv(
        [lambda: gym.make(ENV_ID, **kwargs)] * num_envs, autoreset_mode=autoreset_mode
    )


def _batched(num_envs: int, **kwargs: Any) -> gym.vector.VectorEnv:
    pytest.importorskip("tactile_envs.envs.tactile_exploration_vector")
    if gym.spec(ENV_ID).vector_entry_point is None:
        pytest.skip(f"{ENV_ID} has no vector_entry_point registered yet")
    return gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )


#: vector env factories ``f(num_envs, **env_kwargs)`` (``max_episode_steps`` among the kwargs);
#: a new vector env is one line here
FACTORIES: dict[str, Callable[..., gym.vector.VectorEnv]] = {"sync": _sync, "batched": _batched}


@pytest.fixture(params=sorted(FACTORIES))
def vector_env(request: pytest.FixtureRequest) -> Iterator[Callable[..., gym.vector.VectorEnv]]:
    """A factory of vector envs; every env it made is closed after the test."""
    made: list[gym.vector.VectorEnv] = []

    def make(num_envs: int = 2, **kwargs: Any) -> gym.vector.VectorEnv:
        env = FACTORIES[request.param](num_envs, **{**SMALL, **kwargs})
        made.append(env)
        return env

    yield make
    for env in made:
        env.close()


def _actions(num_envs: int, steps: int, k: int = SMALL["K"], seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, k, size=(steps, num_envs))


def _same_obs(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_adapter_has_sb3_spaces_and_obs(vector_env) -> None:
    venv = vector_env(3)
    env = SB3VecEnv(venv)
    check_for_correct_spaces(env, venv.single_observation_space, venv.single_action_space)
    assert env.num_envs == 3 and env.action_space == gym.spaces.Discrete(SMALL["K"])
    env.seed(0)
    obs = env.reset()
    keys, shapes, dtypes = obs_space_info(env.observation_space)
    assert sorted(obs) == sorted(keys)
    for key in keys:
        assert obs[key].shape == (3, *shapes[key]) and obs[key].dtype == dtypes[key]
        assert all(env.observation_space[key].contains(obs[key][i]) for i in range(3))
    assert len(env.reset_infos) == 3 and all("chamfer_norm" in i for i in env.reset_infos)
    assert not any(k.startswith("_") for i in env.reset_infos for k in i)


def _lockstep(make, steps: int, **kwargs: Any) -> list[tuple]:
    """Step the adapter and a twin vector env (same seed, same actions); returns per step
    ``(raw step, adapter step)``."""
    raw, env = make(2, **kwargs), SB3VecEnv(make(2, **kwargs))
    raw.reset(seed=3)
    env.seed(3)
    env.reset()
    rows = []
    for actions in _actions(2, steps):
        step = raw.step(actions)
        got = env.step(actions)
        rows.append((step, got))
    return rows


@pytest.mark.parametrize("end", ["terminated", "truncated"])
def test_steps_match_the_vector_env(vector_env, end: str) -> None:
    """dones, rewards, obs, terminal_observation, infos, TimeLimit.truncated and episode are the
    vector env's step in SB3's conventions (3 touches: terminated; a limit of 2: truncated)."""
    kwargs = {"max_episode_steps": 2} if end == "truncated" else {}
    length = 2 if end == "truncated" else SMALL["touch_budget"]
    returns = np.zeros(2)
    done_steps = 0
    for t, ((obs, rew, term, trunc, info), (s_obs, s_rew, s_done, s_infos)) in enumerate(
        _lockstep(vector_env, 2 * length + 1, **kwargs)
    ):
        np.testing.assert_allclose(s_rew, rew, rtol=1e-6)
        assert s_rew.dtype == np.float32 and s_done.dtype == bool
        assert np.array_equal(s_done, term | trunc)
        assert _same_obs(s_obs, obs)  # SAME_STEP: a done env's obs starts its next episode
        returns += rew
        for i in range(2):
            step_info = s_infos[i]
            assert step_info["TimeLimit.truncated"] == bool(trunc[i] and not term[i])
            assert not any(k.startswith("_") for k in step_info)
            if not s_done[i]:
                assert "terminal_observation" not in step_info and "episode" not in step_info
                assert step_info["touches_taken"] == info["touches_taken"][i]
                continue
            done_steps += 1
            assert (t + 1) % length == 0 and bool(term[i]) == (end == "terminated")
            assert _same_obs(step_info["terminal_observation"], info["final_obs"][i])
            final = unbatch_info(info["final_info"], i)
            assert step_info["touches_taken"] == final["touches_taken"] == length
            assert step_info["episode"]["l"] == length
            assert step_info["episode"]["r"] == pytest.approx(returns[i], abs=1e-6)
            returns[i] = 0.0
    assert done_steps == 4  # two episodes per env, `episode` on exactly those steps


def test_reset_infos_follow_the_autoreset(vector_env) -> None:
    env = SB3VecEnv(vector_env(2))
    env.seed(1)
    env.reset()
    for actions in _actions(2, SMALL["touch_budget"]):
        _, _, dones, infos = env.step(actions)
    assert dones.all()
    for i in range(2):
        assert env.reset_infos[i]["touches_taken"] == 0  # the new episode's reset info
        assert "initial_contacts" in env.reset_infos[i] and "initial_contacts" not in infos[i]


def _rollout(env: SB3VecEnv, seed: int, steps: int) -> list:
    env.seed(seed)
    out = [env.reset()]
    for actions in _actions(env.num_envs, steps):
        out.append(env.step(actions))
    return out


def _same_rollout(a: list, b: list) -> bool:
    if not _same_obs(a[0], b[0]):
        return False
    for (oa, ra, da, ia), (ob, rb, db, ib) in zip(a[1:], b[1:]):
        if not (_same_obs(oa, ob) and np.array_equal(ra, rb) and np.array_equal(da, db)):
            return False
        for x, y in zip(ia, ib):
            if ("terminal_observation" in x) != ("terminal_observation" in y):
                return False
            if "terminal_observation" in x and not _same_obs(
                x["terminal_observation"], y["terminal_observation"]
            ):
                return False
    return True


def test_seeding_is_deterministic_and_per_env(vector_env) -> None:
    kwargs = {"randomize_pose": True}
    a = SB3VecEnv(vector_env(2, **kwargs))
    b = SB3VecEnv(vector_env(2, **kwargs))
    first = _rollout(a, 11, 5)
    assert _same_rollout(first, _rollout(b, 11, 5))
    assert not _same_rollout(first, _rollout(b, 12, 5))
    # sub-env i is seeded with seed + i: env 1 of seed 11 is env 0 of seed 12
    b.seed(12)
    again = b.reset()
    assert all(np.array_equal(first[0][k][1], again[k][0]) for k in first[0])
    # the seed is used once: the next reset is not seeded again
    a.seed(11)
    assert _same_obs(a.reset(), first[0])
    assert a._seeds == [None, None]


def test_attributes_methods_and_masks(vector_env) -> None:
    from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported

    venv = vector_env(2)
    env = SB3VecEnv(venv)
    env.reset()
    masks = env.env_method("action_masks")
    assert len(masks) == 2 and all(m.shape == (SMALL["K"],) and m.dtype == bool for m in masks)
    assert is_masking_supported(env) and get_action_masks(env).shape == (2, SMALL["K"])
    assert [m.shape for m in env.env_method("action_masks", indices=[1])] == [(SMALL["K"],)]
    assert env.get_attr("num_envs") == [2, 2]  # an attribute of the vector env itself
    assert env.get_attr("render_mode") == [None, None]
    assert env.get_attr("action_space") == [gym.spaces.Discrete(SMALL["K"])] * 2
    assert env.get_attr("K", indices=0) == [SMALL["K"]]
    with pytest.raises(AttributeError):
        env.get_attr("no_such_attribute")
    assert not env.has_attr("no_such_attribute")
    assert env.env_is_wrapped(Monitor) == [True, True]  # the adapter writes `episode`
    assert SB3VecEnv(venv, track_episodes=False).env_is_wrapped(Monitor) == [False, False]
    if isinstance(venv, gym.vector.SyncVectorEnv):
        assert env.env_is_wrapped(gym.wrappers.TimeLimit) == [True, True]
        env.set_attr("success_threshold", 0.5, indices=[1])
        assert env.get_attr("success_threshold") == [0.05, 0.5]


def test_reward_scale_scales_rewards_not_episode_returns(vector_env) -> None:
    plain = _rollout(SB3VecEnv(vector_env(2)), 0, SMALL["touch_budget"])
    scaled = _rollout(SB3VecEnv(vector_env(2), reward_scale=100.0), 0, SMALL["touch_budget"])
    for (_, r1, _, _), (_, r100, _, _) in zip(plain[1:], scaled[1:]):
        np.testing.assert_allclose(r100, r1 * 100, rtol=1e-6)
    last_plain, last_scaled = plain[-1][3], scaled[-1][3]  # the episodes' last steps
    assert [i["episode"]["r"] for i in last_scaled] == [i["episode"]["r"] for i in last_plain]


def test_reward_clip_clips_before_scaling_and_matches_scale_reward(vector_env) -> None:
    """The adapter's reward_clip is ScaleReward's clip: r -> clip(r, -c, c) * scale, episode
    returns unclipped; bad clips are refused."""
    clip = 2e-4  # below this object's largest per-touch changes, so some steps are clipped
    plain = _rollout(SB3VecEnv(vector_env(2)), 0, SMALL["touch_budget"])
    clipped = _rollout(
        SB3VecEnv(vector_env(2), reward_scale=100.0, reward_clip=clip), 0, SMALL["touch_budget"]
    )
    raw = np.concatenate([r for _, r, _, _ in plain[1:]])
    assert np.any(np.abs(raw) > clip), "no step was clipped: the test would not test it"
    for (_, r1, _, _), (_, rc, _, _) in zip(plain[1:], clipped[1:]):
        np.testing.assert_allclose(rc, np.clip(r1, -clip, clip) * 100, rtol=1e-6)
    assert [i["episode"]["r"] for i in clipped[-1][3]] == [i["episode"]["r"] for i in plain[-1][3]]
    single = ScaleReward(gym.make("TactileExploration-v0", **SMALL), scale=100.0, clip=clip)
    assert single.reward(0.5) == pytest.approx(clip * 100)
    assert single.reward(-1e-4) == pytest.approx(-1e-2)
    for bad in (0, -1, float("nan")):
        with pytest.raises(ValueError, match="clip must be None or"):
            SB3VecEnv(vector_env(1), reward_clip=bad)
        with pytest.raises(ValueError, match="clip must be None or"):
            ScaleReward(single.env, clip=bad)
    single.close()


def test_ppo_learns_on_the_adapter(vector_env) -> None:
    env = SB3VecEnv(vector_env(2), reward_scale=100.0)
    model = PPO("MultiInputPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=0)
    model.learn(128)
    assert model.num_timesteps == 128
    lengths = [ep["l"] for ep in model.ep_info_buffer]
    assert lengths and set(lengths) == {SMALL["touch_budget"]}


def test_candidate_policy_and_maskable_ppo_learn(vector_env) -> None:
    from sb3_contrib import MaskablePPO

    from policies.extractors import CandidateActorCriticPolicy

    env = SB3VecEnv(vector_env(2))
    kwargs = {
        "features_extractor_kwargs": {"hidden": 16, "context_dim": 16, "grid": "pool", "pool": 2},
        "vf_arch": [16],
    }
    model = PPO(CandidateActorCriticPolicy, env, n_steps=16, batch_size=32, n_epochs=1, seed=0,
                policy_kwargs=kwargs)  # fmt: skip
    model.learn(32)
    masked = MaskablePPO("MultiInputPolicy", env, n_steps=16, batch_size=32, n_epochs=1, seed=0)
    masked.learn(32)
    assert model.num_timesteps == masked.num_timesteps == 32


def test_next_step_vector_envs_give_the_same_steps(vector_env) -> None:
    """NEXT_STEP (and DISABLED) vector envs are reset with a reset_mask after a done step: the
    same SB3 steps as SAME_STEP."""
    steps = 2 * SMALL["touch_budget"] + 1
    same = _rollout(SB3VecEnv(vector_env(2, randomize_pose=True)), 4, steps)
    modes = [AutoresetMode.NEXT_STEP]
    if isinstance(same_kind := vector_env(1), gym.vector.SyncVectorEnv):
        modes.append(AutoresetMode.DISABLED)  # the batched env has SAME_STEP and NEXT_STEP
    same_kind.close()
    for mode in modes:
        other = SB3VecEnv(vector_env(2, randomize_pose=True, autoreset_mode=mode))
        assert other.autoreset_mode == mode
        assert _same_rollout(same, _rollout(other, 4, steps))


def test_unbatch_info_takes_masked_entries() -> None:
    info = {
        "a": np.array([1.0, 2.0]),
        "_a": np.array([True, False]),
        "nested": {"b": np.array([3, 4]), "_b": np.array([False, True])},
        "_nested": np.array([True, True]),
        "final_obs": np.array([None, None], dtype=object),
        "_final_obs": np.array([False, False]),
        "shared": 7,
    }
    assert unbatch_info(info, 0) == {"a": 1.0, "nested": {}, "shared": 7}
    assert unbatch_info(info, 1) == {"nested": {"b": 4}, "shared": 7}


def test_bad_arguments_are_value_errors() -> None:
    with pytest.raises(ValueError, match="must be a gymnasium.vector.VectorEnv"):
        SB3VecEnv(gym.make(ENV_ID, **SMALL))
    venv = _sync(1, **SMALL)
    with pytest.raises(ValueError, match="reward_scale must be a finite number > 0, got 0"):
        SB3VecEnv(venv, reward_scale=0)
    venv.metadata = {k: v for k, v in venv.metadata.items() if k != "autoreset_mode"}
    with pytest.raises(ValueError, match="no metadata\\['autoreset_mode'\\].*SameStep"):
        SB3VecEnv(venv)
    venv.close()
    with pytest.raises(ValueError, match="vectorization_mode must be one of"):
        BatchedTactileExplorationVecEnv(num_envs=1, env_kwargs=SMALL, vectorization_mode="async")
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        BatchedTactileExplorationVecEnv(num_envs=0, env_kwargs=SMALL, vectorization_mode="sync")
    if gym.spec(ENV_ID).vector_entry_point is None:
        with pytest.raises(ValueError, match="no vector_entry_point registered.*'sync'"):
            BatchedTactileExplorationVecEnv(num_envs=1, env_kwargs=SMALL)


def _wrapped(env: gym.Env) -> gym.Env:
    return ScaleReward(EndOnTouchError(env), scale=100.0, clip=0.05)


def _mode(mode: str) -> str:
    """``mode``; skips a ``vector_entry_point`` test while the batched env is not registered."""
    if mode == "vector_entry_point" and gym.spec(ENV_ID).vector_entry_point is None:
        pytest.skip(f"{ENV_ID} has no vector_entry_point registered yet")
    return mode


#: the two ways BatchedTactileExplorationVecEnv vectorises
MODES = ["sync", "vector_entry_point"]


@pytest.mark.parametrize("mode", MODES)
def test_make_vec_env_thunks_and_the_rl_zoo3_hook_translate_the_wrappers(mode: str) -> None:
    """``vec_env_cls`` (thunks) and ``vec_env_wrapper`` (rl-zoo3's DummyVecEnv) build the same
    env: kwargs from the spec, ScaleReward -> reward_scale and reward_clip, EndOnTouchError per
    sync sub-env."""
    from functools import partial

    cls = partial(BatchedTactileExplorationVecEnv, vectorization_mode=_mode(mode))
    direct = make_vec_env(
        ENV_ID, n_envs=2, seed=5, env_kwargs=SMALL, wrapper_class=_wrapped, vec_env_cls=cls
    )
    sync = mode == "sync"
    assert isinstance(direct, BatchedTactileExplorationVecEnv) and direct.num_envs == 2
    # sync: the thunks' own ScaleReward applies per sub-env; batched: the probed one's scale
    assert direct.reward_scale == (1.0 if sync else 100.0)
    assert direct.reward_clip == (None if sync else 0.05)
    assert direct.env_is_wrapped(EndOnTouchError) == [sync, sync]
    if not sync:
        assert direct.env_kwargs == SMALL and direct.end_on_touch_error
        assert type(direct.venv).__name__ == "TactileExplorationVectorEnv"

    dummy = make_vec_env(ENV_ID, n_envs=2, seed=5, env_kwargs=SMALL, wrapper_class=_wrapped)
    hooked = batched_vec_env(dummy, vectorization_mode=mode)
    assert isinstance(hooked, BatchedTactileExplorationVecEnv) and hooked.num_envs == 2
    assert hooked.env_kwargs == SMALL and hooked.reward_scale == 100.0
    assert hooked.reward_clip == 0.05
    assert hooked.end_on_touch_error and hooked.env_is_wrapped(EndOnTouchError) == [sync, sync]
    assert batched_vec_env(hooked) is hooked
    a, b = _rollout(direct, 5, 4), _rollout(hooked, 5, 4)
    assert _same_rollout(a, b)
    for (_, ra, _, ia), (_, rb, _, ib) in zip(a[1:], b[1:]):
        np.testing.assert_allclose(ra, rb, rtol=1e-5)
        # sync direct: the thunks' Monitor wrote `episode`; else the adapter (both unscaled)
        for x, y in zip(ia, ib):
            assert ("episode" in x) == ("episode" in y)
            if "episode" in x:
                assert x["episode"]["l"] == y["episode"]["l"]
                assert x["episode"]["r"] == pytest.approx(y["episode"]["r"], abs=1e-6)
    direct.close()
    hooked.close()


def test_the_hook_auto_mode_and_refusals() -> None:
    dummy = make_vec_env(ENV_ID, n_envs=1, env_kwargs=SMALL)
    if gym.spec(ENV_ID).vector_entry_point is None:
        with pytest.warns(UserWarning, match="no vector_entry_point registered yet"):
            assert batched_vec_env(dummy) is dummy
    else:
        batched = batched_vec_env(dummy)
        assert batched.vectorization_mode == "vector_entry_point" and batched.reward_scale == 1.0
        batched.close()
    dummy.close()
    odd = make_vec_env(
        ENV_ID, n_envs=1, env_kwargs=SMALL, wrapper_class=gym.wrappers.RecordEpisodeStatistics
    )
    with pytest.raises(ValueError, match="RecordEpisodeStatistics.*no batched counterpart"):
        batched_vec_env(odd, vectorization_mode="sync")
    with pytest.raises(ValueError, match="vectorization_mode must be one of"):
        batched_vec_env(odd, vectorization_mode="subproc")
    odd.close()


@pytest.mark.parametrize("mode", ["sync", "auto"])
def test_rl_zoo3_builds_ppo_batched_yml_through_the_hook(tmp_path: Path, mode: str) -> None:
    """rl-zoo3 reads ppo_batched.yml (its vec_env_wrapper, ``auto`` as shipped) and PPO learns."""
    pytest.importorskip("rl_zoo3", reason="the 'train' extra (rl_zoo3) is not installed")
    from tactile_scripts.training.zoo import build_zoo_model

    conf = CONFIGS / "ppo_batched.yml"
    params: dict[str, Any] = {"n_envs": 2, "n_steps": 8, "batch_size": 16}
    if mode == "sync":
        params["vec_env_wrapper"] = [{HOOK: {"vectorization_mode": "sync"}}]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # rl-zoo3's own messages
        model, saved = build_zoo_model(
            "ppo", ENV_ID, conf, log_folder=tmp_path, env_kwargs=SMALL, hyperparams=params
        )
    env = model.get_env()
    try:
        assert saved["n_envs"] == 2 and saved["env_wrapper"][0].endswith("EndOnTouchError")
        if mode == "auto" and gym.spec(ENV_ID).vector_entry_point is None:
            assert isinstance(env, DummyVecEnv)  # kept, with a warning
        else:
            assert isinstance(env, BatchedTactileExplorationVecEnv) and env.num_envs == 2
            assert env.reward_scale == 100.0 and env.end_on_touch_error
            expected = "sync" if mode == "sync" else "vector_entry_point"
            assert env.vectorization_mode == expected
        model.learn(16)
        assert model.num_timesteps == 16
    finally:
        env.close()


@pytest.mark.parametrize("mode", MODES)
def test_train_script_batched(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, mode: str) -> None:
    """``scripts/train.py --batched [sync]`` trains through rl-zoo3 on the adapter."""
    pytest.importorskip("rl_zoo3", reason="the 'train' extra (rl_zoo3) is not installed")
    import json

    from tactile_scripts import train as train_mod

    monkeypatch.chdir(tmp_path)
    calls: list[int] = []
    original = SB3VecEnv.step_wait

    def counted(self: SB3VecEnv):
        calls.append(self.num_envs)
        return original(self)

    monkeypatch.setattr(SB3VecEnv, "step_wait", counted)
    argv = ["--env", ENV_ID, "--conf-file", str(CONFIGS / "ppo_smoke.yml"), "--out", "out"]
    argv += ["--name", "b", "--log-folder", "logs", "--final-eval-episodes", "0", "--batched"]
    if _mode(mode) == "sync":
        argv.append("sync")
    tiny = ["-n", "32", "--eval-freq", "-1", "--device", "cpu"]
    tiny += ["-params", "n_steps:8", "batch_size:16", "n_epochs:1", "n_envs:2"]
    tiny += ["--env-kwargs", "object:'duck'", "R:12", "K:8", "touch_budget:4"]
    assert train_mod.main([*argv, *tiny]) == 0
    manifest = json.loads((tmp_path / "out" / "b.json").read_text())
    assert manifest["batched"] == mode and manifest["num_timesteps_done"] == 32
    assert calls == [2] * 16  # rl-zoo3 stepped the adapter


def test_train_script_batched_refusals() -> None:
    from tactile_scripts import train as train_mod

    smoke = CONFIGS / "ppo_smoke.yml"
    with pytest.raises(ValueError, match="only TactileExploration-vN has a batched env"):
        train_mod.train("TaskGrasp-v0", conf_file=smoke, batched="sync")
    with pytest.raises(ValueError, match="replaces rl-zoo3's --vec-env"):
        train_mod.train(ENV_ID, batched="sync", zoo_args=["--vec-env", "subproc"])
    with pytest.raises(ValueError, match="--batched must be one of"):
        train_mod.train(ENV_ID, batched="async")
    if gym.spec(ENV_ID).vector_entry_point is None:
        with pytest.raises(ValueError, match="no vector_entry_point registered.*--batched sync"):
            train_mod.train(ENV_ID, batched="vector_entry_point")
