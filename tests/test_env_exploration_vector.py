"""The batched ``TactileExploration-v0`` (``gym.make_vec(..., vectorization_mode=
"vector_entry_point")``): slot i equals a single env seeded alike, Gymnasium 1.x autoreset, info
masks, seeding, failure isolation, bad input and pickling."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import tactile_envs  # noqa: F401
from tactile_envs.envs import TactileExplorationVectorEnv

# Several objects and random placements, so that the slots' episodes really differ.
KW = dict(
    object=["sphere", "rounded_box", "cylinder"],
    R=16,
    K=16,
    touch_budget=3,
    randomize_pose=True,
    metric_points=200,
)


def make_vec(n: int, **extra) -> TactileExplorationVectorEnv:
    env = gym.make_vec(
        "TactileExploration-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        **{**KW, **extra},
    )
    return env


def first_valid(obs: dict, rng: np.random.Generator) -> np.ndarray:
    return np.array([rng.choice(np.flatnonzero(m)) for m in obs["candidate_mask"]])


def assert_obs_close(batch: dict, i: int, single: dict, where: str) -> None:
    for key, value in single.items():
        # The same code on the same machine: only BLAS scheduling could differ, and the slots
        # run under the same one-thread limit, so 1e-6 on float32 grids is generous.
        np.testing.assert_allclose(batch[key][i], value, rtol=0, atol=1e-6, err_msg=where + key)


@pytest.mark.parametrize("action_type", ["candidate", "point"])
def test_slot_i_equals_a_single_env_seeded_alike_over_episodes_with_resets(action_type) -> None:
    n, seed = 3, 11
    vec = make_vec(n, action_type=action_type)
    singles = [gym.make("TactileExploration-v0", **KW, action_type=action_type) for _ in range(n)]
    obs, _ = vec.reset(seed=seed)
    sobs = [s.reset(seed=seed + i)[0] for i, s in enumerate(singles)]
    for i in range(n):
        assert_obs_close(obs, i, sobs[i], "reset ")
    rng = np.random.default_rng(0)
    ends = 0
    for step in range(8):  # 3 touches per episode: two autoresets per slot
        if action_type == "candidate":
            acts = first_valid(obs, rng)
        else:
            acts = rng.uniform(-0.8, 0.8, size=(n, 3)).astype(np.float32)
        obs, rew, term, trunc, info = vec.step(acts)
        for i, s in enumerate(singles):
            o, r, te, tr, inf = s.step(acts[i])
            assert rew[i] == pytest.approx(r, abs=1e-9), (step, i)
            assert (term[i], trunc[i]) == (te, tr)
            if not (te or tr):  # at an end, info is the reset's and final_info the episode's
                assert info["chamfer_norm"][i] == pytest.approx(inf["chamfer_norm"], abs=1e-9)
            else:
                ends += 1
                assert info["_final_obs"][i]
                assert_obs_close({k: v[None] for k, v in info["final_obs"][i].items()}, 0, o, "")
                assert info["final_info"]["chamfer_norm"][i] == pytest.approx(
                    inf["chamfer_norm"], abs=1e-9
                )
                o, reset_info = s.reset()
                assert info["chamfer_norm"][i] == pytest.approx(reset_info["chamfer_norm"])
            assert_obs_close(obs, i, o, f"step {step} slot {i} ")
    assert ends == 2 * n
    vec.close()
    for s in singles:
        s.close()


def test_next_step_autoreset_returns_the_reset_obs_with_zero_reward() -> None:
    vec = make_vec(2, autoreset_mode="next_step")
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    single = gym.make("TactileExploration-v0", **KW)
    obs, _ = vec.reset(seed=3)
    single.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(3):
        acts = first_valid(obs, rng)
        obs, rew, term, trunc, info = vec.step(acts)
        single.step(acts[0])
    assert term.all() and "final_obs" not in info
    obs, rew, term, trunc, info = vec.step(np.zeros(2, dtype=np.int64))  # ignored actions
    assert np.all(rew == 0.0) and not term.any() and not trunc.any()
    o, _ = single.reset()
    assert_obs_close(obs, 0, o, "next-step reset ")
    assert np.all(obs["touch_count"][:, 0] <= 6)  # the six initial touches at most
    vec.close()


def test_max_episode_steps_truncates_and_make_vec_passes_the_registered_limit() -> None:
    vec = make_vec(2, max_episode_steps=2, touch_budget=10)
    assert vec.max_episode_steps == 2
    assert make_vec(1).max_episode_steps == 50  # the registered TimeLimit
    obs, _ = vec.reset(seed=0)
    rng = np.random.default_rng(0)
    obs, _, term, trunc, _ = vec.step(first_valid(obs, rng))
    assert not trunc.any()
    obs, _, term, trunc, info = vec.step(first_valid(obs, rng))
    assert trunc.all() and not term.any() and info["_final_obs"].all()
    vec.close()


def test_batch_seeding_is_deterministic_and_slots_differ() -> None:
    runs = []
    for _ in range(2):
        vec = make_vec(3)
        obs, _ = vec.reset(seed=7)
        obs, rew, *_ = vec.step(np.array([0, 1, 2]))
        runs.append((obs["mean"].copy(), rew.copy()))
        vec.close()
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert not np.allclose(runs[0][0][0], runs[0][0][1])  # different objects and placements


def test_reset_mask_resets_only_the_masked_slots() -> None:
    vec = make_vec(2)
    obs, _ = vec.reset(seed=0)
    obs, *_ = vec.step(np.array([0, 0]))
    before = obs["touch_count"].copy()
    obs, info = vec.reset(seed=5, options={"reset_mask": np.array([True, False])})
    assert obs["touch_count"][0, 0] <= 6 and obs["touch_count"][1, 0] == before[1, 0]
    assert info["_object"].tolist() == [True, False]
    vec.close()


def test_a_failing_episode_is_reported_in_its_info_and_the_others_go_on() -> None:
    vec = make_vec(3)
    obs, _ = vec.reset(seed=2)
    count = obs["touch_count"][:, 0].copy()

    def broken(action):
        raise FloatingPointError("simulated instability")

    vec.envs[1].step = broken
    obs, rew, term, trunc, info = vec.step(np.array([0, 0, 0]))
    assert info["error"][1].startswith("FloatingPointError") and info["error"][0] == ""
    assert trunc.tolist() == [False, True, False] and rew[1] == 0.0
    assert obs["touch_count"][1, 0] <= 6  # reset after the failure: the initial touches
    assert obs["touch_count"][0, 0] == count[0] + 1 and obs["touch_count"][2, 0] == count[2] + 1
    vec.close()


def test_bad_num_envs_and_actions_name_what_is_allowed() -> None:
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ValueError, match="num_envs must be a positive integer"):
            TactileExplorationVectorEnv(bad, **KW)
    with pytest.raises(ValueError, match=r"GiB for the posterior grids.*num_envs <="):
        TactileExplorationVectorEnv(10**7, **KW)
    vec = make_vec(2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        vec.step(np.array([0, 1, 2]))
    with pytest.raises(ValueError, match=r"\[0, 16\)"):
        vec.step(np.array([0, 16]))
    with pytest.raises(ValueError, match="integer array"):
        vec.step(np.array([0.5, 1.0]))
    with pytest.raises(ValueError, match="autoreset_mode"):
        make_vec(1, autoreset_mode="disabled")
    vec.close()
    pvec = make_vec(2, action_type="point")
    pvec.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        pvec.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        pvec.step(np.full((2, 3), np.nan))
    pvec.close()


def test_the_batch_pickles_mid_episode_and_continues_identically() -> None:
    vec = make_vec(2)
    obs, _ = vec.reset(seed=4)
    vec.step(np.array([1, 2]))
    clone = pickle.loads(pickle.dumps(vec))
    a = vec.step(np.array([3, 4]))
    b = clone.step(np.array([3, 4]))
    np.testing.assert_array_equal(a[0]["mean"], b[0]["mean"])
    np.testing.assert_array_equal(a[1], b[1])
    assert vec.action_masks().shape == (2, 16)
    vec.close()
    clone.close()


def test_thread_workers_give_the_same_batch() -> None:
    out = []
    for workers in (1, 2):
        vec = make_vec(3, workers=workers)
        obs, _ = vec.reset(seed=9)
        obs, rew, *_ = vec.step(np.array([0, 1, 2]))
        out.append((obs["variance"], rew))
        vec.close()
    np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-6)
    np.testing.assert_allclose(out[0][1], out[1][1], atol=1e-9)


@pytest.mark.slow
def test_physics_touches_run_per_slot_in_the_batch() -> None:
    vec = gym.make_vec(
        "TactileExploration-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        object="sphere",
        R=16,
        K=16,
        touch_budget=2,
        touch_model="physics",
    )
    obs, _ = vec.reset(seed=0)
    obs, rew, term, trunc, info = vec.step(np.array([0, 1]))
    assert info["error"].tolist() == ["", ""]
    assert np.all(obs["touch_count"][:, 0] >= 6) and np.all(np.isfinite(rew))
    # each slot compiled its own robot scene (the arm executes the touches)
    assert [len(env._scenes) for env in vec.envs] == [1, 1]
    vec.close()
