"""Evaluate exploration policies: policies x objects x seeds x noise levels, in parallel.

Every run is one episode of ``TactileExploration-v0``; the metrics after every touch go to
``runs.csv`` (one row per run and touch) and ``summary.json`` (mean and std per policy, object,
noise and touch count). PNGs: error-vs-touches curves per policy (mean +- std) for each object,
the estimated shapes side by side (as thesis Figs. 3.5/3.9), the touch locations (Figs. 3.6/3.8)
and nu and alpha vs touches (Fig. 3.10).

    python scripts/evaluate.py --objects duck teapot --policies multi_fidelity random --seeds 5
    python scripts/evaluate.py --objects ../shared/data/meshes/bunny.obj --up-axis y --workers 2
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

METRICS = ("hausdorff_norm", "featured_hausdorff_norm", "chamfer_norm", "fscore", "iou")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--objects", nargs="+", default=["duck"], help="names or mesh paths")
    p.add_argument(
        "--policies",
        nargs="+",
        default=["multi_fidelity", "mutual_information", "max_variance", "random"],
        help="policy names (see policies.rollout.POLICIES) or learned:PATH",
    )
    p.add_argument(
        "--up-axis",
        choices=("x", "y", "z"),
        default=None,
        help="up axis of mesh files (the shared meshes are y-up)",
    )
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1")
    p.add_argument("--noise", nargs="+", type=float, default=[0.0], help="contact noise std (m)")
    p.add_argument("--budget", type=int, default=50)
    p.add_argument("--R", type=int, default=41)
    p.add_argument("--K", type=int, default=256)
    p.add_argument("--initial", choices=("axes", "extremes"), default="axes")
    p.add_argument("--touch-model", choices=("ray", "physics"), default="ray")
    p.add_argument("--randomize-pose", action="store_true", help="random yaw/position per seed")
    p.add_argument(
        "--contact-normals", action="store_true", help="contact normals as gradient observations"
    )
    p.add_argument("--normal-noise-deg", type=float, default=0.0, help="normal noise (deg)")
    p.add_argument("--approach-evidence", choices=("miss", "segment"), default="miss")
    p.add_argument("--env-kwargs", default="{}", help="extra env kwargs as JSON")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    p.add_argument("--out", default="outputs/evaluate")
    p.add_argument("--no-plots", action="store_true")
    return p.parse_args(argv)


def env_kwargs(args: argparse.Namespace, obj: str, noise: float) -> dict[str, Any]:
    kw = dict(
        object=obj,
        R=args.R,
        K=args.K,
        touch_budget=args.budget,
        initial_touches=args.initial,
        touch_model=args.touch_model,
        contact_noise=noise,
        randomize_pose=args.randomize_pose,
        max_episode_steps=args.budget,
    )
    if args.contact_normals or args.approach_evidence != "miss":
        kw.update(
            contact_normals=args.contact_normals,
            normal_noise_deg=args.normal_noise_deg,
            approach_evidence=args.approach_evidence,
        )
    if args.up_axis and Path(obj).suffix:
        kw["object_kwargs"] = {"up_axis": args.up_axis}
    kw.update(json.loads(args.env_kwargs))
    return kw


def run_one(job: tuple[str, str, int, float, dict[str, Any], bool]) -> dict[str, Any]:
    """One episode (runs in a worker process); returns the rows and the final geometry."""
    policy_name, obj, seed, noise, kwargs, want_geometry = job
    import gymnasium as gym
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # policies' own GPIS queries (e.g. the oracle) run outside env.step

    import tactile_envs  # noqa: F401
    from policies.rollout import make_policy, run_episode

    env = gym.make("TactileExploration-v0", **kwargs)
    try:
        policy = make_policy(policy_name, env, seed=seed)
        rows = run_episode(env, policy, seed=seed)
        base = env.unwrapped
        geometry = None
        if want_geometry:
            est = base.estimator
            geometry = {
                "surface": est.surface_points.tolist(),
                "faces": est.surface.faces.tolist(),
                "touches": est.touches.tolist(),
                "reference": base.task.reference.points[::4].tolist(),
            }
    finally:
        env.close()
    return {
        "policy": policy_name,
        "object": obj,
        "seed": seed,
        "noise": noise,
        "rows": rows,
        "geometry": geometry,
    }


def summarise(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean and std of each metric per (policy, object, noise) and touch count."""
    groups: dict[tuple, list[list[dict]]] = {}
    for r in results:
        groups.setdefault((r["policy"], r["object"], r["noise"]), []).append(r["rows"])
    summary = {}
    for (pol, obj, noise), runs in groups.items():
        steps = min(len(rows) for rows in runs)
        entry: dict[str, Any] = {"policy": pol, "object": obj, "noise": noise, "runs": len(runs)}
        for key in (*METRICS, "nu", "alpha"):
            vals = np.array([[row.get(key, np.nan) for row in rows[:steps]] for rows in runs])
            entry[key] = {"mean": np.nanmean(vals, 0).tolist(), "std": np.nanstd(vals, 0).tolist()}
        summary[f"{pol}|{obj}|{noise}"] = entry
    return summary


def write_outputs(out: Path, results: list[dict[str, Any]]) -> dict[str, Any]:
    keys = [
        "policy",
        "object",
        "seed",
        "noise",
        "step",
        "n_contacts",
        *METRICS,
        "hausdorff",
        "chamfer",
        "nu",
        "alpha",
        "miss",
        "cx",
        "cy",
        "cz",
    ]

    def write_csv(f) -> None:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in results:
            for row in r["rows"]:
                w.writerow(
                    {
                        "policy": r["policy"],
                        "object": r["object"],
                        "seed": r["seed"],
                        "noise": r["noise"],
                        **row,
                    }
                )

    from tactile_envs.io import atomic_write, atomic_write_json

    with atomic_write(out / "runs.csv", "w", newline="") as f:
        write_csv(f)
    summary = summarise(results)
    atomic_write_json(out / "summary.json", summary, indent=1)
    return summary


def plot_all(out: Path, results: list[dict[str, Any]], summary: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tactile_envs.viz import atomic_savefig, plot_error_curves

    objects = sorted({r["object"] for r in results})
    for obj in objects:
        tag = Path(obj).stem
        for key in ("chamfer_norm", "hausdorff_norm", "featured_hausdorff_norm"):
            curves = {}
            for r in results:
                if r["object"] == obj:
                    curves.setdefault(f"{r['policy']} (noise {r['noise']})", []).append(
                        [row[key] for row in r["rows"]]
                    )
            n = min(len(c) for v in curves.values() for c in v)
            plot_error_curves(
                out / f"{tag}_{key}.png",
                {k: np.array([c[:n] for c in v]) for k, v in curves.items()},
                ylabel=key,
                title=tag,
            )
        # nu and alpha vs touches (Fig. 3.10)
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        for entry in summary.values():
            if entry["object"] != obj:
                continue
            for ax, key in zip(axes, ("nu", "alpha")):
                m = np.array(entry[key]["mean"])
                s = np.array(entry[key]["std"])
                ax.plot(m, label=entry["policy"])
                ax.fill_between(np.arange(len(m)), m - s, m + s, alpha=0.2)
                ax.set_xlabel("touches")
                ax.set_ylabel(
                    {"nu": "mean predicted variance nu", "alpha": "alpha (Eq. 3.22)"}[key]
                )
        axes[0].legend()
        fig.tight_layout()
        atomic_savefig(fig, out / f"{tag}_nu_alpha.png", dpi=110)
        plt.close(fig)
        # estimated shapes and touch locations, seed 0, side by side (Figs. 3.5/3.6, 3.8/3.9)
        runs = [r for r in results if r["object"] == obj and r["geometry"] is not None]
        if not runs:
            continue
        fig = plt.figure(figsize=(4.0 * len(runs), 8.0))
        for i, r in enumerate(runs):
            g = r["geometry"]
            ref = np.array(g["reference"])
            for j, what in enumerate(("shape", "touches")):
                ax = fig.add_subplot(2, len(runs), 1 + i + j * len(runs), projection="3d")
                if what == "shape" and g["faces"]:
                    s = np.array(g["surface"])
                    ax.plot_trisurf(
                        s[:, 0],
                        s[:, 1],
                        s[:, 2],
                        triangles=np.array(g["faces"]),
                        color="tab:orange",
                        linewidth=0,
                        alpha=0.9,
                    )
                else:
                    ax.scatter(ref[:, 0], ref[:, 1], ref[:, 2], s=0.3, c="0.6")
                    t = np.array(g["touches"])
                    if len(t):
                        ax.scatter(t[:, 0], t[:, 1], t[:, 2], s=14, c="red", depthshade=False)
                lo, hi = ref.min(0), ref.max(0)
                c, rad = (lo + hi) / 2, (hi - lo).max() / 2
                ax.set_xlim(c[0] - rad, c[0] + rad)
                ax.set_ylim(c[1] - rad, c[1] + rad)
                ax.set_zlim(c[2] - rad, c[2] + rad)
                ax.set_box_aspect((1, 1, 1))
                ax.set_title(f"{r['policy']}: {what}", fontsize=9)
        fig.tight_layout()
        atomic_savefig(fig, out / f"{tag}_shapes.png", dpi=100)
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        (pol, obj, seed, noise, env_kwargs(args, obj, noise), seed == 0 and noise == args.noise[0])
        for obj, pol, noise, seed in itertools.product(
            args.objects, args.policies, args.noise, range(args.seeds)
        )
    ]
    results = []
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            for r in tqdm(pool.map(run_one, jobs), total=len(jobs), desc="episodes"):
                results.append(r)
    else:
        for job in tqdm(jobs, desc="episodes"):
            results.append(run_one(job))
    summary = write_outputs(out, results)
    if not args.no_plots:
        plot_all(out, results, summary)
    at = sorted({s for s in (0, 10, 20, 30, 50, 100) if s <= args.budget} | {args.budget})
    print(f"\n{'policy':>20s} {'object':>12s} {'noise':>6s} " + " ".join(f"CD@{s:<4d}" for s in at))
    for e in summary.values():
        m = e["chamfer_norm"]["mean"]
        print(
            f"{e['policy']:>20s} {Path(e['object']).stem:>12s} {e['noise']:>6.3f} "
            + " ".join(f"{m[min(s, len(m) - 1)]:.4f}" for s in at)
        )
    print(f"(normalised Chamfer, mean over {args.seeds} seeds; outputs in {out})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
