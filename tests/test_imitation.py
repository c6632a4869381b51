"""Behaviour cloning / DAgger of the look-ahead oracle (policies.imitation), measured."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tactile_envs  # noqa: F401
from policies.exploration import GreedyOracle
from policies.extractors import CandidateActorCriticPolicy
from policies.imitation import (
    LabelledStates,
    agreement,
    chance_agreement,
    clone,
    collect,
    dagger,
)

KW = dict(
    object=["rounded_box", "cylinder", "torus", "teapot"],
    R=16,
    K=16,
    touch_budget=8,
    randomize_pose=True,
)
NET = dict(
    features_extractor_kwargs=dict(hidden=32, context_dim=32, grid="pool", pool=4), vf_arch=[64]
)


def _model(env, seed: int = 0):
    from stable_baselines3 import PPO

    return PPO(CandidateActorCriticPolicy, env, seed=seed, device="cpu", policy_kwargs=NET)


@pytest.fixture(scope="module")
def labelled():
    env = gym.make("TactileExploration-v0", **KW)
    oracle = GreedyOracle.for_env(env, max_evaluations=None)
    try:
        yield env, oracle, collect(env, oracle, 192, seed=0), collect(env, oracle, 64, seed=500)
    finally:
        env.close()


def test_bc_raises_agreement_with_the_oracle_on_held_out_states(labelled) -> None:
    env, _, train, held = labelled
    model = _model(env)
    before = agreement(model, held)
    losses = clone(model, train, epochs=60, batch_size=32, learning_rate=3e-3)
    after = agreement(model, held)
    chance = chance_agreement(held)
    assert losses[-1] < 0.8 * losses[0]
    assert agreement(model, train) > 0.4
    # held-out states (other episodes and placements): measured 0.33 against 0.06 for a uniform
    # choice among the valid candidates; the floor is 3x chance and above the untrained network
    assert after >= 3.0 * chance and after > before + 0.08, (before, after, chance)


def test_collect_is_deterministic_and_labels_are_the_oracles(labelled, tmp_path: Path) -> None:
    env, oracle, train, _ = labelled
    again = collect(env, oracle, 12, seed=0)
    np.testing.assert_array_equal(again.actions, train.actions[:12])
    np.testing.assert_array_equal(again.observations["mean"], train.observations["mean"][:12])
    # each label is the oracle's choice in that state: replay the first episode
    obs, _ = env.reset(seed=0)
    oracle.reset(0)
    assert int(oracle.act(obs)) == train.actions[0]
    path = tmp_path / "states.npz"
    train.save(path)
    back = LabelledStates.load(path)
    np.testing.assert_array_equal(back.actions, train.actions)
    assert set(back.observations) == set(train.observations)
    with pytest.raises(ValueError, match="beta"):
        collect(env, oracle, 4, beta=1.5)
    with pytest.raises(ValueError, match="learner"):
        collect(env, oracle, 4, beta=0.5)


def test_dagger_rounds_aggregate_states_visited_by_the_learner(labelled) -> None:
    env, oracle, _, _ = labelled
    model = _model(env, seed=1)
    data, log = dagger(
        env, oracle, model, rounds=2, states_per_round=16, validation_states=8, epochs=2
    )
    assert [e["beta"] for e in log] == [1.0, 0.5]
    assert [e["states"] for e in log] == [16, 32] and len(data) == 32
    assert all(0.0 <= e["heldout_agreement"] <= 1.0 for e in log)


def test_imitation_recipes_load_and_bad_ones_are_named(tmp_path: Path) -> None:
    from tactile_scripts.imitate import DEFAULT_CONFIG, load_recipe

    for name in ("TactileExploration-v0", "smoke"):
        recipe = load_recipe(DEFAULT_CONFIG, name)
        assert recipe["ppo_conf"].is_file() and recipe["env_id"] == "TactileExploration-v0"
    with pytest.raises(ValueError, match="no recipe 'nope'"):
        load_recipe(DEFAULT_CONFIG, "nope")
    bad = tmp_path / "bad.yml"
    bad.write_text("r:\n  dagger: {rounds: 2, epoch: 3}\n")
    with pytest.raises(ValueError, match="unknown dagger keys \\['epoch'\\]"):
        load_recipe(bad, "r")
