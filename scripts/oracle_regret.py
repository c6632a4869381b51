"""How much of the look-ahead oracle's one-step gain each exploration policy captures.

Agreement with the oracle's argmax (``policies.imitation.agreement``) says little where several
touches are nearly as good; this measures the choice by its consequence. Episodes of
``TactileExploration-v0`` are walked by ``--walker`` (default the thesis sampler); at every
visited state the exact one-step look-ahead (:meth:`policies.exploration.GreedyOracle.lookahead`:
the touch simulated on the true surface and applied to a copy of the episode) gives the error
``e_k`` after each valid candidate ``k``. With the current error ``e_0`` and the best
``e* = min_k e_k``, a choice ``k`` captures the share ``(e_0 - e_k) / (e_0 - e*)`` of the best
one-step gain (1 = the oracle's choice; 0 = no better than not touching; negative = worse).
States where no touch lowers the error are skipped. For every policy of ``--policies`` the script
prints the mean and median captured share and the agreement with the oracle's argmax over the
same states; ``random`` is the exact expectation over the valid candidates, not a draw. It also
prints how sharp the choice is: the share of candidates within 5% of the best gain.

    python scripts/oracle_regret.py --object suite:train --episodes 4 --R 24 --K 64 \\
        --policies multi_fidelity mutual_information learned:outputs/imitation/a.zip
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "egl")


def regret_table(
    env_kwargs: dict[str, Any],
    policies: list[str],
    *,
    episodes: int,
    seed: int = 0,
    walker: str = "multi_fidelity",
    metric: str = "chamfer_norm",
) -> dict[str, Any]:
    """Per policy: ``captured`` (per-state shares) and ``agreement``; plus ``near_best`` (per
    state, the share of candidates within 5% of the best gain) and ``states``."""
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies.exploration import GreedyOracle
    from policies.rollout import make_policy
    from tactile_envs.threads import blas_limit

    env = gym.make("TactileExploration-v0", **env_kwargs)
    oracle = GreedyOracle.for_env(env, seed=seed, metric=metric, max_evaluations=None)
    walk = make_policy(walker, env, seed=seed)
    scored = {
        name: None if name == "random" else make_policy(name, env, seed=seed) for name in policies
    }
    captured: dict[str, list[float]] = {name: [] for name in policies}
    hits: dict[str, list[bool]] = {name: [] for name in policies}
    near_best: list[float] = []
    try:
        with blas_limit(1):
            for ep in range(episodes):
                obs, _ = env.reset(seed=seed + ep)
                for p in (walk, *[p for p in scored.values() if p is not None]):
                    p.reset(seed + ep)
                done = False
                while not done:
                    valid = np.flatnonzero(np.asarray(obs["candidate_mask"]).astype(bool))
                    e0 = float(env.unwrapped.task.metrics[metric])
                    errs = {int(k): oracle.lookahead(int(k)) for k in valid}
                    best_k = min(errs, key=errs.get)
                    gain = e0 - errs[best_k]
                    if gain > 1e-9:
                        share = {k: (e0 - e) / gain for k, e in errs.items()}
                        near_best.append(float(np.mean([s >= 0.95 for s in share.values()])))
                        for name, pol in scored.items():
                            if pol is None:  # the expectation of a uniform valid choice
                                captured[name].append(float(np.mean(list(share.values()))))
                                hits[name].append(False)
                                continue
                            k = int(pol.act(obs))
                            captured[name].append(float(share.get(k, 0.0)))
                            hits[name].append(k == best_k)
                    obs, _, terminated, truncated, _ = env.step(int(walk.act(obs)))
                    done = terminated or truncated
    finally:
        env.close()
    out: dict[str, Any] = {"states": len(near_best), "near_best": near_best}
    for name in policies:
        out[name] = {
            "captured": captured[name],
            "agreement": float(np.mean(hits[name])) if hits[name] else float("nan"),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument("--object", default="suite:train", help="the env's object (or suite split)")
    p.add_argument("--R", type=int, default=24, help="grid resolution")
    p.add_argument("--K", type=int, default=64, help="candidates per decision")
    p.add_argument("--budget", type=int, default=20, help="touches per episode")
    p.add_argument("--episodes", type=int, default=4, help="episodes walked")
    p.add_argument("--seed", type=int, default=0, help="first episode seed")
    p.add_argument("--walker", default="multi_fidelity", help="the policy that walks the episodes")
    p.add_argument(
        "--policies",
        nargs="+",
        default=["multi_fidelity", "mutual_information", "max_variance", "random"],
        help="policies scored at every visited state (names or learned:PATH)",
    )
    p.add_argument("--metric", default="chamfer_norm", help="the look-ahead's error metric")
    a = p.parse_args(argv)
    kwargs = {
        "object": a.object,
        "R": a.R,
        "K": a.K,
        "touch_budget": a.budget,
        "randomize_pose": True,
    }
    res = regret_table(
        kwargs, a.policies, episodes=a.episodes, seed=a.seed, walker=a.walker, metric=a.metric
    )
    print(
        f"{res['states']} states ({a.episodes} episodes of {a.object}, walked by {a.walker}); "
        f"candidates within 5% of the best one-step gain: "
        f"{100 * float(np.mean(res['near_best'] or [np.nan])):.1f}% in the mean"
    )
    print(f"{'policy':>28s} | captured mean | median | argmax agreement")
    for name in a.policies:
        c = np.asarray(res[name]["captured"], dtype=float)
        agree = res[name]["agreement"] if name != "random" else float("nan")
        print(
            f"{name:>28s} | {np.mean(c):13.3f} | {np.median(c):6.3f} | "
            + ("(expectation)" if name == "random" else f"{agree:.3f}")
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
