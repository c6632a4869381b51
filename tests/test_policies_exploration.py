"""Thesis exploration policies: valid actions, Eq. 3.21-3.23 by hand, measured orderings."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tactile_envs  # noqa: F401
from policies import (
    GreedyOracle,
    MaxVariance,
    MultiFidelity,
    MutualInformation,
    RandomTouch,
    run_episode,
)
from tactile_envs.gpis import multi_fidelity_weight

SMALL = dict(object="sphere", R=16, K=32, touch_budget=4)


@pytest.mark.parametrize("action_type", ["candidate", "point"])
@pytest.mark.parametrize("cls", [RandomTouch, MaxVariance, MutualInformation, MultiFidelity])
def test_every_policy_returns_valid_actions(cls, action_type: str) -> None:
    env = gym.make("TactileExploration-v0", **SMALL, action_type=action_type)
    policy = cls.for_env(env, seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(4):
        a = policy.act(obs)
        assert env.action_space.contains(a), (cls.__name__, a)
        if action_type == "candidate":
            assert obs["candidate_mask"][a] == 1
        obs, *_ = env.step(a)
    env.close()


def test_greedy_oracle_valid_and_not_worse_than_random_one_step() -> None:
    env = gym.make("TactileExploration-v0", **{**SMALL, "object": "duck", "R": 20, "K": 24})
    oracle = GreedyOracle(env, max_evaluations=None)
    obs, info = env.reset(seed=0)
    a = oracle.act(obs)
    assert env.action_space.contains(a)
    task = env.unwrapped.task
    # Direct: every candidate's ray contact added to a copy of the GPIS by hand (contact: y = 0
    # at the contact and y = +1 at the line's start; miss: y = +1 at the target and midpoint).
    errs = []
    cand = task.candidates
    for k in np.flatnonzero(cand.mask)[:24]:
        line = task.line(cand.points[k], -cand.normals[k])
        res = env.unwrapped.simulate_touch(line)
        est = task.estimator.copy()
        if res.status == "contact":
            est.add_touch(res.point, free_space=line.start)
        else:
            est.add_free_space(
                np.stack([line.target, line.start + 0.5 * line.length * line.direction])
            )
        errs.append(task.evaluate(est)["chamfer_norm"])
    _, _, _, _, info = env.step(a)
    assert info["chamfer_norm"] == pytest.approx(min(errs), rel=1e-9)


def test_multi_fidelity_objective_matches_equations() -> None:
    rng = np.random.default_rng(0)
    phi = rng.normal(size=50)
    gamma = rng.uniform(size=50)
    valid = np.ones(50, bool)
    valid[:5] = False
    nu = 0.3
    pol = MultiFidelity()
    k = pol.choose(mi_gain=phi, surface_variation=gamma, valid=valid, nu=nu, variance=phi)
    # Direct: Eq. 3.19/3.20 over the valid candidates, Eq. 3.22, Eq. 3.21, Eq. 3.23.
    p, g = phi[valid], gamma[valid]
    P = (p - p.min()) / (p.max() - p.min())
    G = (g - g.min()) / (g.max() - g.min())
    alpha = np.log(np.sqrt(nu) + 1) / np.log(2)
    assert pol.last_alpha == pytest.approx(alpha)
    T = alpha * P + (1 - alpha) * G
    T[P < 0.5] = -np.inf
    assert k == np.flatnonzero(valid)[int(np.argmax(T))]


def test_alpha_falls_as_touches_accumulate() -> None:
    env = gym.make("TactileExploration-v0", object="duck", R=20, K=48, touch_budget=12)
    rows = run_episode(env, MultiFidelity.for_env(env), seed=0)
    alphas = np.array([r["alpha"] for r in rows])
    assert alphas[-1] < alphas[0] - 0.05
    assert np.all(np.diff(alphas) <= 1e-9), "Eq. 3.22: more touches never raise alpha"
    assert alphas[0] == pytest.approx(multi_fidelity_weight(rows[0]["nu"]))


def test_select_on_gpis_state_directly() -> None:
    env = gym.make("TactileExploration-v0", **SMALL)
    env.reset(seed=0)
    est = env.unwrapped.estimator
    pts = est.surface_points
    k = MutualInformation().select(est, pts)
    feats = est.candidate_features(pts)
    assert k == int(np.argmax(feats["mi_gain"]))
    k = MaxVariance().select(est, pts)
    assert k == int(np.argmax(feats["variance"]))


@pytest.mark.slow
def test_thesis_samplers_beat_random_on_the_duck() -> None:
    """Measured, 5 seeds, 30 touches: MI and MI + curvature reach a lower Chamfer than random."""
    final = {}
    for cls in (RandomTouch, MutualInformation, MultiFidelity):
        errs = []
        for seed in range(5):
            env = gym.make(
                "TactileExploration-v0",
                object="duck",
                R=24,
                K=64,
                touch_budget=30,
                randomize_pose=True,
            )
            rows = run_episode(env, cls.for_env(env, seed=seed), seed=seed)
            errs.append(rows[-1]["chamfer_norm"])
            env.close()
        final[cls.__name__] = float(np.mean(errs))
    assert final["MutualInformation"] < final["RandomTouch"], final
    assert final["MultiFidelity"] < final["RandomTouch"], final
