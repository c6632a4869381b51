"""How wide the GPIS posterior is about where the surface lies, measured on training objects.

At the true surface the latent function is zero, so if the posterior were calibrated its
standardised mean ``z = mu(x) / sigma(x)`` at true-surface points would have unit variance. The
script walks ``--episodes`` episodes of ``TactileExploration-v1`` on suite:train objects (random
placements; the thesis sampler and random touches alternate as the walker) and prints, after
``--checkpoints`` touches, the RMS of ``z`` over the episodes' metric reference points, pooled and
per touch count. The pooled RMS is the ``spread`` that calibrates posterior samples
(:class:`tactile_envs.gpis.PosteriorSamples`, :class:`policies.PosteriorLookahead`): the
posterior of the same GP with ``sigma_0^2`` and the noise scaled by ``spread^2`` has the same mean
and a ``spread``-times narrower spread. The truth is read here, on training objects only, to fit
one number per prior; nothing at decision time reads it.

    python scripts/posterior_spread.py --prior-mean sphere
    python scripts/posterior_spread.py --prior-mean learned
"""

from __future__ import annotations

import json
import os

import numpy as np

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "egl")


def spread_table(
    *,
    prior_mean: str,
    episodes: int,
    checkpoints: list[int],
    R: int,
    K: int,
    first_id: int = 0,
    id_step: int = 37,
) -> dict[int, float]:
    """RMS of ``mu / sigma`` at true-surface points after each checkpoint (key 0: pooled)."""
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies import MultiFidelity, RandomTouch
    from tactile_envs.threads import blas_limit

    budget = max(checkpoints)
    sums: dict[int, list[float]] = {c: [] for c in checkpoints}
    with blas_limit(1):
        for i in range(episodes):
            env = gym.make(
                "TactileExploration-v1",
                object=f"suite:{first_id + i * id_step}",
                R=R,
                K=K,
                randomize_pose=True,
                touch_budget=budget,
                max_episode_steps=budget,
                metric_points=500,
                prior_mean=prior_mean,
            )
            obs, _ = env.reset(seed=i)
            walker = (MultiFidelity if i % 2 == 0 else RandomTouch).for_env(env, seed=i)
            for step in range(1, budget + 1):
                obs, _, terminated, truncated, _ = env.step(walker.act(obs))
                if step in sums:
                    task = env.unwrapped.task
                    pts = task.region.to_normalised(task.metric_reference.points)
                    mean, var = task.estimator.posterior.predict(pts)
                    sums[step].append(float(np.mean(mean**2 / np.maximum(var, 1e-12))))
                if terminated or truncated:
                    break
            env.close()
    table = {c: float(np.sqrt(np.mean(v))) for c, v in sums.items() if v}
    table[0] = float(np.sqrt(np.mean([x for v in sums.values() for x in v])))
    return table


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument("--prior-mean", default="sphere", help="sphere, learned or learned:PATH")
    p.add_argument("--episodes", type=int, default=12, help="suite:train episodes")
    p.add_argument(
        "--checkpoints", type=int, nargs="+", default=[5, 10, 20, 30], help="touch counts"
    )
    p.add_argument("--R", type=int, default=24, help="GPIS grid resolution per axis")
    p.add_argument("--K", type=int, default=64, help="candidates per step")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    args = p.parse_args(argv)
    if args.episodes < 1 or min(args.checkpoints) < 1:
        p.error("--episodes and every --checkpoints value must be >= 1")
    table = spread_table(
        prior_mean=args.prior_mean,
        episodes=args.episodes,
        checkpoints=sorted(set(args.checkpoints)),
        R=args.R,
        K=args.K,
    )
    if args.json:
        print(json.dumps({"prior_mean": args.prior_mean, "rms_z": table}))
        return 0
    print(f"prior_mean={args.prior_mean}: RMS of mu/sigma at true-surface points (suite:train)")
    for c in sorted(k for k in table if k):
        print(f"  after {c:3d} touches: {table[c]:.3f}")
    print(f"  pooled (the calibrated spread): {table[0]:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
