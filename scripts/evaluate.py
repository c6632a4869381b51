"""Evaluate exploration policies: policies x objects x seeds x noise levels, in parallel.

Every run is one episode of ``TactileExploration-v0``; the metrics after every touch go to
``runs.csv`` (one row per run and touch) and ``summary.json`` (mean and std per policy, object,
noise and touch count). PNGs: error-vs-touches curves per policy (mean +- std) for each object,
the estimated shapes side by side (as thesis Figs. 3.5/3.9), the touch locations (Figs. 3.6/3.8)
and nu and alpha vs touches (Fig. 3.10).

Each finished episode is appended at once to ``results.jsonl`` in ``--out`` (one JSON line per
episode, flushed to disk), and ``runs.csv``, ``summary.json`` and the PNGs are rebuilt from it, so
they always agree with it. An interrupted run (Ctrl-C, SIGTERM, even SIGKILL) keeps every episode
that finished; ``--resume`` runs only the missing (object, policy, seed, noise) episodes. Objects,
mesh files, policies and env settings are checked before any episode starts. An episode that
fails is recorded with its error and the others go on; the exit status is then 1 and the failures
are listed at the end (``--resume`` retries them).

    python scripts/evaluate.py --objects duck teapot --policies multi_fidelity random --seeds 5
    python scripts/evaluate.py --objects path/to/bunny.obj --up-axis y --workers 2
    python scripts/evaluate.py --objects duck teapot --seeds 5 --resume   # after an interruption
    python scripts/evaluate.py --objects duck teapot --seeds 20 --backend ray --address HEAD:6379

``--backend ray`` runs one Ray task (one CPU, one BLAS thread) per episode, on a local Ray runtime
or on a cluster (``--address``); the episodes stream back as they finish and are written exactly
as with the local backend (the same rows, bit for bit, for the same seeds). Every node needs the
project installed and the same files at the same paths (mesh files, ``learned:PATH`` models).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import os
import sys
from pathlib import Path
from typing import Any

from tactile_scripts.cli import (
    add_backend_flags,
    add_exploration_env_flags,
    script_parser,
)

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

CALIBRATION_STEPS = (10, 20, 50)
"""Touch counts at which an episode records ``calibration``
(:meth:`~tactile_envs.exploration.ExplorationTask.surface_calibration`)."""
METRICS = ("hausdorff_norm", "featured_hausdorff_norm", "chamfer_norm", "fscore", "iou")


def _parser() -> argparse.ArgumentParser:
    p = script_parser(__doc__, "evaluate.py")
    p.add_argument(
        "--objects",
        nargs="+",
        default=["duck"],
        help="built-in object names, mesh file paths, suite objects (suite:ID) or a suite split "
        "(suite:train|val|test: its first --suite-count ids)",
    )
    p.add_argument(
        "--suite-count",
        type=int,
        default=100,
        help="objects taken from a suite split named in --objects (its first ids: every family)",
    )
    p.add_argument(
        "--policies",
        nargs="+",
        default=["multi_fidelity", "mutual_information", "max_variance", "random"],
        help="policy names (see policies.rollout.POLICIES) or learned:PATH",
    )
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 (one episode each)")
    p.add_argument(
        "--noise", nargs="+", type=float, default=[0.0], help="contact noise std levels (m)"
    )
    p.add_argument("--budget", type=int, default=50, help="touches per episode after the initial")
    add_exploration_env_flags(p)
    p.add_argument("--randomize-pose", action="store_true", help="random yaw/position per seed")
    p.add_argument(
        "--contact-normals", action="store_true", help="contact normals as gradient observations"
    )
    p.add_argument(
        "--normal-noise-deg",
        type=float,
        default=0.0,
        help="angular noise of the measured normals (deg, in [0, 90))",
    )
    p.add_argument(
        "--approach-evidence",
        choices=("miss", "segment"),
        default="miss",
        help="free-space evidence: miss (a missed line and each line start) or segment (also "
        "points along the free part of every approach)",
    )
    p.add_argument(
        "--prior-mean",
        default="sphere",
        help="GPIS prior mean: sphere, learned (the shape basis learned on the object suite), "
        "learned:PATH (a model of scripts/train_prior.py) or a number (0 = the thesis's)",
    )
    p.add_argument("--env-kwargs", default="{}", help="extra env kwargs as JSON")
    add_backend_flags(p, "episode", min(2, os.cpu_count() or 1))
    p.add_argument("--out", default="outputs/evaluate", help="output folder")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the episodes already in OUT/results.jsonl and run only the missing ones",
    )
    return p


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        args.objects = expand_objects(args.objects, args.suite_count)
    except ValueError as exc:
        parser.error(str(exc))
    return args


def expand_objects(objects: list[str], suite_count: int) -> list[str]:
    """``suite:<split>`` -> its first ``suite_count`` ids as ``suite:<id>`` (one episode per id
    and seed, so results are per object); other names stay as they are."""
    from tactile_envs.objects.suite import parse_suite_spec, suite_ids

    out = []
    for obj in objects:
        if isinstance(obj, str) and obj.strip().lower().startswith("suite:"):
            split, object_id = parse_suite_spec(obj)
            if object_id is None:
                ids = suite_ids(split)
                if not 1 <= suite_count <= len(ids):
                    raise ValueError(
                        f"--suite-count must be in [1, {len(ids)}] for {obj!r}, got {suite_count}"
                    )
                out.extend(f"suite:{i}" for i in ids[:suite_count])
                continue
        out.append(obj)
    return out


RESULTS_NAME = "results.jsonl"
RESULTS_KIND = "tactile_envs.evaluate"
KEY_FIELDS = ("object", "policy", "seed", "noise")


class InputError(ValueError):
    """A bad command-line input, found before any episode runs."""


def run_config(args: argparse.Namespace) -> dict[str, Any]:
    """The settings every episode depends on besides its key (checked on ``--resume``)."""
    return {
        "up_axis": args.up_axis,
        "budget": args.budget,
        "R": args.R,
        "K": args.K,
        "initial": args.initial,
        "touch_model": args.touch_model,
        "randomize_pose": args.randomize_pose,
        "prior_mean": args.prior_mean,
        "env_kwargs": _env_kwargs_json(args),
    }


def _env_kwargs_json(args: argparse.Namespace) -> dict[str, Any]:
    try:
        extra = json.loads(args.env_kwargs)
    except json.JSONDecodeError as exc:
        raise InputError(f"--env-kwargs is not valid JSON ({exc}): {args.env_kwargs!r}") from None
    if not isinstance(extra, dict):
        raise InputError(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    return extra


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def validate_inputs(args: argparse.Namespace) -> None:
    """Check the objects, mesh files, policies and settings before any episode runs.

    Builds each object's env once (this loads and checks mesh files) and each policy on the first
    of them; raises :class:`InputError` with a one-line message naming the bad input.
    """
    for name, value, low in (
        ("--seeds", args.seeds, 1),
        ("--workers", args.workers, 1),
        ("--budget", args.budget, 1),
    ):
        if value < low:
            raise InputError(f"{name} must be >= {low}, got {value}")
    for noise in args.noise:
        if not (np.isfinite(noise) and noise >= 0):
            raise InputError(f"--noise values must be finite and >= 0 (metres), got {noise!r}")
    if len(set(args.objects)) != len(args.objects):
        raise InputError(f"--objects lists an object twice: {args.objects}")
    if len(set(args.policies)) != len(args.policies):
        raise InputError(f"--policies lists a policy twice: {args.policies}")
    _env_kwargs_json(args)

    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies.rollout import make_policy

    for i, obj in enumerate(args.objects):
        try:
            env = gym.make("TactileExploration-v0", **env_kwargs(args, obj, args.noise[0]))
        except Exception as exc:
            raise InputError(f"object {obj!r}: {_first_line(exc)}") from None
        try:
            if i == 0:
                for pol in args.policies:
                    try:
                        make_policy(pol, env, seed=0)
                    except Exception as exc:
                        raise InputError(f"policy {pol!r}: {_first_line(exc)}") from None
        finally:
            env.close()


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
    if args.prior_mean != "sphere":
        kw["prior_mean"] = _prior_mean(args.prior_mean)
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


def _prior_mean(text: str) -> float | str:
    """``--prior-mean``: a number or a name (checked by the env)."""
    try:
        return float(text)
    except ValueError:
        return text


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
        calibration: dict[int, float] = {}

        def on_step(step: int, info: dict[str, Any]) -> None:
            if step in CALIBRATION_STEPS:
                calibration[step] = env.unwrapped.task.surface_calibration()

        rows = run_episode(env, policy, seed=seed, on_step=on_step)
        for row in rows:
            if row["step"] in calibration:
                row["calibration"] = calibration[row["step"]]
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
            vals = np.array(
                [[row.get(key, np.nan) for row in rows[:steps]] for rows in runs], dtype=float
            )
            entry[key] = {"mean": np.nanmean(vals, 0).tolist(), "std": np.nanstd(vals, 0).tolist()}
        summary[f"{pol}|{obj}|{noise}"] = entry
    return summary


def clear_outputs(out: Path) -> None:
    """Remove the derived outputs of an earlier build (PNGs, ``runs.csv``, ``summary.json``).

    The outputs are a set rebuilt from the results file: figures first, then ``runs.csv``, then
    ``summary.json`` last. A kill while they are rebuilt therefore leaves some new files and no
    summary, never new data beside old figures; ``summary.json`` present means the set is whole.
    """
    for path in (*out.glob("*.png"), out / "runs.csv", out / "summary.json"):
        path.unlink(missing_ok=True)


def write_outputs(out: Path, results: list[dict[str, Any]], summary: dict[str, Any]) -> None:
    """``runs.csv`` then ``summary.json`` (written last: it marks the output set complete)."""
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
        "calibration",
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
                # Non-finite metrics are null in the results file (strict JSON): "nan" here.
                row = {k: ("nan" if v is None else v) for k, v in row.items()}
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
    atomic_write_json(out / "summary.json", summary, indent=1)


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
                {k: np.array([c[:n] for c in v], dtype=float) for k, v in curves.items()},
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


def job_key(job: tuple) -> tuple:
    """The (object, policy, seed, noise) key of a job, as the results file keys it."""
    pol, obj, seed, noise = job[:4]
    return (obj, pol, float(seed), float(noise))


def record_key(rec: dict[str, Any]) -> tuple:
    """The key of a results-file record, comparable with :func:`job_key`."""
    return (rec["object"], rec["policy"], float(rec["seed"]), float(rec["noise"]))


def _ordered(records: list[dict[str, Any]], jobs: list[tuple]) -> list[dict[str, Any]]:
    """Successful records in job order (then any others the file holds, in file order)."""
    rank = {job_key(j): i for i, j in enumerate(jobs)}
    ok = [r for r in records if r.get("status") == "ok"]
    return sorted(ok, key=lambda r: rank.get(record_key(r), len(rank)))


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from tqdm import tqdm

    from tactile_envs.results import ResultsFile, handle_sigterm, import_ray, run_jobs

    out = Path(args.out)
    try:
        if args.backend == "ray":
            import_ray()  # the one-line error naming the extra, before any episode
        elif args.address is not None:
            raise InputError("--address needs --backend ray")
        validate_inputs(args)
        out.mkdir(parents=True, exist_ok=True)
        results_file = ResultsFile(
            out / RESULTS_NAME,
            kind=RESULTS_KIND,
            key_fields=KEY_FIELDS,
            config=run_config(args),
            resume=args.resume,
        )
    except (InputError, ValueError, OSError, ImportError) as exc:
        print(f"evaluate.py: error: {_first_line(exc)}", file=sys.stderr)
        return 2
    jobs = [
        (pol, obj, seed, noise, env_kwargs(args, obj, noise), seed == 0 and noise == args.noise[0])
        for obj, pol, noise, seed in itertools.product(
            args.objects, args.policies, args.noise, range(args.seeds)
        )
    ]
    finished = results_file.finished_keys()
    todo = [j for j in jobs if job_key(j) not in finished]
    if args.resume:
        print(
            f"resuming: {len(jobs) - len(todo)} of {len(jobs)} episodes already in "
            f"{results_file.path}"
        )

    def on_outcome(o) -> None:
        pol, obj, seed, noise = o.job[:4]
        rec = {
            "object": obj,
            "policy": pol,
            "seed": seed,
            "noise": noise,
            "seconds": round(o.seconds, 3),
        }
        if o.ok:
            rec.update(status="ok", rows=o.value["rows"], geometry=o.value["geometry"])
        else:
            rec.update(status="error", error=o.error, traceback=o.traceback)
            tqdm.write(f"episode {obj} / {pol} / seed {seed} / noise {noise} failed: {o.error}")
        results_file.append(rec)

    interrupted = False
    with handle_sigterm(), results_file:
        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="episodes")
        try:
            run_jobs(
                run_one,
                todo,
                workers=args.workers,
                on_outcome=on_outcome,
                progress=bar.update,
                backend=args.backend,
                address=args.address,
            )
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
        wanted = {job_key(j) for j in jobs}
        failed = [r for r in results_file.failed() if record_key(r) in wanted]
        results = _ordered(results_file.records, jobs)
        # Always rebuilt as a set (even when empty or interrupted), so it agrees with the results
        # file; see clear_outputs for the order.
        summary = summarise(results)
        clear_outputs(out)
        if not args.no_plots:
            plot_all(out, results, summary)
        write_outputs(out, results, summary)
    n_ok = sum(record_key(r) in wanted for r in results)
    if interrupted:
        print(
            f"\ninterrupted: {n_ok} of {len(jobs)} episodes are in {results_file.path}; "
            f"rerun with --resume to finish",
            file=sys.stderr,
        )
        return 130
    print_table(args, summary, out)
    if failed:
        print(
            f"\n{len(failed)} of {len(jobs)} episodes failed (rerun with --resume to retry):",
            file=sys.stderr,
        )
        for r in failed:
            print(
                f"  {r['object']} / {r['policy']} / seed {r['seed']} / noise {r['noise']}: "
                f"{r['error']}",
                file=sys.stderr,
            )
        return 1
    return 0


def print_table(args: argparse.Namespace, summary: dict[str, Any], out: Path) -> None:
    at = sorted({s for s in (0, 10, 20, 30, 50, 100) if s <= args.budget} | {args.budget})
    print(f"\n{'policy':>20s} {'object':>12s} {'noise':>6s} " + " ".join(f"CD@{s:<4d}" for s in at))
    for e in summary.values():
        m = e["chamfer_norm"]["mean"]
        print(
            f"{e['policy']:>20s} {Path(e['object']).stem:>12s} {e['noise']:>6.3f} "
            + " ".join(f"{m[min(s, len(m) - 1)]:.4f}" for s in at)
        )
    print(f"(normalised Chamfer, mean over {args.seeds} seeds; outputs in {out})")


if __name__ == "__main__":
    # The installed module's main: worker processes and Ray tasks then import the same functions.
    from tactile_scripts import evaluate as _installed

    sys.exit(_installed.main())
