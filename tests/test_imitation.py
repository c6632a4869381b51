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
    LabelJob,
    LabelledStates,
    agreement,
    captured_gain,
    captured_shares,
    chance_agreement,
    clone,
    collect,
    dagger,
    run_jobs,
)
from policies.rollout import make_policy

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

    for name in ("TactileExploration-v0", "smoke", "cost_sensitive"):
        recipe = load_recipe(DEFAULT_CONFIG, name)
        assert recipe["ppo_conf"].is_file() and recipe["env_id"] == "TactileExploration-v0"
    with pytest.raises(ValueError, match="no recipe 'nope'"):
        load_recipe(DEFAULT_CONFIG, "nope")
    bad = tmp_path / "bad.yml"
    bad.write_text("r:\n  dagger: {rounds: 2, epoch: 3}\n")
    with pytest.raises(ValueError, match="unknown dagger keys \\['epoch'\\]"):
        load_recipe(bad, "r")


# ---------------------------------------------------------------- cost-sensitive imitation
@pytest.fixture(scope="module")
def with_gains():
    env = gym.make("TactileExploration-v0", **KW)
    oracle = GreedyOracle.for_env(env, max_evaluations=None)
    try:
        train = collect(env, oracle, 160, seed=0, gains=True)
        held = collect(env, oracle, 64, seed=500, gains=True)
        yield env, oracle, train, held
    finally:
        env.close()


def test_candidate_gains_are_the_look_ahead_errors(with_gains) -> None:
    env, oracle, _, _ = with_gains
    obs, _ = env.reset(seed=3)
    oracle.reset(3)
    gains = oracle.candidate_gains()
    task = env.unwrapped.task
    e0 = task.metrics["chamfer_norm"]
    valid = np.flatnonzero(obs["candidate_mask"])
    assert np.all(np.isnan(np.delete(gains, valid)))
    for k in valid:  # a direct copy + touch + metric, candidate by candidate
        line = task.line_for_candidate(int(k))
        after = task.copy()
        after.apply(line, env.unwrapped.simulate_touch(line))
        assert gains[k] == pytest.approx(e0 - after.metrics["chamfer_norm"], rel=1e-9, abs=1e-12)
    # the exact oracle picks the candidate of the largest gain
    assert int(oracle.act(obs)) == int(np.nanargmax(gains))


def test_shares_and_the_labels_of_gain_states(with_gains, tmp_path: Path) -> None:
    _, _, train, _ = with_gains
    assert train.gains.shape == (160, KW["K"])
    best = np.nanmax(train.gains, axis=1)
    np.testing.assert_array_equal(train.actions, np.nanargmax(train.gains, axis=1))
    shares = train.shares()
    ok = best > 1e-12
    np.testing.assert_allclose(shares[ok], train.gains[ok] / best[ok, None])
    assert np.all(np.isnan(shares[~ok]))
    np.testing.assert_allclose(np.nanmax(shares[ok], axis=1), 1.0)
    path = tmp_path / "gains.npz"
    train.save(path)
    back = LabelledStates.load(path)
    np.testing.assert_array_equal(back.gains, train.gains)
    both = back + train.subset(np.arange(5))
    assert len(both) == 165 and both.gains.shape == (165, KW["K"])
    with pytest.raises(ValueError, match="with and without gains"):
        LabelledStates(train.observations, train.actions) + train
    with pytest.raises(ValueError, match="no gains"):
        LabelledStates(train.observations, train.actions).shares()


def test_cost_sensitive_cloning_captures_more_of_the_oracles_gain(with_gains) -> None:
    env, _, train, held = with_gains
    model = _model(env, seed=2)
    before = captured_gain(model, held)
    losses = clone(model, train, epochs=40, batch_size=32, learning_rate=3e-3, loss="gains")
    after = captured_gain(model, held)
    uniform = float(np.mean(np.nanmean(held.shares(), axis=1)))
    mf = make_policy("multi_fidelity", env)
    picks = [int(mf.act({k: v[i] for k, v in held.observations.items()})) for i in range(len(held))]
    mf_captured = float(np.mean(captured_shares(np.array(picks), held)))
    assert losses[-1] < 0.8 * losses[0]
    assert captured_gain(model, train) > 0.4
    # held-out states (other episodes and placements), measured: 0.24 after cloning, -0.15
    # before, 0.14 for the thesis sampler's choice and -1.80 for a uniform one (a miss costs
    # several times the best gain)
    assert after > mf_captured + 0.03 and after > before + 0.2 and after > uniform, (
        before,
        after,
        mf_captured,
        uniform,
    )
    # the captured share agrees with a direct sum over the greedy choices
    shares = held.shares()
    direct = []
    for i in range(len(held)):
        if np.isnan(shares[i]).all():
            continue
        k, _ = model.predict(
            {key: v[i] for key, v in held.observations.items()}, deterministic=True
        )
        direct.append(np.nan_to_num(shares[i, int(k)]))
    assert after == pytest.approx(float(np.mean(direct)), abs=1e-12)
    with pytest.raises(ValueError, match="loss must be"):
        clone(model, train, loss="hinge")


@pytest.mark.determinism
def test_label_jobs_give_the_same_states_in_worker_processes() -> None:
    oracle = {"max_evaluations": None}
    jobs = [
        LabelJob(KW, 6, seed, oracle, beta=0.5, walker="multi_fidelity", gains=True)
        for seed in (0, 1000)
    ]
    here = run_jobs(jobs, workers=1)
    there = run_jobs(jobs, workers=2)
    np.testing.assert_array_equal(here.gains, there.gains)
    np.testing.assert_array_equal(here.observations["mean"], there.observations["mean"])
    # job order, and each job is collect() with its settings
    env = gym.make("TactileExploration-v0", **KW)
    try:
        walker = make_policy("multi_fidelity", env, seed=1000)
        direct = collect(
            env,
            GreedyOracle.for_env(env, seed=1000, **oracle),
            6,
            learner=lambda o: int(walker.act(o)),
            beta=0.5,
            seed=1000,
            gains=True,
        )
    finally:
        env.close()
    np.testing.assert_array_equal(here.gains[6:], direct.gains)
    with pytest.raises(ValueError, match="at least one"):
        run_jobs([])


def test_cost_sensitive_dagger_walks_the_first_walker_then_the_learner(with_gains) -> None:
    env, oracle, _, _ = with_gains
    model = _model(env, seed=3)
    data, log = dagger(
        env,
        oracle,
        model,
        rounds=2,
        states_per_round=12,
        validation_states=6,
        epochs=2,
        loss="gains",
        first_walker="multi_fidelity",
        first_beta=0.25,
    )
    assert [e["beta"] for e in log] == [0.25, 0.5] and len(data) == 24
    assert data.gains is not None
    assert all(-10.0 < e["heldout_captured"] <= 1.0 for e in log)
    with pytest.raises(ValueError, match="first_walker"):
        dagger(env, oracle, model, rounds=1, first_beta=0.5)
