"""Running planners on trials: env-holding workers (local processes or Ray tasks), the grasp
execution and scoring, the codebook oracle's runs, and results streamed to a results file."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from policies.grasping import CodebookOracle, GraspPlanner
from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.grasp_records import KINEMATICS_FIELDS, field_columns

from .trials import RESULTS_KIND, TRIAL_KEY_FIELDS, env_options, perceived_trial, trial_key

__all__ = [
    "INFO_FIELDS",
    "evaluate",
    "open_results",
    "read_results",
    "run_oracle",
    "run_trials",
]

# What each worker holds (set by _init_worker): the envs' settings, one env per touch budget and
# the planners asked in it.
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
    "centre_error_mm",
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


def _run_keyed_oracle_trial(job: tuple[tuple[str, int, dict[str, Any]], list]) -> dict[str, Any]:
    return _run_oracle_trial((job[0][2], job[1]))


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


def open_results(path: str | os.PathLike[str], config: dict[str, Any], resume: bool = False) -> Any:
    """The :class:`tactile_envs.results.ResultsFile` of an evaluation (a JSON line per planner
    and trial, keyed by :data:`TRIAL_KEY_FIELDS`), for :func:`evaluate`; ``resume``: continue the
    one at ``path`` (made with the same ``config``)."""
    from tactile_envs.results import ResultsFile

    return ResultsFile(
        path, kind=RESULTS_KIND, key_fields=TRIAL_KEY_FIELDS, config=config, resume=resume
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
    :class:`tactile_envs.results.ResultsFile` (:func:`open_results`) each trial is appended to it
    as it finishes, the trials it already holds are not run again, a failing trial is recorded
    with its error, and the results are read back from it (``None`` where a trial failed).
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
        return [(i, tr) for i, tr in enumerate(trials) if trial_key(name, i, tr) not in done]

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
    index = {trial_key(n, i, tr): (n, i) for n in planners for i, tr in enumerate(trials)}
    for rec in results_file.records:
        at = index.get(results_file.key(rec))
        if at is not None and rec.get("status") == "ok":
            out[at[0]][at[1]] = rec["result"]
    return out
