"""Execute codebook grasps on train-family mugs: the data a grasp-success predictor learns from.

Draws ``--trials`` grasping situations per mug and task on the first ``--mug-count`` mugs of
``--mugs`` (default the mug families' train split, never the test split the planners are
evaluated on), as ``scripts/evaluate_grasp.py`` draws them (the WAM's handle presentation range,
a seed per situation that fixes its friction and mass), and in each executes
``--grasps-per-trial`` of the task's codebook grasps drawn at random, each fitted to the mug.
Every outcome is appended at once to ``OUT/outcomes.jsonl``; ``--resume`` continues a killed
collection. ``--fit PATH`` then writes the predictor's training table
(:meth:`policies.grasping.SuccessPredictor.save`, atomically) and prints its grouped
cross-validation (mugs held out) against the SOM's order and random choice.

    python scripts/collect_grasp_outcomes.py --mug-count 120 --grasps-per-trial 12 \\
        --out outputs/outcomes --workers 2 --fit assets/grasps/success_outcomes.npz
    python scripts/collect_grasp_outcomes.py ... --out outputs/outcomes --resume
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "osmesa")

from policies.grasping.evaluation import make_trials, trial_mugs
from policies.grasping.evaluation.outcomes import (
    OUTCOME_KEY_FIELDS,
    OUTCOMES_KIND,
    collect_outcomes,
    outcome_table,
    outcomes_path,
    read_outcome_records,
)
from policies.som import GraspCodebook
from tactile_envs._paths import assets_dir
from tactile_envs.grasp_records import TASK_NAMES
from tactile_envs.results import ResultsFile, handle_sigterm
from tactile_envs.sim.mug_presentation import presentation_range


def _parser() -> argparse.ArgumentParser:
    from tactile_scripts.cli import add_backend_flags, script_parser

    p = script_parser(__doc__, "collect_grasp_outcomes.py", whole_doc=True)
    arg = p.add_argument
    # fmt: off
    arg("--mugs", default="suite:train", help="the mugs (a mug-family split: its first ids)")
    arg("--mug-count", type=int, default=120, help="mugs of the split")
    arg("--trials", type=int, default=1, help="situations per mug and task")
    arg("--grasps-per-trial", type=int, default=12, help="codebook grasps executed per situation")
    arg("--seed", type=int, default=0, help="seed of the situations")
    arg("--codebook", type=Path, default=assets_dir() / "grasps" / "codebook.npz",
        help="the SOM codebook whose grasps are executed")
    add_backend_flags(p, "grasp", max(1, os.cpu_count() or 1))
    arg("--out", type=Path, required=True, help="folder of outcomes.jsonl")
    arg("--resume", action="store_true", help="run only the grasps missing from OUT")
    arg("--fit", type=Path, default=None, help="write the predictor's training table here")
    arg("--fit-with", type=Path, nargs="*", default=[], metavar="DIR",
        help="with --fit: the outcomes of other collections (their OUT folders) join the table")
    # fmt: on
    return p


def main(argv: list[str] | None = None) -> int:
    p = _parser()
    a = p.parse_args(argv)
    if a.trials < 1 or a.grasps_per_trial < 1 or a.workers < 1:
        p.error("--trials, --grasps-per-trial and --workers must be >= 1")
    if a.fit_with and a.fit is None:
        p.error("--fit-with needs --fit")
    if not a.codebook.is_file():
        p.error(f"argument --codebook: no file at {str(a.codebook)!r}")
    if str(a.mugs).startswith("suite:test"):
        p.error("--mugs suite:test is the planners' evaluation split; learn on suite:train")
    try:  # the other collections are read first: a bad folder fails before any grasp
        others = [read_outcome_records(d) for d in a.fit_with]
    except (OSError, ValueError) as exc:
        p.error(f"argument --fit-with: {exc}")
    mugs = trial_mugs(a.mugs, a.mug_count)
    codebook = GraspCodebook.load(a.codebook)
    env_kwargs = {"mugs": a.mugs, "arm": "wam"}
    trials = make_trials(mugs, TASK_NAMES, a.trials, a.seed, (None,), presentation_range("wam"))
    config = {
        "mugs": a.mugs, "mug_count": a.mug_count, "trials": a.trials, "seed": a.seed,
        "grasps_per_trial": a.grasps_per_trial, "codebook": str(a.codebook), "arm": "wam",
    }  # fmt: skip
    results = ResultsFile(
        outcomes_path(a.out), kind=OUTCOMES_KIND, key_fields=OUTCOME_KEY_FIELDS,
        config=config, resume=a.resume,
    )  # fmt: skip
    t0 = time.perf_counter()
    with handle_sigterm(), results:
        failed = collect_outcomes(
            codebook, trials, a.grasps_per_trial, results, a.workers, env_kwargs,
            backend=a.backend, address=a.address,
        )  # fmt: skip
        table = outcome_table(results.records + [r for _, recs in others for r in recs])
    n = len(table["success"])
    print(f"{len(results.records)} grasps in {a.out} ({failed} failed to run this time, "
          f"{time.perf_counter() - t0:.0f} s); the table: {n} grasps")  # fmt: skip
    for k, task in enumerate(TASK_NAMES):
        m = table["task"] == k
        print(f"  {task}: {int(table['success'][m].sum())}/{int(m.sum())} succeeded")
    if a.fit is not None:
        from policies.grasping.predictor import SuccessPredictor, cross_validate

        predictor = SuccessPredictor().fit(table)
        source = {**config, "codebook": a.codebook.name}  # no local paths in a shipped file
        source["also"] = [{**cfg, "codebook": Path(cfg.get("codebook", "")).name}
                          for cfg, _ in others]  # fmt: skip
        print(f"wrote {predictor.save(a.fit, source=source)}")
        for line in cross_validate(table):
            print(line)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
