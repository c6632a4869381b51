"""Collect the grasp training set Psi with the scripted MuJoCo demonstrator and fit the codebook.

Thesis Section 4.7.3: 36 successful grasps per training mug (Table 4.5) and task (delivery,
transportation), 576 in total, clustered by the multi-step SOM (sigma_k = 1) into a codebook of
representative grasps. Every (mug, task) job gets its own seed from ``SeedSequence(seed)``, so the
result does not depend on ``--workers``.

    python scripts/collect_grasps.py --per-mug-task 36 --workers 2 --seed 0 --attempts-factor 10 \\
        --out assets/grasps/dataset.npz --codebook-out assets/grasps/codebook.npz
    python scripts/collect_grasps.py --fit-only      # refit the codebook from the dataset
    python scripts/collect_grasps.py --mugs suite:train --suite-mugs 24 --per-mug-task 12 \
        --out /tmp/families.npz --codebook-out /tmp/families_codebook.npz

``--mugs suite:train`` demonstrates on family mugs of the train split
(:mod:`tactile_envs.objects.mug_families`: other body profiles, handle shapes and sizes):
``--suite-mugs`` ids drawn without replacement from the split by ``--seed``; ``suite:<id>``
names one (train or val ids only: the test split stays unseen).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import shlex
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "osmesa")

from policies.grasping import collect_demonstrations
from policies.som import GraspDataset, MultiStepSOM, load_grasp_dataset, save_grasp_dataset
from tactile_envs.grasp_records import TASK_NAMES
from tactile_envs.objects import TRAINING_MUGS, grasp_mug
from tactile_envs.objects.mug_families import mug_suite_ids, parse_mug_suite_spec
from tactile_envs.sim.grasp import GraspConfig

DEMONSTRATOR_VERSION = 1


def _job(args: tuple[str, str, int, int, dict, int]) -> tuple[str, str, np.ndarray, dict, float]:
    name, task, n, seed, cfg, limit = args
    t0 = time.perf_counter()
    recs, stats = collect_demonstrations(
        grasp_mug(name),
        task,
        n,
        seed,
        config=GraspConfig(**cfg),
        max_attempts=limit,
    )
    return name, task, recs, stats, time.perf_counter() - t0


def collect(
    mugs: tuple[str, ...],
    per_mug_task: int,
    seed: int,
    workers: int,
    config: GraspConfig,
    progress: bool = True,
    attempts_factor: int = 10,
) -> tuple[GraspDataset, dict]:
    """Run the demonstrations for every (mug, task) and return the dataset and per-job stats."""
    pairs = [(m, t) for m in mugs for t in TASK_NAMES]
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(len(pairs))]
    limit = attempts_factor * per_mug_task
    jobs = [(m, t, per_mug_task, s, asdict(config), limit) for (m, t), s in zip(pairs, seeds)]
    results: dict[tuple[str, str], tuple[np.ndarray, dict, float]] = {}
    bar = tqdm(total=len(jobs), desc="mug x task", disable=not progress, unit="job")
    if workers <= 1:
        for j in jobs:
            name, task, recs, stats, dt = _job(j)
            results[(name, task)] = (recs, stats, dt)
            bar.update(1)
    else:
        with mp.get_context("spawn").Pool(workers) as pool:
            for name, task, recs, stats, dt in pool.imap_unordered(_job, jobs):
                results[(name, task)] = (recs, stats, dt)
                bar.set_postfix_str(f"{name} {task}: {stats['successes']}/{stats['trials']}")
                bar.update(1)
    bar.close()
    rows, names, yaws, table = [], [], [], {}
    for m, t in pairs:  # fixed order, whatever the completion order
        recs, stats, dt = results[(m, t)]
        rows.append(recs)
        names += [m] * len(recs)
        yaws += [float(y) for y in stats["yaws"]]
        table[f"{m}/{t}"] = {
            "kept": int(len(recs)),
            "trials": int(stats["trials"]),
            "lifted": int(stats["lifted"]),
            "task_ok": int(stats["task_ok"]),
            "seconds": round(dt, 1),
        }
    dataset = GraspDataset(
        np.vstack(rows),
        np.asarray(names),
        TASK_NAMES,
        {
            "source": "policies.grasping.ScriptedDemonstrator (MuJoCo)",
            "demonstrator_version": DEMONSTRATOR_VERSION,
            "seed": int(seed),
            "per_mug_task": int(per_mug_task),
            "attempts_factor": int(attempts_factor),
            "grasp_config": asdict(config),
            "jobs": table,
            # mug yaw of every record: hand poses are in world axes, so a replay needs it
            "yaws": yaws,
        },
    )
    return dataset, table


def expand_mugs(mugs: list[str], suite_mugs: int, seed: int) -> list[str]:
    """Registry names and ``suite:<id>`` names of the demonstration mugs (``--mugs``)."""
    out: list[str] = []
    for m in mugs:
        if not m.startswith("suite:"):
            if m not in TRAINING_MUGS:
                raise ValueError(
                    f"unknown training mug {m!r}; choose from {list(TRAINING_MUGS)}, "
                    "suite:train, suite:val or suite:<id>"
                )
            out.append(m)
            continue
        split, mug_id = parse_mug_suite_spec(m)
        if split == "test" or (mug_id is not None and mug_id in mug_suite_ids("test")):
            raise ValueError(f"{m}: demonstrations come from train or val family mugs, not test")
        if mug_id is not None:
            out.append(f"suite:{mug_id}")
            continue
        if suite_mugs < 1:
            raise ValueError(f"--suite-mugs must be >= 1, got {suite_mugs}")
        ids = mug_suite_ids(split)
        pick = np.random.default_rng([seed, 0x6D7567]).choice(len(ids), suite_mugs, replace=False)
        out += [f"suite:{ids[int(k)]}" for k in sorted(pick)]
    return out


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__, whole_doc=True)
    p.add_argument("--per-mug-task", type=int, default=36, help="successful grasps per mug, task")
    p.add_argument(
        "--workers",
        type=int,
        default=max(1, (os.cpu_count() or 1)),
        help="parallel simulation processes",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the demonstrator's trials")
    p.add_argument(
        "--mugs",
        nargs="*",
        default=list(TRAINING_MUGS),
        help="training mugs (registry names), suite:train (family mugs) or suite:<id>",
    )
    p.add_argument(
        "--suite-mugs",
        type=int,
        default=16,
        help="family mugs drawn from the split for --mugs suite:train / suite:val",
    )
    p.add_argument("--disturbance-scale", type=float, default=2.0, help="x mug weight")
    p.add_argument(
        "--attempts-factor",
        type=int,
        default=10,
        help="at most this many trials per wanted grasp (10 fills every training mug and task)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("assets/grasps/dataset.npz"),
        help="the grasp dataset (.npz)",
    )
    p.add_argument(
        "--codebook-out",
        type=Path,
        default=Path("assets/grasps/codebook.npz"),
        help="the multi-step SOM codebook (.npz)",
    )
    p.add_argument(
        "--representative",
        choices=("centroid", "medoid"),
        default="medoid",
        help="leaf grasp: SOM centroid (Eq. 4.11) or nearest executed grasp",
    )
    p.add_argument(
        "--iota-leaf",
        type=float,
        nargs=2,
        default=(0.2, 0.9),
        metavar=("LOW", "HIGH"),
        help="auto-growing thresholds of step 3 (Table 4.2); (0.2, 0.9) gives ~200 leaves from "
        "~550 grasps, as the thesis's 200 from 576",
    )
    p.add_argument(
        "--fit-only",
        action="store_true",
        help="do not simulate: refit the codebook from the existing --out dataset",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    if a.per_mug_task < 1:
        p.error(f"--per-mug-task must be >= 1, got {a.per_mug_task}")
    if a.workers < 1:
        p.error(f"--workers must be >= 1, got {a.workers}")
    try:
        a.mugs = expand_mugs(a.mugs, a.suite_mugs, a.seed)
    except ValueError as exc:
        p.error(str(exc))
    if a.fit_only:
        _fit(load_grasp_dataset(a.out), a)
        return 0
    config = GraspConfig(disturbance_scale=a.disturbance_scale)
    t0 = time.perf_counter()
    dataset, table = collect(
        tuple(a.mugs),
        a.per_mug_task,
        a.seed,
        a.workers,
        config,
        not a.no_progress,
        a.attempts_factor,
    )
    elapsed = time.perf_counter() - t0
    dataset.metadata["command"] = "python scripts/collect_grasps.py " + shlex.join(
        sys.argv[1:] if argv is None else argv
    )
    dataset.metadata["wall_seconds"] = round(elapsed, 1)
    save_grasp_dataset(a.out, dataset)
    print(f"{'mug/task':38s} kept trials lifted task_ok  s")
    for k, v in table.items():
        print(
            f"{k:38s} {v['kept']:4d} {v['trials']:6d} {v['lifted']:6d} {v['task_ok']:7d} "
            f"{v['seconds']:5.0f}"
        )
    trials = sum(v["trials"] for v in table.values())
    print(
        f"{len(dataset)} grasps from {trials} trials in {elapsed:.0f} s "
        f"({elapsed / max(trials, 1) * a.workers:.2f} s per trial per worker) -> {a.out}"
    )
    _fit(dataset, a)
    return 0


def _fit(dataset: GraspDataset, a: argparse.Namespace) -> None:
    som = MultiStepSOM(
        sigma_k=1.0, iota_leaf=tuple(a.iota_leaf), representative=a.representative
    ).fit(dataset)
    som.codebook_.save(a.codebook_out)
    print(
        f"codebook: {som.n_leaves_} representative grasps ({a.representative}, "
        f"{len(som.codebook_.direction_weights)} approach neurons) from {len(dataset)} -> "
        f"{a.codebook_out}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
