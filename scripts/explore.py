"""The main job: explore an object by touch with the thesis sampler and compare it with baselines.

By default the built-in rubber-duck-like object is explored for 50 touches by the multi-fidelity
sampler (thesis Table 3.2), the mutual-information-only sampler (Table 3.1) and random touches, on
the same object, seed and noise; the script prints the Hausdorff, featured-area Hausdorff and
Chamfer distances after 10/20/50 touches and writes PNGs (reconstructions and error curves).

    tactile-explore                               # defaults
    tactile-explore --object path/to/bunny.obj --up-axis y --out outputs/bunny   # a y-up mesh
    python -m tactile_scripts.explore --policy multi_fidelity --touch-model physics --budget 5
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

DEFAULT_POLICIES = ("multi_fidelity", "mutual_information", "random")
REPORT_AT = (10, 20, 50)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="tactile-explore", description=__doc__.split("\n\n")[0])
    p.add_argument("--object", default="duck", help="built-in name or mesh path (default: duck)")
    p.add_argument(
        "--policy",
        action="append",
        help=f"policy to run (repeatable; default: {', '.join(DEFAULT_POLICIES)})",
    )
    p.add_argument(
        "--up-axis",
        choices=("x", "y", "z"),
        default=None,
        help="up axis of a mesh file (the shared bunny/spot/armadillo/teapot are y-up)",
    )
    p.add_argument("--budget", type=int, default=50, help="touches after the initial six")
    p.add_argument("--noise", type=float, default=0.0, help="contact noise std (m)")
    p.add_argument("--touch-model", choices=("ray", "physics"), default="ray")
    p.add_argument("--initial", choices=("axes", "extremes"), default="axes")
    p.add_argument("--R", type=int, default=41, help="grid resolution (thesis: 41)")
    p.add_argument("--K", type=int, default=256, help="candidates per step")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="outputs/explore", help="output folder for CSV/JSON/PNGs")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import gymnasium as gym
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # many small factorisations per touch: one BLAS thread is fastest

    import tactile_envs  # noqa: F401 - registers the envs
    from policies.rollout import make_policy, run_episode
    from tactile_envs.io import atomic_write_json
    from tactile_envs.viz import plot_error_curves

    policies = args.policy or list(DEFAULT_POLICIES)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make(
        "TactileExploration-v0",
        object=args.object,
        object_kwargs={"up_axis": args.up_axis} if args.up_axis else None,
        R=args.R,
        K=args.K,
        touch_budget=args.budget,
        touch_model=args.touch_model,
        contact_noise=args.noise,
        initial_touches=args.initial,
        max_episode_steps=args.budget,
    )
    results: dict[str, list[dict]] = {}
    try:
        for name in policies:
            policy = make_policy(name, env, seed=args.seed)
            rows = run_episode(env, policy, seed=args.seed)
            results[name] = rows
            if not args.no_plots:
                env.unwrapped.save_reconstruction(
                    str(out / f"reconstruction_{name}.png"), policy=name
                )
            last = rows[-1]
            print(
                f"{name:>20s}: {last['step']} touches, Hausdorff {last['hausdorff_norm']:.4f}, "
                f"Chamfer {last['chamfer_norm']:.4f} (normalised by the bbox diagonal)",
                flush=True,
            )
    finally:
        env.close()

    at = [s for s in REPORT_AT if s <= args.budget] or [args.budget]
    print()
    print(
        f"object {args.object!r}, seed {args.seed}, noise {args.noise} m, "
        f"{args.touch_model} touches"
    )
    header = f"{'policy':>20s} | " + " | ".join(
        f"{m} @{s}" for m in ("Hausdorff", "featHausd", "Chamfer") for s in at
    )
    print(header)
    print("-" * len(header))
    for name, rows in results.items():
        by_step = {r["step"]: r for r in rows}
        cells = []
        for key in ("hausdorff_norm", "featured_hausdorff_norm", "chamfer_norm"):
            for s in at:
                r = by_step.get(s, rows[-1])
                cells.append(f"{r[key]:>{len('Hausdorff @') + len(str(s)) - 1}.4f}")
        print(f"{name:>20s} | " + " | ".join(cells))
    print("(distances as a fraction of the object's bounding-box diagonal)")

    atomic_write_json(out / "explore_results.json", {"args": vars(args), "results": results})
    if not args.no_plots:
        for key, label in (
            ("chamfer_norm", "Chamfer / diagonal"),
            ("hausdorff_norm", "Hausdorff / diagonal"),
        ):
            curves = {n: np.array([[r[key] for r in rows]]) for n, rows in results.items()}
            plot_error_curves(out / f"curve_{key}.png", curves, ylabel=label, title=args.object)
    print(f"wrote {out}/explore_results.json and PNGs", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
