"""Evaluate task-oriented grasp planners on the novel mugs in MuJoCo (thesis Section 4.7.4).

Planners (all fitted on the same grasp training set, all asked the same queries):

* ``som``: the multi-step SOM codebook (Sections 4.5-4.6; the shipped ``assets/grasps/codebook.npz``
  or one fitted here), queried with the task, the mug dims and the approach direction the task
  rules ask for given the observed handle direction
  (:func:`tactile_envs.grasp_records.preferred_approach`);
* ``kmeans``: a flat k-means codebook with as many clusters as the SOM has leaves;
* ``nearest``: the nearest training grasp (no clustering);
* ``random``: a uniformly random representative grasp of the SOM codebook of the right task;
* ``learned:PATH``: a stable-baselines3 model trained on ``TaskGrasp-v0`` by ``scripts/train.py``
  (:class:`policies.learned.LearnedGraspPlanner`): it sees the env's observation of the trial and
  picks one grasp of the codebook it was trained with;
* ``oracle`` (not run by default): the codebook in hindsight, the upper bound of any planner that
  picks one grasp of the SOM codebook (:class:`policies.grasping.CodebookOracle`). Every codebook
  grasp of the trial's task is executed on the trial (nearest approach directions first, stopping
  at the first success); the trial counts as a success if any grasp succeeds. Its ``attempts``
  column says how many grasps that took.

Every planner is a :class:`policies.grasping.GraspPlanner`: ``plan_trial(trial)`` gives the grasp
record to execute (the codebooks through :class:`policies.grasping.CodebookPlanner`).

Every planner is run on the same trials (same mugs, tasks, yaws) in ``TaskGrasp-v0`` with raw
actions (the chosen grasp's 14 kinematic numbers), so the physics and the scoring are identical.
Success rates get 95% Wilson score intervals. The learning curve (Section 4.6.2) runs a sequence of
novel trials twice, with codebook updates (a failed grasp is replaced by a scripted demonstration,
the thesis's "human assistance") and frozen. A PNG shows the SOM's grasps on the three novel mugs
(Figs. 4.19-4.21).

    python scripts/evaluate_grasp.py --trials 10 --workers 2 --curve-trials 24 \\
        --figure docs/grasps_novel.png
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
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
from tactile_envs.objects import NOVEL_MUGS, make_object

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
    mugs: Sequence[str], tasks: Sequence[str], per_cell: int, seed: int
) -> list[dict[str, Any]]:
    """The evaluation trials: every mug x task ``per_cell`` times with a seeded random yaw."""
    rng = np.random.default_rng(seed)
    return [
        {"mug": m, "task": t, "yaw": float(rng.uniform(-math.pi, math.pi))}
        for m in mugs
        for t in tasks
        for _ in range(per_cell)
    ]


def fit_planners(
    dataset: Any, codebook: GraspCodebook, seed: int, names: Sequence[str] = PLANNERS
) -> dict[str, GraspPlanner]:
    """The planners of the module docstring, fitted on ``dataset`` (SOM: ``codebook``)."""
    out: dict[str, GraspPlanner] = {}
    for name in names:
        if name == "som":
            out[name] = CodebookPlanner(codebook, name)
        elif name == "kmeans":
            km = KMeansCodebook(codebook.n_leaves, random_state=seed, n_init=4).fit(dataset)
            out[name] = CodebookPlanner(km, name)
        elif name == "nearest":
            out[name] = CodebookPlanner(NearestNeighbourGrasp().fit(dataset), name)
        elif name == "random":
            out[name] = CodebookPlanner(RandomCodebookGrasp(random_state=seed).fit(codebook), name)
        elif name == "oracle":
            out[name] = CodebookOracle(codebook)
        elif name.startswith("learned:"):
            from policies.learned import LearnedGraspPlanner

            out[name] = LearnedGraspPlanner.load(name.split(":", 1)[1])
        else:
            raise ValueError(
                f"unknown planner {name!r}; choose from {PLANNERS + EXTRA_PLANNERS} or learned:PATH"
            )
    return out


_ENV: TaskGraspEnv | None = None


def _init_worker(env_kwargs: dict[str, Any]) -> None:
    global _ENV
    _ENV = TaskGraspEnv(action_type="raw", **env_kwargs)


_KINEMATICS = field_columns(KINEMATICS_FIELDS)


def _run_trial(job: tuple[dict[str, Any], np.ndarray]) -> dict[str, Any]:
    trial, record = job
    assert _ENV is not None
    _ENV.reset(seed=0, options=trial)
    _, reward, _, _, info = _ENV.step(np.asarray(record[_KINEMATICS], dtype=np.float32))
    return {
        "success": bool(info["is_success"]),
        "reward": float(reward),
        "lifted": bool(info["lifted"]),
        "task_ok": bool(info["task_ok"]),
        "executed_record": info["executed_record"],
    }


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
    oracle: CodebookOracle,
    trials: list[dict[str, Any]],
    workers: int,
    env_kwargs: dict[str, Any],
) -> list[dict[str, Any]]:
    """:class:`CodebookOracle` on each trial (the best grasp's result and the attempts used)."""
    jobs = [(tr, oracle.ranked_records(tr)) for tr in trials]
    return _map_in_workers(_run_oracle_trial, jobs, workers, env_kwargs)


def run_trials(
    jobs: list[tuple[dict[str, Any], np.ndarray]], workers: int, env_kwargs: dict[str, Any]
) -> list[dict[str, Any]]:
    """Execute (trial, record) jobs in ``TaskGrasp-v0`` (raw actions), in order."""
    return _map_in_workers(_run_trial, jobs, workers, env_kwargs)


def _map_in_workers(
    fn: Any, jobs: list[Any], workers: int, env_kwargs: dict[str, Any]
) -> list[dict[str, Any]]:
    """``fn`` over ``jobs`` in order, in this process or a pool of env-holding workers."""
    if workers <= 1:
        _init_worker(env_kwargs)
        return [fn(j) for j in jobs]
    with mp.get_context("spawn").Pool(workers, _init_worker, (env_kwargs,)) as pool:
        return pool.map(fn, jobs, chunksize=1)


def evaluate(
    planners: dict[str, GraspPlanner],
    trials: list[dict[str, Any]],
    workers: int = 1,
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, list[dict[str, Any]]]:
    """Run every planner on the same trials; results per planner, in trial order."""
    env_kwargs = dict(env_kwargs or {})
    bad = {n: type(p).__name__ for n, p in planners.items() if not isinstance(p, GraspPlanner)}
    if bad:
        raise TypeError(f"planners must be GraspPlanner instances (CodebookPlanner(...)): {bad}")
    jobs, owner = [], []
    for name, planner in planners.items():
        if isinstance(planner, CodebookOracle):
            continue
        for tr in trials:
            jobs.append((tr, np.asarray(planner.plan_trial(tr), dtype=float)))
            owner.append(name)
    res = run_trials(jobs, workers, env_kwargs)
    out: dict[str, list[dict[str, Any]]] = {n: [] for n in planners}
    for n, r in zip(owner, res):
        out[n].append(r)
    for name, planner in planners.items():
        if isinstance(planner, CodebookOracle):
            out[name] = run_oracle(planner, trials, workers, env_kwargs)
    return out


def summary_table(trials: list[dict[str, Any]], results: dict[str, list[dict[str, Any]]]) -> str:
    """Success rate [95% Wilson CI] per mug x task and overall, one column per planner."""
    cells = sorted({(t["mug"], t["task"]) for t in trials}, key=lambda c: (c[0], c[1]))
    names = list(results)
    width = {n: max(26, len(n) + 2) for n in names}
    head = f"{'mug':16s} {'task':15s}" + "".join(f"{n:>{width[n]}s}" for n in names)
    lines = [head, "-" * len(head)]

    def fmt(succ: list[bool]) -> str:
        k, n = int(np.sum(succ)), len(succ)
        lo, hi = wilson_interval(k, n)
        return f"{k:3d}/{n:<3d} {k / n:4.2f} [{lo:.2f},{hi:.2f}]"

    for mug, task in cells:
        idx = [i for i, t in enumerate(trials) if t["mug"] == mug and t["task"] == task]
        row = f"{mug:16s} {task:15s}"
        row += "".join(
            f"{fmt([results[n][i]['success'] for i in idx]):>{width[n]}s}" for n in names
        )
        lines.append(row)
    lines.append("-" * len(head))
    row = f"{'all':16s} {'both':15s}"
    row += "".join(f"{fmt([r['success'] for r in results[n]]):>{width[n]}s}" for n in names)
    lines.append(row)
    return "\n".join(lines)


def learning_curve(
    codebook: GraspCodebook,
    n_trials: int,
    seed: int,
    workers: int,
    env_kwargs: dict[str, Any],
) -> dict[str, np.ndarray]:
    """Success of the SOM planner over a sequence of novel trials, updated vs frozen (4.6.2).

    Frozen: the codebook as given. With updates (:meth:`MultiStepSOM.from_codebook`), after every
    trial ``MultiStepSOM.update`` adds the executed record (success) or the scripted
    demonstrator's record on the same mug in the same orientation (failure; the demonstrator is
    given the query's task, dims and approach, Eq. 4.13), refitting that task's branch.
    """
    trials = make_trials(NOVEL_MUGS, TASK_NAMES, 1, seed)
    rng = np.random.default_rng(seed + 1)
    seq = [trials[i] for i in rng.integers(len(trials), size=n_trials)]
    for k, tr in enumerate(seq):  # fresh yaw per step
        seq[k] = {**tr, "yaw": float(rng.uniform(-math.pi, math.pi))}
    frozen = CodebookPlanner(codebook, "som")
    jobs = [(tr, frozen.plan_trial(tr)) for tr in seq]
    frozen_res = run_trials(jobs, workers, env_kwargs)
    updated = MultiStepSOM.from_codebook(codebook)
    live = CodebookPlanner(updated, "som_updated")  # selects from the current codebook_
    demo = ScriptedDemonstrator(seed=seed, max_attempts=30)
    _init_worker(env_kwargs)
    upd_succ = []
    for tr in seq:
        rec = live.plan_trial(tr)
        r = _run_trial((tr, rec))
        upd_succ.append(r["success"])
        obj = make_object(tr["mug"])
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


def grasp_figure(codebook: GraspCodebook, path: Path, seed: int, env_kwargs: dict) -> list[str]:
    """Render the SOM's grasp of every novel mug x task (Figs. 4.19-4.21) to a PNG grid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco

    from tactile_envs.sim.grasp import execute_grasp
    from tactile_envs.sim.grasp_scene import build_grasp_scene

    som = CodebookPlanner(codebook, "som")
    cfg = TaskGraspEnv(action_type="raw", **env_kwargs).grasp_config
    fig, axes = plt.subplots(len(NOVEL_MUGS), 2, figsize=(9, 3.4 * len(NOVEL_MUGS)))
    notes = []
    rng = np.random.default_rng(seed)
    for i, mug in enumerate(NOVEL_MUGS):
        scene = build_grasp_scene(make_object(mug))
        for j, task in enumerate(("delivery", "transportation")):
            yaw = float(rng.uniform(-math.pi, math.pi))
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
    fig.savefig(path, dpi=90)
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
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--trials", type=int, default=10, help="trials per novel mug and task")
    p.add_argument("--workers", type=int, default=max(1, os.cpu_count() or 1))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--dataset", type=Path, default=assets_dir() / "grasps" / "dataset.npz")
    p.add_argument("--codebook", type=Path, default=assets_dir() / "grasps" / "codebook.npz")
    p.add_argument(
        "--planners",
        nargs="*",
        default=list(PLANNERS),
        type=_planner_name,
        help=f"any of {', '.join(PLANNERS + EXTRA_PLANNERS)}, learned:PATH (a TaskGrasp-v0 "
        "model); default: " + " ".join(PLANNERS),
    )
    p.add_argument("--disturbance-scale", type=float, default=2.0)
    p.add_argument("--curve-trials", type=int, default=0, help="0: no learning curve")
    p.add_argument("--figure", type=Path, default=None, help="PNG of the SOM's novel-mug grasps")
    a = p.parse_args(argv)
    if a.trials < 1 or a.workers < 1 or a.curve_trials < 0:
        p.error("--trials and --workers must be >= 1, --curve-trials >= 0")
    dataset = load_grasp_dataset(a.dataset)
    codebook = GraspCodebook.load(a.codebook)
    env_kwargs = {"mugs": "novel", "disturbance_scale": a.disturbance_scale}
    planners = fit_planners(dataset, codebook, a.seed, a.planners)
    trials = make_trials(NOVEL_MUGS, TASK_NAMES, a.trials, a.seed)
    t0 = time.perf_counter()
    results = evaluate(planners, trials, a.workers, env_kwargs)
    print(
        f"{len(trials)} trials x {len(planners)} planners in {time.perf_counter() - t0:.0f} s "
        f"(codebook: {codebook.n_leaves} grasps; disturbance {a.disturbance_scale} x weight)"
    )
    print(summary_table(trials, results))
    for name, res in results.items():
        if res and "attempts" in res[0]:
            att = np.array([r["attempts"] for r in res])
            print(f"{name}: {att.sum()} grasps executed, {att.mean():.1f} per trial")
    if a.curve_trials:
        curve = learning_curve(codebook, a.curve_trials, a.seed, a.workers, env_kwargs)
        for key, succ in curve.items():
            half = len(succ) // 2
            k1, k2 = int(succ[:half].sum()), int(succ[half:].sum())
            running = np.cumsum(succ) / np.arange(1, len(succ) + 1)
            print(
                f"learning curve {key:8s}: first half {k1}/{half}, second half "
                f"{k2}/{len(succ) - half}, running rate {np.round(running, 2).tolist()}"
            )
    if a.figure is not None:
        for line in grasp_figure(codebook, a.figure, a.seed, env_kwargs):
            print("figure:", line)
        print(f"figure -> {a.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
