"""The shipped exploration agent (assets/checkpoints/exploration_agent.zip: cost-sensitive
imitation of the look-ahead oracle, 16k PPO steps, then a checkpoint of a 1M-step PPO run on the
batched env): its manifest is the recipe that made it, ``learned:`` loads it, and on unseen
objects it beats random touches."""

from __future__ import annotations

import hashlib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from _checkpoints import manifest_fixture

import tactile_envs  # noqa: F401
from policies import make_policy, run_episode
from policies.learned import LearnedPolicy

REPO = Path(__file__).resolve().parent.parent
AGENT = REPO / "assets" / "checkpoints" / "exploration_agent.zip"

manifest = manifest_fixture(AGENT)


def test_the_manifest_is_the_recipe_that_made_the_agent(manifest: dict) -> None:
    assert AGENT.stat().st_size < 5 * 1024 * 1024
    assert manifest["model_sha256"] == hashlib.sha256(AGENT.read_bytes()).hexdigest()
    assert manifest["env_id"] == "TactileExploration-v0" and manifest["algo"] == "ppo"
    configs = REPO / "scripts" / "configs"
    recipe = yaml.safe_load((configs / "imitation.yml").read_text())["cost_sensitive"]
    # stage 3: a checkpoint of PPO on the batched env (scripts/configs/ppo_batched.yml)
    batched = yaml.safe_load((configs / "ppo_batched.yml").read_text())["TactileExploration-v0"]
    assert manifest["trainer"] == "rl_zoo3" and manifest["batched"] == "vector_entry_point"
    assert manifest["conf_file"] == "scripts/configs/ppo_batched.yml"
    assert manifest["env_kwargs"] == recipe["env_kwargs"] == batched["env_kwargs"]
    assert manifest["config"]["policy"] == batched["policy"]
    ckpt = manifest["checkpoint"]
    assert ckpt["num_timesteps"] == manifest["num_timesteps_done"] == 458752
    assert ckpt["files"]["model.zip"] == manifest["model_sha256"]
    assert manifest["n_timesteps"] == 1_000_000
    assert manifest["run_command"].startswith("python scripts/train.py --env TactileExploration-v0")
    # stage 2: PPO (scripts/configs/ppo.yml) on the recipe's env, from the imitation model
    stage2 = manifest["init_from"]
    assert stage2["num_timesteps"] == 16384 and "-n 16384" in stage2["command"]
    assert manifest["total_timesteps"] == 458752 + 16384
    # stage 1: the imitation rounds of the recipe
    parent = stage2["parent"]
    assert parent["trainer"] == "imitation" and parent["env_kwargs"] == recipe["env_kwargs"]
    assert parent["command"].startswith("python scripts/imitate.py --recipe cost_sensitive")
    imitation = parent["imitation"]
    assert imitation["dagger"] == recipe["dagger"] and imitation["oracle"] == recipe["oracle"]
    rounds = imitation["rounds"]
    assert [r["states"] for r in rounds] == list(np.cumsum(recipe["dagger"]["states_per_round"]))
    assert imitation["labelled_states"] == rounds[-1]["states"]
    assert all("heldout_captured" in r for r in rounds)
    assert len(manifest["recipe"]["stages"]) == len(manifest["recipe"]["commands"]) == 3
    # trained on the suite's train split only: the test split and the benchmark shapes are unseen
    assert manifest["env_kwargs"]["object"] == "suite:train"


def test_learned_loads_it_at_other_grid_and_candidate_counts(manifest: dict) -> None:
    kw = dict(manifest["env_kwargs"], object="suite:test", R=16, K=32, touch_budget=3)
    env = gym.make("TactileExploration-v0", **kw)
    try:
        policy = make_policy(f"learned:{AGENT}", env, seed=0)
        assert isinstance(policy, LearnedPolicy) and policy.size_agnostic
        obs, _ = env.reset(seed=0)
        first = policy.act(obs)
        assert first == policy.act(obs)  # deterministic
        assert obs["candidate_mask"][int(first)] == 1
        rows = run_episode(env, policy, seed=0)
        assert len(rows) == 4
    finally:
        env.close()


@pytest.mark.slow
def test_the_agent_beats_random_touches_on_unseen_objects(manifest: dict) -> None:
    kw = dict(manifest["env_kwargs"], object="suite:test", touch_budget=20)
    env = gym.make("TactileExploration-v0", **kw)
    finals: dict[str, list[float]] = {"agent": [], "random": []}
    try:
        for name, policy in (
            ("agent", make_policy(f"learned:{AGENT}", env, seed=0)),
            ("random", make_policy("random", env, seed=0)),
        ):
            for seed in range(SEEDS):
                rows = run_episode(env, policy, seed=seed)
                finals[name].append(rows[-1]["chamfer_norm"])
    finally:
        env.close()
    agent, random = np.asarray(finals["agent"]), np.asarray(finals["random"])
    wins = int(np.sum(agent < random))
    print(
        f"20-touch chamfer_norm over {SEEDS} seeds: agent {agent.mean():.4f}, random "
        f"{random.mean():.4f}; the agent lower on {wins}"
    )
    # Paired by seed (the same object and placement), not by the mean: one episode whose estimate
    # nearly loses its surface (0.08-0.23 for both policies on seed 1) dominates a mean of a few,
    # and rounding-level differences between machines move it by 3x. Measured: lower on 10 of 12
    # (suite:test, seeds 0-11, 20 touches; means 0.0249 vs 0.0415; the previous agent: 11 of 12,
    # 0.0266); a policy no better than random is lower on 9 or more of 12 with probability 0.07.
    assert wins >= 9, finals


SEEDS = 12
