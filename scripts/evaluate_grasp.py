"""Evaluate task-oriented grasp planners on unknown mugs in MuJoCo (thesis Section 4.7.4).

The mugs: the thesis's three novel mugs (default), or a split of the mug families
(``--mugs suite:test --mug-count N``: held-out shapes and sizes), or several names, paths and
splits together (``--mugs novel suite:test``: their mugs in that order). What the planner is
told: the true dims and handle direction (the thesis's assumption), or with ``--perception
tactile`` what the robot estimated by touch before the grasp, at each of ``--touch-budgets``.

Planners (all fitted on the same grasp training set, all asked the same queries):

* ``som``: the multi-step SOM codebook (Sections 4.5-4.6; the shipped ``assets/grasps/codebook.npz``
  or one fitted here), queried with the task, the mug dims and the approach direction the task
  rules ask for given the observed handle direction
  (:func:`tactile_envs.grasp_records.preferred_approach`);
* ``kmeans``: a flat k-means codebook with as many clusters as the SOM has leaves;
* ``nearest``: the nearest training grasp (no clustering);
* ``random``: a uniformly random representative grasp of the SOM codebook of the right task;
* ``learned:PATH``: a stable-baselines3 model trained on ``TaskGrasp-v0`` (``scripts/train.py``)
  (:class:`policies.learned.LearnedGraspPlanner`): it sees the env's observation of the trial and
  picks one grasp of the codebook it was trained with;
* ``rehearsal`` (not run by default): the SOM's first 8 grasps of the task rehearsed in the same
  physics on a model of the *perceived* mug (a procedural mug of the observed dims and handle
  direction) at the lowest friction and highest mass of the ranges; the first that succeeds is
  executed (:class:`policies.grasping.RehearsalPlanner`);
* ``predictor`` (not run by default): every codebook grasp of the task fitted to the mug and
  ranked by a success predictor learned from grasps executed on train-family mugs (``predictor:
  PATH``: one of ``scripts/collect_grasp_outcomes.py``); the most probable is executed
  (:class:`policies.grasping.PredictorPlanner`);
* ``oracle`` (not run by default): the codebook in hindsight, the upper bound of any planner that
  picks one grasp of the SOM codebook (:class:`policies.grasping.CodebookOracle`): every grasp of
  the task is executed on the trial (nearest approach directions first) until one succeeds; its
  ``attempts`` column says how many that took.

Every planner is a :class:`policies.grasping.GraspPlanner` and fits the grasp it retrieved to the
queried mug (:func:`tactile_envs.grasp_adaptation.adapt_grasp_record`); ``--no-adapt-grasps``
executes the grasps as demonstrated, as the thesis does.

Every planner is run on the same trials (same mugs, tasks, yaws, seeds: the friction and mass
drawn per trial are the same for all), executed by the WAM (``--arm``), in ``TaskGrasp-v0`` with
raw actions (the chosen grasp's 14 kinematic numbers), so the physics and the scoring are
identical; each is asked inside the worker with what that worker's env observed, and a planner
that draws at random is reseeded per trial. Success rates get 95% Wilson score intervals, per
task, per mug and per friction bin (0.5-0.6 ... 0.9-1.0). The learning curve (Section 4.6.2)
runs novel trials twice, with codebook updates (a failed grasp is replaced by a demonstration,
the thesis's "human assistance") and frozen. A PNG shows the SOM's grasps on the three novel mugs
(Figs. 4.19-4.21).

With ``--out DIR`` every finished trial is appended at once to ``DIR/results.jsonl`` (one JSON
line per planner and trial, flushed to disk) and ``summary.txt`` / ``summary.json`` are rebuilt
from it; ``--resume`` runs only the trials missing from it (after Ctrl-C, SIGTERM or even
SIGKILL). A trial that fails is recorded with its error and the others go on (exit status 1).

    python scripts/evaluate_grasp.py --trials 10 --workers 2 --curve-trials 24 \\
        --figure docs/grasps_novel.png
    python scripts/evaluate_grasp.py --trials 10 --out outputs/grasp --resume
    python scripts/evaluate_grasp.py --mugs suite:test --mug-count 20 --trials 1 --planners som \\
        --perception tactile --touch-budgets 0 5 20 --budget-figure docs/grasp_touch_budgets.png
    python scripts/evaluate_grasp.py --trials 40 --backend ray --address HEAD:6379 --out outputs/g

``--backend ray`` runs one Ray task (one CPU) per trial on a local Ray runtime or a cluster
(``--address``); each Ray worker holds one env, the trials stream back as they finish, and the
results are those of the local backend. Every node needs the project installed.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "osmesa")

from policies.grasping.evaluation import (
    EXTRA_PLANNERS,
    PLANNERS,
    attempts_lines,
    budget_figure,
    check_planner_name,
    curve_lines,
    evaluate,
    fit_planners,
    grasp_figure,
    learning_curve,
    make_trials,
    open_results,
    outcome_figure,
    perception_table,
    read_results,
    summary_json,
    summary_table,
    trial_mugs,
)
from policies.som import GraspCodebook, load_grasp_dataset
from tactile_envs._paths import assets_dir
from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.grasp_records import TASK_NAMES
from tactile_envs.io import atomic_write_json, atomic_write_text
from tactile_envs.objects.grasp_mugs import mug_label
from tactile_envs.results import handle_sigterm, import_ray
from tactile_envs.sim.mug_presentation import check_azimuth_range, presentation_range


def _planner_name(value: str) -> str:
    """``--planners``: :func:`policies.grasping.evaluation.check_planner_name`."""
    try:
        return check_planner_name(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def main(argv: list[str] | None = None) -> int:
    p = _parser()
    a = p.parse_args(argv)
    if a.trials < 1 or a.workers < 1 or a.curve_trials < 0:
        p.error("--trials and --workers must be >= 1, --curve-trials >= 0")
    if any(b < 0 for b in a.touch_budgets):
        p.error(f"--touch-budgets must be >= 0, got {a.touch_budgets}")
    if a.budget_figure is not None and a.perception != "tactile":
        p.error("--budget-figure needs --perception tactile")
    if a.resume and a.out is None:
        p.error("--resume needs --out (the folder of the run to continue)")
    if a.backend == "ray":
        try:
            import_ray()
        except ImportError as exc:
            p.error(str(exc))
    elif a.address is not None:
        p.error("--address needs --backend ray")
    for flag, path in (("--dataset", a.dataset), ("--codebook", a.codebook)):
        if not path.is_file():
            p.error(f"argument {flag}: no file at {str(path)!r}")
    return _run(a)


def _parser() -> argparse.ArgumentParser:
    from tactile_scripts.cli import add_backend_flags, script_parser

    p = script_parser(__doc__, "evaluate_grasp.py", whole_doc=True)
    arg = p.add_argument
    # fmt: off
    arg("--trials", type=int, default=10, help="trials per mug and task")
    arg("--mugs", nargs="+", default=["novel"],
        help="the mugs of the trials: 'novel' (the thesis's three), 'training', a mug name or "
        "path, or a split of the mug families ('suite:test': its first --mug-count mugs); "
        "several are combined in order (a mug named twice is evaluated once)")
    arg("--mug-count", type=int, default=20,
        help="mugs taken from a mug-family split named by --mugs (its first ids)")
    arg("--perception", choices=("truth", "tactile"), default="truth",
        help="truth: the planner is told the mug's dims and handle direction (the thesis); "
        "tactile: they are estimated from touches before the grasp")
    arg("--touch-budgets", nargs="+", type=int, default=[20],
        help="with --perception tactile: the touch budgets to evaluate (each trial at each)")
    add_backend_flags(p, "trial", max(1, os.cpu_count() or 1))
    arg("--seed", type=int, default=0, help="seed of the trials' yaws and the planners")
    grasps = assets_dir() / "grasps"
    arg("--dataset", type=Path, default=grasps / "dataset.npz",
        help="grasp training set (scripts/collect_grasps.py)")
    arg("--codebook", type=Path, default=grasps / "codebook.npz",
        help="the SOM codebook (scripts/collect_grasps.py)")
    arg("--planners", nargs="*", default=list(PLANNERS), type=_planner_name,
        help=f"any of {', '.join(PLANNERS + EXTRA_PLANNERS)}, predictor:PATH (a grasp success "
        "predictor), learned:PATH (a TaskGrasp-v0 model)")
    arg("--disturbance-scale", type=float, default=2.0,
        help="disturbance forces of the hold test, in mug weights")
    arg("--friction-range", type=float, nargs=2, default=(0.5, 1.0), metavar=("LOW", "HIGH"),
        help="hand-mug sliding friction drawn per trial (1.0 1.0: the demonstrations' friction)")
    arg("--mass-range", type=float, nargs=2, default=(0.8, 1.25), metavar=("LOW", "HIGH"),
        help="mug mass drawn per trial, as a multiple of the nominal ceramic mug's")
    arg("--arm", choices=("floating", "wam"), default="wam",
        help="what carries the hand: the floating wrist or the WAM arm")
    arg("--handle-azimuths", default="auto", metavar="LO,HI|any|auto",
        help="handle azimuths (deg either side of straight ahead) the mug is presented at: "
        "'auto' = 30,120 with the WAM (its reach) and any with the floating wrist")
    arg("--no-adapt-grasps", action="store_true",
        help="execute the retrieved grasps as demonstrated (the thesis) instead of fitted to the "
        "mug's approach direction and dims")
    arg("--curve-trials", type=int, default=0, help="0: no learning curve")
    arg("--figure", type=Path, default=None, help="PNG of the SOM's novel-mug grasps")
    arg("--budget-figure", type=Path, default=None,
        help="PNG of success vs touch budget (with --perception tactile)")
    arg("--outcome-figure", type=Path, default=None,
        help="PNG of one success and one failure per task of the first planner")
    arg("--out", type=Path, default=None, help="folder of results.jsonl and summary.txt/.json")
    arg("--resume", action="store_true", help="run only the trials missing from OUT/results.jsonl")
    # fmt: on
    return p


def _azimuth_arg(text: str) -> Any:
    """``--handle-azimuths``: 'auto', 'any' (None) or 'LO,HI' degrees."""
    if text in ("auto", "any"):
        return "auto" if text == "auto" else None
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return check_azimuth_range((float(parts[0]), float(parts[1])), "--handle-azimuths")
    except ValueError as exc:
        raise SystemExit(
            f"--handle-azimuths must be 'auto', 'any' or LO,HI degrees (0 <= LO <= HI <= 180), "
            f"got {text!r}" + (f": {exc}" if str(exc) else "")
        ) from None


def _run(a: argparse.Namespace) -> int:
    mugs = trial_mugs(a.mugs, a.mug_count)
    # one --mugs value as given; several: the resolved mugs, a list TaskGraspEnv accepts
    mugs_arg = a.mugs[0] if len(a.mugs) == 1 else [mug_label(m) for m in mugs]
    fit = not a.no_adapt_grasps
    env_kwargs: dict[str, Any] = {
        "mugs": mugs_arg, "disturbance_scale": a.disturbance_scale,
        "friction_range": tuple(a.friction_range), "mass_range": tuple(a.mass_range),
        "arm": a.arm, "handle_azimuth_range": _azimuth_arg(a.handle_azimuths),
    }  # fmt: skip
    TaskGraspEnv(action_type="raw", **env_kwargs)  # bad settings fail here, before any trial
    azimuths = presentation_range(a.arm, env_kwargs["handle_azimuth_range"])
    codebook = GraspCodebook.load(a.codebook)
    planners = fit_planners(
        load_grasp_dataset(a.dataset), codebook, a.seed, a.planners, fit, env_kwargs
    )
    budgets = tuple(a.touch_budgets) if a.perception == "tactile" else (None,)
    trials = make_trials(mugs, TASK_NAMES, a.trials, a.seed, budgets, azimuths)
    results_file = None
    if a.out is not None:
        config = {  # what the results depend on: a resumed run must have the same
            "seed": a.seed, "mugs": a.mugs[0] if len(a.mugs) == 1 else list(a.mugs),
            "mug_count": a.mug_count, "perception": a.perception,
            "friction_range": list(a.friction_range), "mass_range": list(a.mass_range),
            "arm": a.arm, "handle_azimuths": None if azimuths is None else list(azimuths),
            "adapt_grasps": fit, "disturbance_scale": a.disturbance_scale,
            "dataset": str(a.dataset), "codebook": str(a.codebook),
        }  # fmt: skip
        results_file = open_results(a.out / "results.jsonl", config, a.resume)
    where = {"backend": a.backend, "address": a.address}  # where the trials run
    t0 = time.perf_counter()
    interrupted = False
    with handle_sigterm():
        try:
            results = evaluate(planners, trials, a.workers, env_kwargs, results_file, **where)
        except KeyboardInterrupt:
            if results_file is None:
                raise
            interrupted = True
            results = read_results(planners, trials, results_file)
        finally:
            if results_file is not None:
                results_file.close()
    table = summary_table(trials, results)
    missing = {n: sum(r is None for r in res) for n, res in results.items()}
    if results_file is not None:
        atomic_write_text(a.out / "summary.txt", table + "\n")
        atomic_write_json(a.out / "summary.json", summary_json(trials, results))
    if interrupted:
        print(table)
        print(
            f"interrupted: {sum(len(trials) - m for m in missing.values())} of "
            f"{len(trials) * len(planners)} trials are in {results_file.path}; rerun with "
            "--resume to finish"
        )
        return 130
    print(
        f"{len(trials)} trials x {len(planners)} planners in {time.perf_counter() - t0:.0f} s "
        f"(codebook: {codebook.n_leaves} grasps; disturbance {a.disturbance_scale} x weight)"
    )
    print(table)
    if a.perception == "tactile":
        print(perception_table(trials, results))
    for line in attempts_lines(results):
        print(line)
    if a.curve_trials:  # on the evaluated mugs (the thesis's novel ones by default), as presented
        curve = learning_curve(
            codebook, a.curve_trials, a.seed, a.workers, env_kwargs, mugs=mugs,
            azimuth_range=azimuths, adapt_grasps=fit, **where,
        )  # fmt: skip
        for line in curve_lines(curve):
            print(line)
    if a.budget_figure is not None:
        budget_figure(trials, results, a.budget_figure)
        print(f"success vs touch budget -> {a.budget_figure}")
    if a.outcome_figure is not None:
        for line in outcome_figure(trials, results, planners, env_kwargs, a.outcome_figure):
            print("outcome figure:", line)
        print(f"outcomes -> {a.outcome_figure}")
    if a.figure is not None:
        for line in grasp_figure(codebook, a.figure, a.seed, env_kwargs, fit):
            print("figure:", line)
        print(f"figure -> {a.figure}")
    if any(missing.values()):
        per = ", ".join(f"{n}: {m}" for n, m in missing.items() if m)
        print(f"{sum(missing.values())} trials failed ({per}); their errors are listed above")
        if results_file is not None:
            print(f"(and in {results_file.path}); rerun with --resume to retry them")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
