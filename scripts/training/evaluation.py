"""The trained model against random actions on the same seeds (the manifest's ``final_eval``)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["evaluate_against_random"]


def _make_env(env_id: str, env_kwargs: dict[str, Any]) -> gym.Env:
    import tactile_envs  # noqa: F401 - registers the env ids

    return gym.make(env_id, **env_kwargs)


def evaluate_against_random(
    model: Any, env_id: str, env_kwargs: dict[str, Any], seeds: Any
) -> dict[str, Any]:
    """Seeded episodes of the trained model and of :class:`policies.RandomTouch` (same seeds).

    On ``TactileExploration-v0``: the env's unscaled metrics, mean final normalised Chamfer and
    Hausdorff distance, mean return (sum of error decreases) and the learned-minus-random
    Chamfer difference; on other envs the mean return of the model and of uniform random actions.
    """
    from policies import RandomTouch, run_episode
    from policies.learned import LearnedPolicy

    if env_id != "TactileExploration-v0":
        return _returns_against_random(model, env_id, env_kwargs, seeds)
    env = _make_env(env_id, env_kwargs)
    seeds = [int(s) for s in seeds]
    out: dict[str, Any] = {"seeds": seeds}
    try:
        for label, pol in (
            ("learned", LearnedPolicy(model, action_space=env.action_space)),
            ("random", RandomTouch.for_env(env)),
        ):
            finals, returns, hd = [], [], []
            for s in seeds:
                rows = run_episode(env, pol, seed=s)
                finals.append(rows[-1]["chamfer_norm"])
                hd.append(rows[-1]["hausdorff_norm"])
                returns.append(sum(r.get("reward", 0.0) for r in rows))
            out[label] = {
                "final_chamfer_norm": float(np.mean(finals)),
                "final_hausdorff_norm": float(np.mean(hd)),
                "return": float(np.mean(returns)),
                "per_seed_final_chamfer_norm": [float(v) for v in finals],
            }
    finally:
        env.close()
    out["chamfer_norm_learned_minus_random"] = (
        out["learned"]["final_chamfer_norm"] - out["random"]["final_chamfer_norm"]
    )
    return out


def _returns_against_random(
    model: Any, env_id: str, env_kwargs: dict[str, Any], seeds: Any
) -> dict[str, Any]:
    """Mean return of the model (deterministic) and of uniform random actions, same seeds."""
    env = _make_env(env_id, env_kwargs)
    seeds = [int(s) for s in seeds]
    out: dict[str, Any] = {"seeds": seeds}
    try:
        for label in ("learned", "random"):
            returns = []
            for s in seeds:
                obs, _ = env.reset(seed=s)
                env.action_space.seed(s)
                total, done = 0.0, False
                while not done:
                    if label == "learned":
                        action, _ = model.predict(obs, deterministic=True)
                    else:
                        action = env.action_space.sample()
                    obs, reward, terminated, truncated, _ = env.step(action)
                    total += float(reward)
                    done = terminated or truncated
                returns.append(total)
            out[label] = {"return": float(np.mean(returns)), "per_seed_return": returns}
    finally:
        env.close()
    return out
