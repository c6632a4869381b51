"""Record (or check) a short trajectory digest of ``TactileExploration-v0`` on the duck.

The digest pins the episode's behaviour: for a few seeded policies, per step, the action, the
reward, the headline metrics and summary statistics of every observation array. It was recorded
before the exploration episode moved into :class:`tactile_envs.task.ExplorationTask`, and
``tests/test_trajectory_digest.py`` checks that the refactored code reproduces it.

Run ``python tests/_trajectory_digest.py --write`` only when a change of behaviour is intended.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

DIGEST_PATH = Path(__file__).resolve().parent / "data" / "trajectory_digest.json"
#: Observation keys that existed when the digest was recorded (later keys are not compared).
OBS_KEYS = ("mean", "variance", "touches", "touch_count", "candidates", "candidate_mask")
CASES = (
    # (policy, action_type, seed, steps)
    ("multi_fidelity", "candidate", 0, 6),
    ("random", "candidate", 3, 6),
    ("max_variance", "point", 1, 4),
)
ENV_KWARGS = dict(object="duck", R=20, K=32, touch_budget=8)


def _summary(a: np.ndarray) -> list[float]:
    a = np.asarray(a, dtype=np.float64)
    return [
        float(a.sum()),
        float(np.abs(a).sum()),
        float((a * np.arange(a.size).reshape(a.shape) % 7).sum()),
    ]


def record() -> dict:
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies import make_policy

    out = {}
    for name, action_type, seed, steps in CASES:
        env = gym.make("TactileExploration-v0", action_type=action_type, **ENV_KWARGS).unwrapped
        policy = make_policy(name, env, seed=seed)
        policy.reset(seed)
        obs, info = env.reset(seed=seed)
        rows = [
            {"obs": {k: _summary(obs[k]) for k in OBS_KEYS}, "chamfer_norm": info["chamfer_norm"]}
        ]
        for _ in range(steps):
            action = policy.act(obs)
            obs, reward, term, trunc, info = env.step(action)
            rows.append(
                {
                    "action": np.asarray(action, dtype=np.float64).reshape(-1).tolist(),
                    "reward": float(reward),
                    "chamfer_norm": float(info["chamfer_norm"]),
                    "hausdorff_norm": float(info["hausdorff_norm"]),
                    "iou": float(info["iou"]),
                    "miss": bool(info["miss"]),
                    "obs": {k: _summary(obs[k]) for k in OBS_KEYS},
                }
            )
        env.close()
        out[f"{name}/{action_type}/{seed}"] = rows
    return out


if __name__ == "__main__":
    if "--write" in sys.argv:
        DIGEST_PATH.parent.mkdir(parents=True, exist_ok=True)
        DIGEST_PATH.write_text(json.dumps(record(), indent=1))
        print(f"wrote {DIGEST_PATH}")
    else:
        print(json.dumps(record())[:2000])
