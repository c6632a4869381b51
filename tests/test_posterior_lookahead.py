"""PosteriorLookahead: the one-step look-ahead on posterior samples (a teacher with no truth)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tactile_envs  # noqa: F401
from policies import GreedyOracle, MultiFidelity, PosteriorLookahead, make_policy

KW = dict(R=20, K=32, randomize_pose=True, touch_budget=20, max_episode_steps=20)


def _env_after(obj: str, seed: int, touches: int):
    env = gym.make("TactileExploration-v1", object=obj, **KW)
    obs, _ = env.reset(seed=seed)
    mf = MultiFidelity.for_env(env)
    for _ in range(touches):
        obs, *_ = env.step(mf.act(obs))
    return env, obs


def test_the_choice_depends_on_the_posterior_only() -> None:
    """Perturbing the hidden truth (another object's surface, occupancy and touch caster in place
    of the episode's) leaves the gains unchanged to the bit; the same seed gives the same gains,
    another seed other samples."""
    env, _ = _env_after("suite:8200", 0, 5)
    other, _ = _env_after("duck", 3, 0)
    gains = PosteriorLookahead.for_env(env, seed=7, n_samples=4).candidate_gains()
    base, alien = env.unwrapped, other.unwrapped
    task = base.task
    task.reference, task.occupancy = alien.task.reference, alien.task.occupancy
    task.metric_reference = alien.task.reference
    base._ray = alien._ray
    base.simulate_touch = None  # any use of the true touch would now raise
    again = PosteriorLookahead.for_env(env, seed=7, n_samples=4).candidate_gains()
    np.testing.assert_array_equal(again, gains)
    moved = PosteriorLookahead.for_env(env, seed=8, n_samples=4).candidate_gains()
    assert not np.array_equal(moved, gains)
    env.close()
    other.close()


def test_its_picks_gain_more_than_a_random_candidate_by_the_true_look_ahead() -> None:
    """On a held-out suite object and the duck, over 6 states each, the true one-step gain of
    the teacher's pick (exact look-ahead on the ground truth) beats the mean true gain of the
    valid candidates (what a random pick gets in expectation) at least twice over."""
    picked, average = [], []
    for obj, seed in (("suite:8203", 1), ("duck", 2)):
        env, obs = _env_after(obj, seed, 4)
        teacher = PosteriorLookahead.for_env(env, seed=0, n_samples=8)
        oracle = GreedyOracle.for_env(env, max_evaluations=None)
        for _ in range(6):
            true = oracle.candidate_gains()
            k = teacher.act(obs)
            picked.append(true[k])
            average.append(np.nanmean(true))
            obs, *_ = env.step(k)
        env.close()
    # measured: 0.0019 against 0.0006 (normalised Chamfer), 3x
    assert np.mean(picked) > 2.0 * np.mean(average) > 0.0, (picked, average)


def test_options_by_name_and_bad_options() -> None:
    env = gym.make("TactileExploration-v1", object="sphere", **KW)
    env.reset(seed=0)
    policy = make_policy("posterior_lookahead:n_samples=3,screen_points=64", env, seed=0)
    assert (policy.n_samples, policy.screen_points) == (3, 64)
    with pytest.raises(ValueError, match="n_samples"):
        make_policy("posterior_lookahead:n_samples=0", env)
    with pytest.raises(ValueError, match="key=value"):
        make_policy("posterior_lookahead:4", env)
    with pytest.raises(ValueError, match="unexpected keyword"):
        make_policy("posterior_lookahead:samples=4", env)
    with pytest.raises(ValueError, match="must be a number"):
        make_policy("posterior_lookahead:n_samples=many", env)
    env.close()
