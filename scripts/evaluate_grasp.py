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
* ``oracle`` (not run by default): the codebook in hindsight, the upper bound of any planner that
  picks one grasp of the SOM codebook (:class:`policies.grasping.CodebookOracle`). Every codebook
  grasp of the trial's task is executed on the trial (nearest approach directions first, stopping
  at the first success); the trial counts as a success if any grasp succeeds. Its ``attempts``
  column says how many grasps that took.

Every planner is a :class:`policies.grasping.GraspPlanner`: ``plan_trial(trial)`` gives the grasp
record to execute (the codebooks through :class:`policies.grasping.CodebookPlanner`). Each fits
the grasp it retrieved to the queried mug (:func:`tactile_envs.grasp_adaptation.adapt_grasp_record`:
turned to the query's approach direction, moved for its dims); ``--no-adapt-grasps`` executes the
grasps as demonstrated, as the thesis does.

The grasps are executed by the WAM (``--arm wam``, the env's default; the mug is presented with
its handle 30-120 deg to either side, ``--handle-azimuths``) or by the floating wrist
(``--arm floating``, any yaw).

Every planner is run on the same trials (same mugs, tasks, yaws, seeds: the friction and mass
drawn per trial are the same for all) in ``TaskGrasp-v0`` with raw actions (the chosen grasp's 14
kinematic numbers), so the physics and the scoring are identical; each is asked inside the worker
with what that worker's env observed, and a planner that draws at random is reseeded per trial.
Success rates get 95% Wilson score intervals. The learning curve (Section 4.6.2) runs a sequence of
novel trials twice, with codebook updates (a failed grasp is replaced by a scripted demonstration,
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
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("MUJOCO_GL", "osmesa")

from policies.grasping import (
    CodebookOracle,
    CodebookPlanner,
    GraspPlanner,
    ScriptedDemonstrator,
    handle_direction,
)
from policies.som import (
    GraspCodebook,
    KMeansCodebook,
    MultiStepSOM,
    NearestNeighbourGrasp,
    RandomCodebookGrasp,
    load_grasp_dataset,
    novel_grasp_record,
)
from tactile_envs._paths import assets_dir
from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.grasp_records import (
    KINEMATICS_FIELDS,
    TASK_NAMES,
    field_columns,
    preferred_approach,
)
from tactile_envs.io import atomic_savefig
from tactile_envs.objects import NOVEL_MUGS, grasp_mug
from tactile_envs.objects.grasp_mugs import mug_label
from tactile_envs.sim.mug_presentation import check_azimuth_range, mug_yaw, presentation_range

PLANNERS = ("som", "kmeans", "nearest", "random")
#: Planners that are run only when named (costly).
EXTRA_PLANNERS = ("oracle",)


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion (Wilson 1927)."""
    if n <= 0:
        return (0.0, 1.0)
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n={n}], got {successes}")
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def make_trials(
    mugs: Sequence[Any],
    tasks: Sequence[str],
    per_cell: int,
    seed: int,
    touch_budgets: Sequence[int | None] = (None,),
    azimuth_range: tuple[float, float] | None = None,
) -> list[dict[str, Any]]:
    """The evaluation trials: every mug x task ``per_cell`` times with a seeded random yaw.

    ``azimuth_range``: the handle azimuths the mug is presented at
    (:func:`tactile_envs.sim.mug_presentation.mug_yaw`, as ``TaskGrasp-v0`` draws them; None: any
    yaw).

    Each trial also gets a seed (``TaskGrasp-v0``'s ``reset(seed=...)``: what the env draws per
    episode, such as the friction, follows from it). With tactile perception every situation is
    repeated for each of ``touch_budgets`` (same mug, task, yaw and seed: paired comparisons);
    ``None`` = the true dims and handle direction are observed.
    """
    rng = np.random.default_rng(seed)
    situations = [
        {"mug": m, "task": t, "yaw": float(rng.uniform(-math.pi, math.pi))}
        for m in mugs
        for t in tasks
        for _ in range(per_cell)
    ]
    if azimuth_range is not None:
        handles = {m: grasp_mug(m).handle_direction for m in mugs}
        for s in situations:
            s["yaw"] = mug_yaw(s["yaw"], handles[s["mug"]], azimuth_range)
    for s in situations:
        s["seed"] = int(rng.integers(2**31 - 1))
    return [{**s, "touch_budget": b} for b in touch_budgets for s in situations]


def env_options(trial: dict[str, Any]) -> dict[str, Any]:
    """The ``TaskGrasp-v0`` reset options of a trial (mug, task, yaw)."""
    return {k: trial[k] for k in ("mug", "task", "yaw")}


def fit_planners(
    dataset: Any,
    codebook: GraspCodebook,
    seed: int,
    names: Sequence[str] = PLANNERS,
    adapt_grasps: bool = True,
) -> dict[str, GraspPlanner]:
    """The planners of the module docstring, fitted on ``dataset`` (SOM: ``codebook``); each
    fits its grasp to the trial's mug unless ``adapt_grasps`` is False."""
    out: dict[str, GraspPlanner] = {}
    fit = adapt_grasps
    for name in names:
        if name == "som":
            out[name] = CodebookPlanner(codebook, name, fit)
        elif name == "kmeans":
            km = KMeansCodebook(codebook.n_leaves, random_state=seed, n_init=4).fit(dataset)
            out[name] = CodebookPlanner(km, name, fit)
        elif name == "nearest":
            out[name] = CodebookPlanner(NearestNeighbourGrasp().fit(dataset), name, fit)
        elif name == "random":
            rnd = RandomCodebookGrasp(random_state=seed).fit(codebook)
            out[name] = CodebookPlanner(rnd, name, fit)
        elif name == "oracle":
            out[name] = CodebookOracle(codebook, fit)
        elif name.startswith("learned:"):
            from policies.learned import LearnedGraspPlanner

            path = name.split(":", 1)[1]
            out[name] = LearnedGraspPlanner.load(path, {"adapt_grasps": fit})
        else:
            raise ValueError(
                f"unknown planner {name!r}; choose from {PLANNERS + EXTRA_PLANNERS} or learned:PATH"
            )
    return out


_ENV_KWARGS: dict[str, Any] = {}
_ENVS: dict[Any, TaskGraspEnv] = {}
_PLANNERS: dict[str, GraspPlanner] = {}


def _init_worker(
    env_kwargs: dict[str, Any], planners: dict[str, GraspPlanner] | None = None
) -> None:
    global _ENV_KWARGS, _PLANNERS
    _ENV_KWARGS = dict(env_kwargs)
    _ENVS.clear()
    _PLANNERS = dict(planners or {})


def _env(touch_budget: int | None) -> TaskGraspEnv:
    """This worker's env for a trial's touch budget (``None``: true perception)."""
    if touch_budget not in _ENVS:
        kwargs = dict(_ENV_KWARGS)
        if touch_budget is not None:
            kwargs.update(perception="tactile", touch_budget=int(touch_budget))
        _ENVS[touch_budget] = TaskGraspEnv(action_type="raw", **kwargs)
    return _ENVS[touch_budget]


_KINEMATICS = field_columns(KINEMATICS_FIELDS)
#: ``info`` entries copied into each trial's result when the env reports them (physics and
#: perception diagnostics).
INFO_FIELDS = (
    "friction",
    "mass",
    "force_closure",
    "epsilon",
    "max_tilt_deg",
    "upright_ok",
    "reachable",
    "simulation_unstable",
    "estimated_dims",
    "true_dims",
    "dims_error_mm",
    "handle_angle_error_deg",
    "n_touches",
)


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _execute(trial: dict[str, Any], record: np.ndarray, env: TaskGraspEnv) -> dict[str, Any]:
    _, reward, _, _, info = env.step(np.asarray(record[_KINEMATICS], dtype=np.float32))
    out = {
        "success": bool(info["is_success"]),
        "reward": float(reward),
        "lifted": bool(info["lifted"]),
        "task_ok": bool(info["task_ok"]),
        "executed_record": info["executed_record"],
    }
    out.update({k: _jsonable(info[k]) for k in INFO_FIELDS if k in info})
    return out


def _run_trial(job: tuple[dict[str, Any], np.ndarray]) -> dict[str, Any]:
    """Execute a given grasp record on a trial (the planner was asked beforehand)."""
    trial, record = job
    env = _env(trial.get("touch_budget"))
    env.reset(seed=trial.get("seed", 0), options=env_options(trial))
    return _execute(trial, record, env)


def perceived_trial(trial: dict[str, Any], obs: dict[str, np.ndarray]) -> dict[str, Any]:
    """The trial as a planner sees it: plus the observed ``object_dims`` and ``handle_direction``
    (the truth, or the tactile estimate; :class:`policies.grasping.GraspPlanner`)."""
    return {
        **trial,
        "object_dims": np.asarray(obs["object_dims"], dtype=float),
        "handle_direction": np.asarray(obs["handle_direction"], dtype=float),
    }


def _run_planned_trial(job: tuple[tuple[str, int, dict[str, Any]], None]) -> dict[str, Any]:
    """Reset (perceiving the mug), ask the planner with what was observed, execute."""
    name, _, trial = job[0]
    env = _env(trial.get("touch_budget"))
    obs, _ = env.reset(seed=trial.get("seed", 0), options=env_options(trial))
    planner = _PLANNERS[name]
    planner.reseed(trial.get("seed", 0))  # its draws follow the trial, not the worker
    record = np.asarray(planner.plan_trial(perceived_trial(trial, obs)), dtype=float)
    return _execute(trial, record, env)


def _run_oracle_trial(job: tuple[dict[str, Any], list[np.ndarray]]) -> dict[str, Any]:
    trial, records = job
    best: dict[str, Any] | None = None
    attempts = 0
    for rec in records:
        r = _run_trial((trial, rec))
        attempts += 1
        if best is None or r["reward"] > best["reward"]:
            best = r
        if r["success"]:
            break
    assert best is not None
    return {**best, "attempts": attempts}


def run_oracle(
    oracle: CodebookOracle, trials: list[dict[str, Any]], *args: Any, **kwargs: Any
) -> list[dict[str, Any] | None]:
    """:class:`CodebookOracle` on each trial (the best grasp's result and the attempts used);
    the other arguments are :func:`_map_in_workers`'."""
    jobs = [(tr, oracle.ranked_records(tr)) for tr in trials]
    return _map_in_workers(_run_oracle_trial, jobs, *args, **kwargs)


def run_trials(
    jobs: list[tuple[dict[str, Any], np.ndarray]], *args: Any, **kwargs: Any
) -> list[dict[str, Any] | None]:
    """Execute (trial, record) jobs in ``TaskGrasp-v0`` (raw actions), in order; the other
    arguments are :func:`_map_in_workers`' (workers, env_kwargs, on_outcome, backend, address)."""
    return _map_in_workers(_run_trial, jobs, *args, **kwargs)


def _map_in_workers(
    fn: Any,
    jobs: list[Any],
    workers: int,
    env_kwargs: dict[str, Any],
    on_outcome: Any = None,
    *,
    backend: str = "local",
    address: str | None = None,
    planners: dict[str, GraspPlanner] | None = None,
) -> list[dict[str, Any] | None]:
    """``fn`` over ``jobs``, in this process, a pool of env-holding workers or Ray tasks.

    Each worker holds ``TaskGrasp-v0`` envs built from ``env_kwargs`` and a copy of ``planners``
    (pickled to it), so that a planner can be asked with what the worker's env observed.

    Results in job order. A job that raises gives ``None`` (and its error to ``on_outcome``,
    called as each job ends); with ``on_outcome=None`` the first error is raised once all jobs
    are done. Workers die with this process; with ``backend="ray"`` each job is one Ray task
    whose worker holds one env (:func:`tactile_envs.results.run_jobs`).
    """
    from tactile_envs.results import run_jobs

    outcomes = run_jobs(
        fn, jobs, workers=workers, on_outcome=on_outcome, initializer=_init_worker,
        initargs=(env_kwargs, planners), backend=backend, address=address,
    )  # fmt: skip
    if on_outcome is None:
        failed = [o for o in outcomes if not o.ok]
        if failed:
            first = failed[0].error
            raise RuntimeError(f"{len(failed)} of {len(jobs)} trials failed; first: {first}")
    return [o.value if o.ok else None for o in outcomes]


TRIAL_KEY_FIELDS = ("planner", "trial", "mug", "task", "yaw", "touch_budget")
RESULTS_KIND = "tactile_envs.evaluate_grasp"


def _trial_key(name: str, i: int, tr: dict[str, Any]) -> tuple:
    budget = tr.get("touch_budget")
    return (
        name,
        float(i),
        tr["mug"],
        tr["task"],
        float(tr["yaw"]),
        None if budget is None else float(budget),
    )


def evaluate(
    planners: dict[str, GraspPlanner],
    trials: list[dict[str, Any]],
    workers: int = 1,
    env_kwargs: dict[str, Any] | None = None,
    results_file: Any = None,
    *,
    backend: str = "local",
    address: str | None = None,
) -> dict[str, list[dict[str, Any] | None]]:
    """Run every planner on the same trials; results per planner, in trial order.

    ``backend="ray"`` runs one Ray task per trial (``address``: the cluster; see
    :func:`tactile_envs.results.run_jobs`); the results are the same as with the local backend.

    Without ``results_file`` a failing trial raises (after the others finish). With a
    :class:`tactile_envs.results.ResultsFile` (keys :data:`TRIAL_KEY_FIELDS`) each trial is
    appended to it as it finishes, the trials it already holds are not run again, a failing
    trial is recorded with its error, and the results are read back from it (``None`` where a
    trial failed).
    """
    env_kwargs = dict(env_kwargs or {})
    bad = {n: type(p).__name__ for n, p in planners.items() if not isinstance(p, GraspPlanner)}
    if bad:
        raise TypeError(f"planners must be GraspPlanner instances (CodebookPlanner(...)): {bad}")
    done = set() if results_file is None else results_file.finished_keys()
    on_outcome = None
    if results_file is not None:

        def on_outcome(o: Any) -> None:
            name, i, tr = o.job[0]
            rec = {"planner": name, "trial": i, **tr, "seconds": round(o.seconds, 3)}
            if o.ok:
                rec.update(status="ok", result=o.value)
            else:
                rec.update(status="error", error=o.error, traceback=o.traceback)
                print(f"trial {i} ({tr['mug']}, {tr['task']}) of {name} failed: {o.error}")
            results_file.append(rec)

    def todo(name: str) -> list[tuple[int, dict[str, Any]]]:
        return [(i, tr) for i, tr in enumerate(trials) if _trial_key(name, i, tr) not in done]

    jobs, oracle_jobs = [], []
    for name, planner in planners.items():
        for i, tr in todo(name):
            if isinstance(planner, CodebookOracle):
                oracle_jobs.append(((name, i, tr), planner.ranked_records(tr)))
            else:  # planned in the worker, from what its env observed
                jobs.append(((name, i, tr), None))
    out: dict[str, list[dict[str, Any] | None]] = {n: [None] * len(trials) for n in planners}
    asked = {n: p for n, p in planners.items() if not isinstance(p, CodebookOracle)}
    for batch, fn in ((jobs, _run_planned_trial), (oracle_jobs, _run_keyed_oracle_trial)):
        if not batch:
            continue
        res = _map_in_workers(
            fn,
            batch,
            workers,
            env_kwargs,
            on_outcome,
            backend=backend,
            address=address,
            planners=asked if fn is _run_planned_trial else None,
        )
        for ((name, i, _), _), r in zip(batch, res):
            out[name][i] = r
    if results_file is not None:
        return read_results(planners, trials, results_file)
    return out


def read_results(
    planners: Sequence[str], trials: list[dict[str, Any]], results_file: Any
) -> dict[str, list[dict[str, Any] | None]]:
    """Per planner, in trial order, the results a results file holds (``None``: none or failed)."""
    out: dict[str, list[dict[str, Any] | None]] = {n: [None] * len(trials) for n in planners}
    index = {_trial_key(n, i, tr): (n, i) for n in planners for i, tr in enumerate(trials)}
    for rec in results_file.records:
        at = index.get(results_file.key(rec))
        if at is not None and rec.get("status") == "ok":
            out[at[0]][at[1]] = rec["result"]
    return out


def _run_keyed_oracle_trial(job: tuple[tuple[str, int, dict[str, Any]], list]) -> dict[str, Any]:
    return _run_oracle_trial((job[0][2], job[1]))


def budget_label(budget: int | None) -> str:
    """How a touch budget is shown: ``"truth"`` (true perception) or ``"N touches"``."""
    return "truth" if budget is None else f"{int(budget)} touches"


def summary_table(trials: list[dict[str, Any]], results: dict[str, list[dict[str, Any]]]) -> str:
    """Success rate [95% Wilson CI] per (perception) x mug x task and overall, one column per
    planner."""
    budgets = sorted({t.get("touch_budget") for t in trials}, key=lambda b: -1 if b is None else b)
    cells = sorted({(t["mug"], t["task"]) for t in trials}, key=lambda c: (str(c[0]), c[1]))
    names = list(results)
    width = {n: max(26, len(n) + 2) for n in names}
    head = f"{'perception':12s} {'mug':16s} {'task':15s}" + "".join(
        f"{n:>{width[n]}s}" for n in names
    )
    lines = [head, "-" * len(head)]

    def fmt(succ: list[bool]) -> str:  # trials that failed to run (None) are left out
        k, n = int(np.sum(succ)), len(succ)
        lo, hi = wilson_interval(k, n)
        return f"{k:3d}/{n:<3d} {k / max(n, 1):4.2f} [{lo:.2f},{hi:.2f}]"

    def successes(n: str, idx: Sequence[int]) -> list[bool]:
        return [results[n][i]["success"] for i in idx if results[n][i] is not None]

    for budget in budgets:
        label = budget_label(budget)
        at = [i for i, t in enumerate(trials) if t.get("touch_budget") == budget]
        for mug, task in cells:
            idx = [i for i in at if trials[i]["mug"] == mug and trials[i]["task"] == task]
            row = f"{label:12s} {_mug_label(mug):16s} {task:15s}"
            row += "".join(f"{fmt(successes(n, idx)):>{width[n]}s}" for n in names)
            lines.append(row)
        for task in sorted({t for _, t in cells}):
            idx = [i for i in at if trials[i]["task"] == task]
            row = f"{label:12s} {'all':16s} {task:15s}"
            row += "".join(f"{fmt(successes(n, idx)):>{width[n]}s}" for n in names)
            lines.append(row)
        lines.append("-" * len(head))
        row = f"{label:12s} {'all':16s} {'both':15s}"
        row += "".join(f"{fmt(successes(n, at)):>{width[n]}s}" for n in names)
        lines.append(row)
        lines.append("-" * len(head))
    return "\n".join(lines)


def _mug_label(mug: Any) -> str:
    text = str(mug)
    return text if len(text) <= 16 else "..." + text[-13:]


def perception_table(
    trials: list[dict[str, Any]], results: dict[str, list[dict[str, Any] | None]]
) -> str:
    """Median and worst dimension (mm) and handle-angle (deg) errors per touch budget.

    Perception does not depend on the planner, so the first planner's trials are used.
    """
    res = next(iter(results.values()))
    lines = []
    for budget in sorted(
        {t.get("touch_budget") for t in trials if t.get("touch_budget") is not None}
    ):
        rows = [
            r for t, r in zip(trials, res)
            if r is not None and t.get("touch_budget") == budget and "dims_error_mm" in r
        ]  # fmt: skip
        if not rows:
            continue
        dims = np.abs(np.array([r["dims_error_mm"] for r in rows], dtype=float))
        ang = np.array([r["handle_angle_error_deg"] for r in rows], dtype=float)
        lines.append(
            f"{budget_label(budget):12s} n={len(rows):3d}  dims error (L, W, H) median "
            f"{np.round(np.median(dims, axis=0), 1).tolist()} mm, worst "
            f"{np.round(dims.max(axis=0), 1).tolist()} mm; handle angle median "
            f"{np.median(ang):.1f} deg, worst {ang.max():.1f} deg"
        )
    return "\n".join(lines)


def budget_figure(
    trials: list[dict[str, Any]], results: dict[str, list[dict[str, Any] | None]], path: Path
) -> None:
    """PNG: success rate (95% Wilson CI) vs touch budget per planner and task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    budgets = sorted({t["touch_budget"] for t in trials if t.get("touch_budget") is not None})
    tasks = sorted({t["task"] for t in trials})
    fig, axes = plt.subplots(1, len(tasks) + 1, figsize=(4.2 * (len(tasks) + 1), 3.6), sharey=True)
    for ax, task in zip(axes, [*tasks, None]):
        for name, res in results.items():
            rate, lo, hi = [], [], []
            for b in budgets:
                succ = [
                    r["success"] for t, r in zip(trials, res)
                    if r is not None and t.get("touch_budget") == b
                    and (task is None or t["task"] == task)
                ]  # fmt: skip
                k, n = int(np.sum(succ)), len(succ)
                ci = wilson_interval(k, n)
                rate.append(k / max(n, 1))
                lo.append(rate[-1] - ci[0])
                hi.append(ci[1] - rate[-1])
            ax.errorbar(budgets, rate, yerr=[lo, hi], marker="o", capsize=3, label=name)
        ax.set_title(task or "both tasks")
        ax.set_xlabel("touch budget")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate (95% Wilson CI)")
    axes[-1].legend(fontsize=8)
    fig.suptitle("Grasp success with tactile perception vs touches")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_savefig(fig, path, dpi=90)
    plt.close(fig)


def outcome_figure(
    trials: list[dict[str, Any]],
    results: dict[str, list[dict[str, Any] | None]],
    planners: dict[str, GraspPlanner],
    env_kwargs: dict[str, Any],
    path: Path,
) -> list[str]:
    """PNG: one success and one failure per task of the first planner, re-run and rendered.

    Each shown trial is executed again in this process (deterministic: the same outcome as in the
    evaluation, which is checked) and rendered in its held state.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name = next(n for n, p in planners.items() if not isinstance(p, CodebookOracle))
    picks: list[tuple[int, str]] = []
    for task in sorted({t["task"] for t in trials}):
        for want in (True, False):
            for i, (t, r) in enumerate(zip(trials, results[name])):
                if r is not None and t["task"] == task and r["success"] == want:
                    picks.append((i, "success" if want else "failure"))
                    break
    if not picks:
        return []
    _init_worker({**env_kwargs, "render_mode": "rgb_array"}, {name: planners[name]})
    fig, axes = plt.subplots(1, len(picks), figsize=(4.0 * len(picks), 3.4), squeeze=False)
    notes = []
    try:
        for ax, (i, verdict) in zip(axes[0], picks):
            tr = trials[i]
            r = _run_planned_trial(((name, i, tr), None))
            env = _env(tr.get("touch_budget"))
            ax.imshow(env.render())
            ax.set_axis_off()
            why = "" if r["success"] else (
                " (not lifted)" if not r["lifted"] else " (task rule)" if not r["task_ok"]
                else " (pushed out)"
            )  # fmt: skip
            ax.set_title(f"{tr['task']}: {verdict}{why}\n{_mug_label(tr['mug'])}", fontsize=9)
            same = r["success"] == results[name][i]["success"]
            notes.append(f"{tr['task']} {verdict}: trial {i} ({tr['mug']}), rerun agrees: {same}")
    finally:
        for env in _ENVS.values():
            env.close()
        _ENVS.clear()
    fig.suptitle(f"{name} grasps: one success and one failure per task")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.9))
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_savefig(fig, path, dpi=90)
    plt.close(fig)
    return notes


def learning_curve(
    codebook: GraspCodebook,
    n_trials: int,
    seed: int,
    workers: int,
    env_kwargs: dict[str, Any],
    *,
    mugs: Sequence[Any] = NOVEL_MUGS,
    azimuth_range: tuple[float, float] | None = None,
    adapt_grasps: bool = True,
    backend: str = "local",
    address: str | None = None,
) -> dict[str, np.ndarray]:
    """Success of the SOM planner over a sequence of novel trials, updated vs frozen (4.6.2).

    The trials draw a mug of ``mugs`` (the thesis's three novel mugs by default), a task and a
    fresh yaw per step (presented within ``azimuth_range`` as ``TaskGrasp-v0`` does).

    Frozen: the codebook as given. With updates (:meth:`MultiStepSOM.from_codebook`), after every
    trial ``MultiStepSOM.update`` adds the executed record (success) or the scripted
    demonstrator's record on the same mug in the same orientation (failure; the demonstrator is
    given the query's task, dims and approach, Eq. 4.13), refitting that task's branch.
    """
    trials = make_trials(mugs, TASK_NAMES, 1, seed)
    rng = np.random.default_rng(seed + 1)
    seq = [trials[i] for i in rng.integers(len(trials), size=n_trials)]
    handles = {m: grasp_mug(m).handle_direction for m in mugs}
    for k, tr in enumerate(seq):  # fresh yaw per step
        u = float(rng.uniform(-math.pi, math.pi))
        seq[k] = {**tr, "yaw": mug_yaw(u, handles[tr["mug"]], azimuth_range)}
    frozen = CodebookPlanner(codebook, "som", adapt_grasps)
    jobs = [(tr, frozen.plan_trial(tr)) for tr in seq]
    frozen_res = run_trials(jobs, workers, env_kwargs, backend=backend, address=address)
    updated = MultiStepSOM.from_codebook(codebook)
    live = CodebookPlanner(
        updated, "som_updated", adapt_grasps
    )  # selects from the current codebook_
    demo = ScriptedDemonstrator(seed=seed, max_attempts=30)
    _init_worker(env_kwargs)
    upd_succ = []
    for tr in seq:
        rec = live.plan_trial(tr)
        r = _run_trial((tr, rec))
        upd_succ.append(r["success"])
        obj = grasp_mug(tr["mug"])
        demo.object_factory = lambda dims, obj=obj: obj
        rec_upd = r["executed_record"]
        if not r["success"]:  # the demonstrator is told the query (Psi_novel, Eq. 4.13)
            query = preferred_approach(tr["task"], handle_direction(tr["mug"], tr["yaw"]))
            rec_upd = novel_grasp_record(rec_upd, obj.dims, task=tr["task"], approach=query)
        try:
            updated.update(rec_upd, r["success"], demo)
        except RuntimeError:
            pass  # the demonstrator found no grasp: keep the codebook as it is
    return {
        "frozen": np.array([r["success"] for r in frozen_res], dtype=bool),
        "updated": np.array(upd_succ, dtype=bool),
    }


def grasp_figure(
    codebook: GraspCodebook, path: Path, seed: int, env_kwargs: dict, adapt_grasps: bool = True
) -> list[str]:
    """Render the SOM's grasp of every novel mug x task (Figs. 4.19-4.21) to a PNG grid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco

    from tactile_envs.sim.grasp import execute_grasp
    from tactile_envs.sim.grasp_scene import build_grasp_scene

    som = CodebookPlanner(codebook, "som", adapt_grasps)
    cfg = TaskGraspEnv(action_type="raw", **env_kwargs).grasp_config
    fig, axes = plt.subplots(len(NOVEL_MUGS), 2, figsize=(9, 3.4 * len(NOVEL_MUGS)))
    notes = []
    rng = np.random.default_rng(seed)
    arm = env_kwargs.get("arm", "wam")
    azimuths = presentation_range(arm, env_kwargs.get("handle_azimuth_range", "auto"))
    for i, mug in enumerate(NOVEL_MUGS):
        obj = grasp_mug(mug)
        scene = build_grasp_scene(obj, arm=arm)
        for j, task in enumerate(("delivery", "transportation")):
            yaw = mug_yaw(float(rng.uniform(-math.pi, math.pi)), obj.handle_direction, azimuths)
            tr = {"mug": mug, "task": task, "yaw": yaw}
            rec = som.plan_trial(tr)
            approach = preferred_approach(task, handle_direction(mug, yaw))
            cam = mujoco.MjvCamera()
            cam.distance = 0.42
            cam.azimuth = math.degrees(math.atan2(approach[1], approach[0])) + 115.0
            cam.elevation = -18.0 if task == "delivery" else -32.0
            out = execute_grasp(scene, rec, task, yaw=yaw, config=cfg)
            # execute_grasp leaves the held state (before the disturbances): view it from the side
            cam.lookat[:] = scene.object_centre()
            ax = axes[i, j]
            ax.imshow(scene.render(560, 420, camera=cam))
            ax.set_axis_off()
            label = mug.replace("mug_", "").capitalize()
            verdict = "success" if out.success else "failed"
            ax.set_title(f"{label}: {task} ({verdict})", fontsize=10)
            notes.append(f"{mug} {task}: {verdict}")
        scene.close()
    fig.suptitle("SOM codebook grasps on the novel mugs (cf. thesis Figs. 4.19-4.21)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_savefig(fig, path, dpi=90)
    plt.close(fig)
    return notes


def _planner_name(value: str) -> str:
    if value in PLANNERS + EXTRA_PLANNERS:
        return value
    if value.startswith("learned:"):
        path = Path(value.split(":", 1)[1])
        if not (path.is_file() or path.with_suffix(".zip").is_file()):
            raise argparse.ArgumentTypeError(f"no saved model at {str(path)!r} in {value!r}")
        return value
    raise argparse.ArgumentTypeError(
        f"unknown planner {value!r}; choose from {', '.join(PLANNERS + EXTRA_PLANNERS)} or "
        "learned:PATH"
    )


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
        from tactile_envs.results import import_ray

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
    p.add_argument("--trials", type=int, default=10, help="trials per mug and task")
    p.add_argument(
        "--mugs",
        nargs="+",
        default=["novel"],
        help="the mugs of the trials: 'novel' (the thesis's three), 'training', a mug name or "
        "path, or a split of the mug families ('suite:test': its first --mug-count mugs); "
        "several are combined in order (a mug named twice is evaluated once)",
    )
    p.add_argument(
        "--mug-count",
        type=int,
        default=20,
        help="mugs taken from a mug-family split named by --mugs (its first ids)",
    )
    p.add_argument(
        "--perception",
        choices=("truth", "tactile"),
        default="truth",
        help="truth: the planner is told the mug's dims and handle direction (the thesis); "
        "tactile: they are estimated from touches before the grasp",
    )
    p.add_argument(
        "--touch-budgets",
        nargs="+",
        type=int,
        default=[20],
        help="with --perception tactile: the touch budgets to evaluate (each trial at each)",
    )
    add_backend_flags(p, "trial", max(1, os.cpu_count() or 1))
    p.add_argument("--seed", type=int, default=0, help="seed of the trials' yaws and the planners")
    p.add_argument(
        "--dataset",
        type=Path,
        default=assets_dir() / "grasps" / "dataset.npz",
        help="grasp training set (scripts/collect_grasps.py)",
    )
    p.add_argument(
        "--codebook",
        type=Path,
        default=assets_dir() / "grasps" / "codebook.npz",
        help="the SOM codebook (scripts/collect_grasps.py)",
    )
    p.add_argument(
        "--planners",
        nargs="*",
        default=list(PLANNERS),
        type=_planner_name,
        help=f"any of {', '.join(PLANNERS + EXTRA_PLANNERS)}, learned:PATH (a TaskGrasp-v0 model)",
    )
    p.add_argument(
        "--disturbance-scale",
        type=float,
        default=2.0,
        help="disturbance forces of the hold test, in mug weights",
    )
    p.add_argument(
        "--friction-range",
        type=float,
        nargs=2,
        default=(0.5, 1.0),
        metavar=("LOW", "HIGH"),
        help="hand-mug sliding friction drawn per trial (1.0 1.0: the demonstrations' friction)",
    )
    p.add_argument(
        "--mass-range",
        type=float,
        nargs=2,
        default=(0.8, 1.25),
        metavar=("LOW", "HIGH"),
        help="mug mass drawn per trial, as a multiple of the nominal ceramic mug's",
    )
    p.add_argument(
        "--arm",
        choices=("floating", "wam"),
        default="wam",
        help="what carries the hand: the floating wrist or the WAM arm",
    )
    p.add_argument(
        "--handle-azimuths",
        default="auto",
        metavar="LO,HI|any|auto",
        help="handle azimuths (deg either side of straight ahead) the mug is presented at: "
        "'auto' = 30,120 with the WAM (its reach) and any with the floating wrist",
    )
    p.add_argument(
        "--no-adapt-grasps",
        action="store_true",
        help="execute the retrieved grasps as demonstrated (the thesis) instead of fitted to the "
        "mug's approach direction and dims",
    )
    p.add_argument("--curve-trials", type=int, default=0, help="0: no learning curve")
    p.add_argument("--figure", type=Path, default=None, help="PNG of the SOM's novel-mug grasps")
    p.add_argument(
        "--budget-figure",
        type=Path,
        default=None,
        help="PNG of success vs touch budget (with --perception tactile)",
    )
    p.add_argument(
        "--outcome-figure",
        type=Path,
        default=None,
        help="PNG of one success and one failure per task of the first planner",
    )
    p.add_argument(
        "--out", type=Path, default=None, help="folder of results.jsonl and summary.txt/.json"
    )
    p.add_argument(
        "--resume", action="store_true", help="run only the trials missing from OUT/results.jsonl"
    )
    return p


def trial_mugs(spec: str | Sequence[str], count: int | None = None) -> tuple[Any, ...]:
    """The mugs evaluated for ``--mugs`` (as TaskGrasp-v0's ``mugs`` would sample them); of a
    mug-family split (``suite:test``) its first ``count`` ids, as ``suite:<id>`` names. Several
    specs: their mugs in order, each mug once."""
    if not isinstance(spec, str | os.PathLike):
        specs = list(spec)
        if not specs:
            raise ValueError("--mugs needs at least one mug, mug set or split")
        mugs: dict[str, Any] = {}
        for m in (m for s in specs for m in trial_mugs(s, count)):
            mugs.setdefault(mug_label(m), m)  # 'suite:7' of a split and of its own spec alike
        return tuple(mugs.values())
    env = TaskGraspEnv(action_type="raw", mugs=spec)
    try:
        pool = env.mug_pool
    finally:
        env.close()
    if isinstance(pool, str):
        raise ValueError(f"--mugs {spec!r} draws a new mug every episode; name a fixed set")
    if isinstance(pool, range):
        if count is None or not 1 <= count <= len(pool):
            raise ValueError(f"--mug-count must be in [1, {len(pool)}] for {spec!r}, got {count}")
        return tuple(f"suite:{i}" for i in pool[:count])
    return tuple(pool)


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
    env_kwargs: dict[str, Any] = {
        "mugs": mugs_arg,
        "disturbance_scale": a.disturbance_scale,
        "friction_range": tuple(a.friction_range),
        "mass_range": tuple(a.mass_range),
        "arm": a.arm,
        "handle_azimuth_range": _azimuth_arg(a.handle_azimuths),
    }
    TaskGraspEnv(action_type="raw", **env_kwargs)  # bad settings fail here, before any trial
    azimuths = presentation_range(a.arm, env_kwargs["handle_azimuth_range"])
    dataset = load_grasp_dataset(a.dataset)
    codebook = GraspCodebook.load(a.codebook)
    planners = fit_planners(dataset, codebook, a.seed, a.planners, not a.no_adapt_grasps)
    budgets = tuple(a.touch_budgets) if a.perception == "tactile" else (None,)
    trials = make_trials(mugs, TASK_NAMES, a.trials, a.seed, budgets, azimuths)
    results_file = None
    if a.out is not None:
        from tactile_envs.results import ResultsFile

        config = {
            "seed": a.seed,
            "mugs": a.mugs[0] if len(a.mugs) == 1 else list(a.mugs),
            "mug_count": a.mug_count,
            "perception": a.perception,
            "friction_range": list(a.friction_range),
            "mass_range": list(a.mass_range),
            "arm": a.arm,
            "handle_azimuths": None if azimuths is None else list(azimuths),
            "adapt_grasps": not a.no_adapt_grasps,
            "disturbance_scale": a.disturbance_scale,
            "dataset": str(a.dataset),
            "codebook": str(a.codebook),
        }
        results_file = ResultsFile(
            a.out / "results.jsonl",
            kind=RESULTS_KIND,
            key_fields=TRIAL_KEY_FIELDS,
            config=config,
            resume=a.resume,
        )
    from tactile_envs.results import handle_sigterm

    t0 = time.perf_counter()
    interrupted = False
    with handle_sigterm():
        try:
            results = evaluate(
                planners,
                trials,
                a.workers,
                env_kwargs,
                results_file,
                backend=a.backend,
                address=a.address,
            )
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
        from tactile_envs.io import atomic_write_json, atomic_write_text

        atomic_write_text(a.out / "summary.txt", table + "\n")
        atomic_write_json(a.out / "summary.json", _summary_json(trials, results))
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
    for name, res in results.items():
        done = [r for r in res if r is not None]
        if done and "attempts" in done[0]:
            att = np.array([r["attempts"] for r in done])
            print(f"{name}: {att.sum()} grasps executed, {att.mean():.1f} per trial")
    if a.curve_trials:
        # the evaluated mugs (the thesis's novel ones by default), as the trials present them
        curve_mugs = mugs
        curve = learning_curve(
            codebook,
            a.curve_trials,
            a.seed,
            a.workers,
            env_kwargs,
            mugs=curve_mugs,
            azimuth_range=azimuths,
            adapt_grasps=not a.no_adapt_grasps,
            backend=a.backend,
            address=a.address,
        )
        for key, succ in curve.items():
            half = len(succ) // 2
            k1, k2 = int(succ[:half].sum()), int(succ[half:].sum())
            running = np.cumsum(succ) / np.arange(1, len(succ) + 1)
            print(
                f"learning curve {key:8s}: first half {k1}/{half}, second half "
                f"{k2}/{len(succ) - half}, running rate {np.round(running, 2).tolist()}"
            )
    if a.budget_figure is not None:
        budget_figure(trials, results, a.budget_figure)
        print(f"success vs touch budget -> {a.budget_figure}")
    if a.outcome_figure is not None:
        for line in outcome_figure(trials, results, planners, env_kwargs, a.outcome_figure):
            print("outcome figure:", line)
        print(f"outcomes -> {a.outcome_figure}")
    if a.figure is not None:
        for line in grasp_figure(codebook, a.figure, a.seed, env_kwargs, not a.no_adapt_grasps):
            print("figure:", line)
        print(f"figure -> {a.figure}")
    if any(missing.values()):
        per = ", ".join(f"{n}: {m}" for n, m in missing.items() if m)
        print(f"{sum(missing.values())} trials failed ({per}); their errors are listed above")
        if results_file is not None:
            print(f"(and in {results_file.path}); rerun with --resume to retry them")
        return 1
    return 0


def _summary_json(
    trials: list[dict[str, Any]], results: dict[str, list[dict[str, Any] | None]]
) -> dict[str, Any]:
    """Success counts with Wilson intervals per planner and perception (overall and per mug x
    task)."""
    out: dict[str, Any] = {}
    budgets = sorted({t.get("touch_budget") for t in trials}, key=lambda b: -1 if b is None else b)
    for name, res in results.items():
        per: dict[str, Any] = {}
        for budget in budgets:
            pairs = [(t, r) for t, r in zip(trials, res) if t.get("touch_budget") == budget]
            cells: dict[str, Any] = {}
            for mug, task in sorted({(str(t["mug"]), t["task"]) for t, _ in pairs}):
                succ = [
                    r["success"]
                    for t, r in pairs
                    if r is not None and (str(t["mug"]), t["task"]) == (mug, task)
                ]
                k, n = int(np.sum(succ)), len(succ)
                cells[f"{mug}|{task}"] = {
                    "successes": k,
                    "trials": n,
                    "wilson95": wilson_interval(k, n),
                }
            succ = [r["success"] for _, r in pairs if r is not None]
            k, n = int(np.sum(succ)), len(succ)
            per[budget_label(budget)] = {
                "successes": k,
                "trials": n,
                "not_run_or_failed": sum(r is None for _, r in pairs),
                "wilson95": wilson_interval(k, n),
                "cells": cells,
            }
        out[name] = per if len(per) > 1 else next(iter(per.values()))
    return out


if __name__ == "__main__":
    # The installed module's main: worker processes and Ray tasks then import the same functions
    # (and the env each worker holds lives in one module).
    from tactile_scripts import evaluate_grasp as _installed

    raise SystemExit(_installed.main())
