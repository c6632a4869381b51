"""The main job: explore an object by touch with the thesis sampler and compare it with baselines.

By default the built-in rubber-duck-like object is explored for 50 touches by the multi-fidelity
sampler (thesis Table 3.2), the mutual-information-only sampler (Table 3.1) and random touches, on
the same object, seed and noise; the script shows a progress bar per policy, prints the Hausdorff,
featured-area Hausdorff and Chamfer distances after 10/20/50 touches and writes
``explore_results.csv`` (one row per policy and touch), ``explore_results.json`` (the same rows
and the arguments) and PNGs (reconstructions and error curves).

    tactile-explore                               # defaults
    tactile-explore --object path/to/bunny.obj --up-axis y --out outputs/bunny   # a y-up mesh
    python -m tactile_scripts.explore --policy multi_fidelity --touch-model physics --budget 5
    tactile-explore --save-mesh --rerun outputs/explore/episodes.rrd   # meshes, a Rerun recording

``--save-mesh`` writes each policy's final estimate as ``estimate_POLICY.ply`` (or ``.glb``:
``--mesh-format glb``) beside the other outputs; ``--rerun FILE.rrd`` logs every touch of every
policy (object, estimate, contacts, scored candidates, metrics; the arm with physics touches) for
``rerun FILE.rrd`` (:mod:`tactile_envs.viz_rerun`; needs ``pip install 'tactile-envs[viz]'``).
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import sys
from pathlib import Path
from typing import Any

from tactile_scripts.cli import add_exploration_env_flags, script_parser

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

DEFAULT_POLICIES = ("multi_fidelity", "mutual_information", "random")
REPORT_AT = (10, 20, 50)
#: Columns of explore_results.csv (the first ones; contact coordinates follow when present).
CSV_COLUMNS = (
    "policy",
    "step",
    "n_contacts",
    "hausdorff_norm",
    "featured_hausdorff_norm",
    "chamfer_norm",
    "fscore",
    "iou",
    "hausdorff",
    "featured_hausdorff",
    "chamfer",
    "nu",
    "alpha",
    "reward",
    "miss",
    "cx",
    "cy",
    "cz",
)


def _parser() -> argparse.ArgumentParser:
    from policies.rollout import POLICIES

    p = script_parser(__doc__, "tactile-explore")
    p.add_argument(
        "--object",
        default="duck",
        help="built-in object name (tactile_envs.objects.list_objects()) or an OBJ/STL/PLY path",
    )
    p.add_argument(
        "--policy",
        action="append",
        default=None,
        help=f"policy to run, repeatable: {', '.join(POLICIES)} or learned:PATH.zip; "
        f"unset: {' '.join(DEFAULT_POLICIES)}",
    )
    p.add_argument("--budget", type=int, default=50, help="touches after the initial ones")
    p.add_argument("--noise", type=float, default=0.0, help="contact noise std (m)")
    add_exploration_env_flags(p)
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the object pose, noise and random policies"
    )
    p.add_argument(
        "--out", default="outputs/explore", help="output folder for the CSV, JSON and PNGs"
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    p.add_argument(
        "--save-mesh",
        action="store_true",
        help="also write each policy's final estimated surface as estimate_POLICY.FORMAT",
    )
    p.add_argument(
        "--mesh-format",
        choices=("ply", "glb"),
        default="ply",
        help="file format of --save-mesh (world coordinates, metres)",
    )
    p.add_argument(
        "--rerun",
        metavar="FILE.rrd",
        default=None,
        help="also log every touch of every policy to a Rerun recording (open it with "
        "`rerun FILE.rrd`; needs rerun-sdk: pip install 'tactile-envs[viz]')",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    return _parser().parse_args(argv)


def _check_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """One-line ``error:`` (exit 2) for a bad number, object, mesh, policy name or --out."""
    from policies.rollout import POLICIES

    for flag, value, low in (("--budget", args.budget, 1), ("--R", args.R, 8), ("--K", args.K, 1)):
        if value < low:
            parser.error(f"argument {flag}: must be >= {low}, got {value}")
    if not np.isfinite(args.noise) or args.noise < 0:
        parser.error(f"argument --noise: must be a finite number >= 0 (m), got {args.noise}")
    for name in args.policy or ():
        if name.startswith("learned:"):
            path = Path(name.split(":", 1)[1])
            if not path.is_file():
                parser.error(f"argument --policy: {name!r}: no model file at {str(path)!r}")
        elif name not in POLICIES:
            parser.error(
                f"argument --policy: unknown policy {name!r}; choose from "
                f"{', '.join(POLICIES)} or learned:PATH.zip"
            )
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        parser.error(f"argument --out: {str(out)!r} is a file, not a folder")
    if args.rerun is not None:
        from tactile_envs.viz_rerun import require_rerun

        try:
            require_rerun()
        except ImportError as exc:
            parser.error(f"argument --rerun: {exc}")
        if Path(args.rerun).is_dir():
            parser.error(f"argument --rerun: {args.rerun!r} is a folder, not a file")
    from tactile_envs.objects import make_object

    kwargs = {"up_axis": args.up_axis} if args.up_axis else {}
    try:
        make_object(args.object, **kwargs)
    except (ValueError, OSError) as exc:  # unknown name, missing or unusable mesh file
        parser.error(f"argument --object: {str(exc).splitlines()[0]}")


def write_csv(path: Path, results: dict[str, list[dict[str, Any]]]) -> Path:
    """One row per policy and touch (step 0: after the initial touches)."""
    from tactile_envs.io import atomic_write_text

    extra = sorted({k for rows in results.values() for r in rows for k in r} - set(CSV_COLUMNS))
    columns = [*CSV_COLUMNS, *extra]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, restval="", lineterminator="\n")
    writer.writeheader()
    for name, rows in results.items():
        for r in rows:
            writer.writerow({"policy": name, **r})
    return atomic_write_text(path, buf.getvalue())


def write_mesh(path: Path, mesh: Any, file_type: str) -> Path:
    """Export a ``trimesh.Trimesh`` (``"ply"`` or ``"glb"``) through an atomic write."""
    from tactile_envs.io import atomic_write

    with atomic_write(path, "wb") as fh:
        fh.write(mesh.export(file_type=file_type))
    return path


def file_stem(name: str) -> str:
    """A policy name as part of a file name (``learned:a/b.zip`` -> ``learned_a_b.zip``)."""
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    import gymnasium as gym
    from threadpoolctl import threadpool_limits
    from tqdm import tqdm

    threadpool_limits(1)  # many small factorisations per touch: one BLAS thread is fastest

    import tactile_envs  # noqa: F401 - registers the envs
    from policies.rollout import make_policy, run_episode
    from tactile_envs.io import atomic_write_json
    from tactile_envs.viz import plot_error_curves

    _check_args(parser, args)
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
    recorder = None
    if args.rerun is not None:
        from tactile_envs.viz_rerun import EpisodeRecorder

        Path(args.rerun).parent.mkdir(parents=True, exist_ok=True)
        recorder = EpisodeRecorder(args.rerun)
    try:
        for name in policies:
            try:
                policy = make_policy(name, env, seed=args.seed)
            except ValueError as exc:  # e.g. a model trained for another observation space
                parser.error(f"argument --policy: {name!r}: {str(exc).splitlines()[0]}")
            with tqdm(
                total=args.budget,
                desc=f"{name:>20s}",
                unit="touch",
                disable=args.no_progress,
                dynamic_ncols=True,
                file=sys.stderr,
            ) as bar:

                def progress(step: int, info: dict[str, Any], bar: Any = bar) -> None:
                    bar.update(1)
                    bar.set_postfix(chamfer=f"{info['chamfer_norm']:.4f}", refresh=False)

                episode_env = env if recorder is None else recorder.wrap(env, name, policy)
                rows = run_episode(episode_env, policy, seed=args.seed, on_step=progress)
            results[name] = rows
            if args.save_mesh:
                mesh = env.unwrapped.task.estimated_mesh()
                write_mesh(
                    out / f"estimate_{file_stem(name)}.{args.mesh_format}", mesh, args.mesh_format
                )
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
    except BaseException:
        if recorder is not None:
            recorder.abort()
        raise
    finally:
        env.close()
    if recorder is not None:
        print(f"wrote the Rerun recording {recorder.close()}", flush=True)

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
    write_csv(out / "explore_results.csv", results)
    if not args.no_plots:
        for key, label in (
            ("chamfer_norm", "Chamfer / diagonal"),
            ("hausdorff_norm", "Hausdorff / diagonal"),
        ):
            curves = {n: np.array([[r[key] for r in rows]]) for n, rows in results.items()}
            plot_error_curves(out / f"curve_{key}.png", curves, ylabel=label, title=args.object)
    written = "explore_results.csv, explore_results.json" + ("" if args.no_plots else ", PNGs")
    written += f", {args.mesh_format.upper()} meshes" if args.save_mesh else ""
    print(f"wrote {written} to {out}/", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
