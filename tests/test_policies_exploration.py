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
    # The env steps under blas_threads=1, the direct copies under the process default: the two
    # differ by BLAS rounding of the float32 grid state (measured 8e-9 relative on an AVX2
    # machine), far below the 3% gap to the second-best candidate here.
    assert info["chamfer_norm"] == pytest.approx(min(errs), rel=1e-6)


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


def _oracle_states(obj: str, seed: int, steps: int):
    """A fixed sequence of states: the env after 0, 1, ... random touches (seeded)."""
    env = gym.make("TactileExploration-v0", object=obj, R=20, K=24, touch_budget=8)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    for _ in range(steps):
        yield env, obs
        obs, *_ = env.step(env.action_space.sample())
    env.close()


def test_fast_oracle_makes_the_exact_oracles_choices() -> None:
    """Measured on 12 states (duck seeds 0, 1 and teapot, 4 touches each): the exact best ranked
    0 or 1 by the screen at every one; here 4 of them with a shortlist of 3 (3 of 24 evaluated)."""
    calls = []
    for obj in ("duck", "teapot"):
        for env, obs in _oracle_states(obj, 0, 2):
            exact = GreedyOracle(env, max_evaluations=None)
            fast = GreedyOracle(env, max_evaluations=None, shortlist=3)
            valid = exact.evaluated_candidates()
            errors = np.array([exact.lookahead(int(k)) for k in valid])  # what exact.act does
            evaluated: list[int] = []

            def counted(k, seen=evaluated, exact_lookahead=fast.lookahead):
                seen.append(k)
                return exact_lookahead(k)

            fast.lookahead = counted
            assert fast.act(obs) == valid[int(np.argmin(errors))]
            calls.append(len(evaluated))
            # the screen orders the candidates like the exact errors (measured Spearman >= 0.56)
            proxy = fast.screen(valid)
            rank = np.argsort(np.argsort(proxy)), np.argsort(np.argsort(errors))
            assert np.corrcoef(*rank)[0, 1] > 0.4
            np.testing.assert_array_equal(proxy, fast.screen(valid))  # deterministic
    assert calls == [3] * 4


def test_fast_oracle_arguments_are_checked() -> None:
    env = gym.make("TactileExploration-v0", **SMALL)
    with pytest.raises(ValueError, match="shortlist"):
        GreedyOracle(env, shortlist=0)
    with pytest.raises(TypeError, match="shortlist"):
        GreedyOracle(env, shortlist=2.5)
    with pytest.raises(ValueError, match="screen_points"):
        GreedyOracle(env, shortlist=2, screen_points=2)
    with pytest.raises(ValueError, match="shortlist_margin needs a shortlist"):
        GreedyOracle(env, shortlist_margin=0.2)
    with pytest.raises(ValueError, match="shortlist_margin"):
        GreedyOracle(env, shortlist=4, shortlist_margin=-0.1)
    # adaptive size: within 0.2 (median - best) of the best, between 1 and shortlist
    adaptive = GreedyOracle(env, shortlist=4, shortlist_margin=0.2)
    proxy = np.array([5.0, 1.0, 1.1, 3.0, 1.3, 9.0, 4.0])  # median 3, spread 2, bound 1.4
    assert adaptive.shortlist_size(proxy) == 3
    assert adaptive.shortlist_size(np.array([1.0, 2.0, 3.0, 4.0])) == 1
    assert adaptive.shortlist_size(np.ones(6)) == 4
    assert GreedyOracle(env, shortlist=2).shortlist_size(proxy) == 2


def test_queue_only_copy_queues_the_rows_a_real_copy_applies() -> None:
    for env, _ in _oracle_states("duck", 1, 1):
        task = env.unwrapped.task
        for k in range(4):
            line = task.line_for_candidate(k)
            result = env.unwrapped.simulate_touch(line)
            queued = task.copy(queue_only=True)
            queued.apply(line, result)
            pts, vals, _, kinds = queued.estimator.posterior.pending_observations()
            real = task.copy()
            real.apply(line, result)
            x, y = real.estimator.posterior.observations
            n = len(x) - len(pts)
            np.testing.assert_array_equal(pts, x[n:])
            np.testing.assert_array_equal(vals, y[n:])
            assert kinds.tolist() == [0] * len(pts)
        # the episode itself is untouched by either copy
        assert task.estimator.posterior.n_observations == n
