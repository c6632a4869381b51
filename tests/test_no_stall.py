"""No policy can stall: an unreachable or repeated touch changes what the next decision sees.

With physics touches the arm cannot reach some candidates, and a touch on an already touched spot
adds nothing; before the exploration episode excluded such targets, a deterministic policy chose
the same dead end again and again (5 of 8 steps unreachable on the duck). Every shipped policy is
run here on the duck and on a concave object (a mug: hollow body and handle).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from policies import make_policy

REPO = Path(__file__).resolve().parent.parent
POLICY_NAMES = (
    "random",
    "max_variance",
    "mutual_information",
    "multi_fidelity",
    "greedy_oracle",
    f"learned:{REPO / 'assets' / 'checkpoints' / 'exploration_ppo.zip'}",
)


def _dead_ends(env: gym.Env, name: str, steps: int) -> tuple[list[np.ndarray], list[str]]:
    kwargs = {"max_evaluations": 8} if name == "greedy_oracle" else {}
    policy = make_policy(name, env, seed=0, **kwargs)
    policy.reset(0)
    obs, _ = env.reset(seed=0)
    task = env.unwrapped.task
    dead, outcomes = [], []
    for _ in range(steps):
        obs, _, _, _, info = env.step(policy.act(obs))
        outcomes.append(task.last_outcome)
        assert obs["last_touch"][
            ["contact", "repeat", "miss", "unreachable"].index(task.last_outcome)
        ]
        if task.last_outcome in ("unreachable", "repeat"):
            dead.append(task.region.to_normalised(info["target"]))
    return dead, outcomes


@pytest.mark.slow
@pytest.mark.parametrize("obj", ["duck", "mug_blue"])
def test_no_policy_chooses_a_dead_end_twice_in_physics(obj: str) -> None:
    env = gym.make(
        "TactileExploration-v0", object=obj, R=16, K=32, touch_model="physics", touch_budget=8
    )
    summary = {}
    try:
        for name in POLICY_NAMES:
            dead, outcomes = _dead_ends(env, name, steps=8)
            radius = env.unwrapped.task.exclusion_radius
            summary[name.split(":")[0]] = outcomes
            for i in range(len(dead)):
                for j in range(i):
                    d = float(np.linalg.norm(dead[i] - dead[j]))
                    assert d > radius, (name, obj, outcomes, d)
    finally:
        env.close()
    # The check above is not vacuous: physics touches on these objects do meet dead ends.
    assert any(o in ("unreachable", "repeat") for v in summary.values() for o in v), summary


def test_repeated_target_leaves_the_candidate_set() -> None:
    env = gym.make("TactileExploration-v0", object="sphere", R=16, K=32, touch_budget=6)
    env.reset(seed=0)
    task = env.unwrapped.task
    line = task.line_for_candidate(0)
    contact = env.unwrapped.simulate_touch(line)
    assert contact.status == "contact"
    assert task.apply(line, contact) == "contact"
    # The same touch again lands on the same spot: a repeat, and its target is excluded.
    assert task.apply(line, contact) == "repeat"
    cand = task.candidates
    d = np.linalg.norm(
        task.region.to_normalised(cand.points) - task.region.to_normalised(line.target), axis=1
    )
    assert d[cand.mask.astype(bool)].min() > task.exclusion_radius
    # The observation says what happened.
    obs = env.unwrapped._obs()
    np.testing.assert_array_equal(obs["last_touch"], [0, 1, 0, 0])


def test_unreachable_target_is_excluded_and_adds_no_evidence() -> None:
    env = gym.make("TactileExploration-v0", object="sphere", R=16, K=32, touch_budget=6)
    env.reset(seed=0)
    task = env.unwrapped.task
    n_obs = task.estimator.posterior.n_observations
    line = task.line_for_candidate(3)

    class Unreachable:
        status, point = "unreachable", None

    assert task.apply(line, Unreachable()) == "unreachable"
    assert task.estimator.posterior.n_observations == n_obs
    assert len(task.excluded_targets) == 1
    np.testing.assert_allclose(task.excluded_targets[0], line.target)
    cand = task.candidates
    d = np.linalg.norm(
        task.region.to_normalised(cand.points) - task.region.to_normalised(line.target), axis=1
    )
    assert d[cand.mask.astype(bool)].min() > task.exclusion_radius


def test_lookahead_copy_is_independent_and_exact() -> None:
    """``task.copy().apply(...)`` is what the env's own step does, and leaves the task alone."""
    env = gym.make("TactileExploration-v0", object="duck", R=16, K=32, touch_budget=6)
    env.reset(seed=1)
    base = env.unwrapped
    task = base.task
    before = dict(task.metrics)
    line = task.line_for_candidate(5)
    look = task.copy()
    look.apply(line, base.simulate_touch(line))
    assert task.metrics == before
    _, _, _, _, info = env.step(5)
    assert info["chamfer_norm"] == pytest.approx(look.metrics["chamfer_norm"], rel=1e-12)
