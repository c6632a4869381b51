"""Grasp outcomes for learning to choose: codebook grasps executed on train-family mugs.

:func:`collect_outcomes` draws grasping situations on mugs the planners are not evaluated on (the
mug families' ``suite:train`` split by default), the same way an evaluation draws them
(:func:`~policies.grasping.evaluation.trials.make_trials`: a random yaw within the arm's handle
presentation range, a seed that fixes the episode's friction and mass), and in each executes
``grasps_per_trial`` of the task's codebook grasps drawn at random (each fitted to the mug as
perceived, true perception here) in ``TaskGrasp-v0``'s physics. Every outcome is appended at once
to a :class:`tactile_envs.results.ResultsFile` keyed by (trial, leaf), so a killed collection
resumes where it stopped. :func:`outcome_table` turns the file into the arrays a
:class:`policies.grasping.SuccessPredictor` is fitted on: per outcome the executed record, what
was perceived of the mug, the task, success and reward.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from tactile_envs.grasp_records import TASK_NAMES, check_task

from ..planner import fit_to_trial, trial_perception
from .engine import _map_in_workers, _run_trial

if TYPE_CHECKING:
    from policies.som import GraspCodebook

__all__ = [
    "OUTCOMES_KIND",
    "OUTCOME_KEY_FIELDS",
    "collect_outcomes",
    "outcome_jobs",
    "outcome_table",
    "outcomes_path",
    "read_outcome_records",
    "task_leaves",
]

#: The ``kind`` of a grasp-outcome results file.
OUTCOMES_KIND = "tactile_envs.grasp_outcomes"
#: The fields that identify one executed grasp in it.
OUTCOME_KEY_FIELDS = ("trial", "mug", "task", "yaw", "leaf")


def task_leaves(codebook: GraspCodebook, task: str) -> np.ndarray:
    """Leaf indices of the codebook's grasps of ``task``, ascending."""
    every = 10**6
    cands = codebook.select(check_task(task), (0.08, 0.08, 0.1), None, n_candidates=every)
    return np.sort([c.leaf_index for c in cands])


def outcome_jobs(
    codebook: GraspCodebook, trials: Sequence[dict[str, Any]], grasps_per_trial: int
) -> list[tuple[tuple[int, int, dict[str, Any]], np.ndarray]]:
    """``((trial index, leaf, trial), fitted record)`` jobs: per trial ``grasps_per_trial``
    distinct grasps of its task, drawn with the trial's own seed (all of them if there are fewer),
    so that the jobs of a trial do not depend on the others."""
    jobs = []
    leaves = {t: task_leaves(codebook, t) for t in TASK_NAMES}
    for i, tr in enumerate(trials):
        pool = leaves[tr["task"]]
        rng = np.random.default_rng([int(tr["seed"]), 7])
        n = min(int(grasps_per_trial), len(pool))
        for leaf in np.sort(rng.choice(pool, n, replace=False)):
            rec = fit_to_trial(codebook.leaf_records[leaf], tr)
            jobs.append(((i, int(leaf), tr), rec))
    return jobs


def _run_outcome(job: tuple[tuple[int, int, dict[str, Any]], np.ndarray]) -> dict[str, Any]:
    (_, _, trial), record = job
    return _run_trial((trial, record))


def collect_outcomes(
    codebook: GraspCodebook,
    trials: Sequence[dict[str, Any]],
    grasps_per_trial: int,
    results_file: Any,
    workers: int = 1,
    env_kwargs: dict[str, Any] | None = None,
    *,
    backend: str = "local",
    address: str | None = None,
) -> int:
    """Execute :func:`outcome_jobs` not yet in ``results_file`` (appending each as it ends);
    returns the number of jobs that failed to run (recorded with their error)."""
    done = results_file.finished_keys()
    jobs = [
        j
        for j in outcome_jobs(codebook, trials, grasps_per_trial)
        if results_file.key(_record(j)) not in done
    ]
    failed = 0

    def on_outcome(o: Any) -> None:
        nonlocal failed
        rec = {**_record(o.job), "seconds": round(o.seconds, 3)}
        if o.ok:
            rec.update(status="ok", result=o.value)
        else:
            failed += 1
            rec.update(status="error", error=o.error)
        results_file.append(rec)

    _map_in_workers(
        _run_outcome, jobs, workers, dict(env_kwargs or {}), on_outcome,
        backend=backend, address=address,
    )  # fmt: skip
    return failed


def _record(job: tuple[tuple[int, int, dict[str, Any]], np.ndarray]) -> dict[str, Any]:
    (i, leaf, tr), _ = job
    dims, handle = trial_perception(tr)
    return {
        "trial": i, "leaf": leaf, **tr,
        "object_dims": dims.tolist(), "handle_direction": handle.tolist(),
    }  # fmt: skip


def outcome_table(records: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
    """The successful runs of a grasp-outcome file as arrays: ``record`` (n, 25, the executed
    record), ``object_dims`` (n, 3) and ``handle_direction`` (n, 3) as perceived, ``task``
    (n, task index of :data:`TASK_NAMES`), ``success`` (n, bool), ``reward`` (n), ``friction``
    (n, for reporting only), ``group`` (n, the mug's name: for grouped cross-validation)."""
    rows = [r for r in records if r.get("status") == "ok"]
    if not rows:
        raise ValueError("no finished grasp outcomes to learn from")
    return {
        "record": np.array([r["result"]["executed_record"] for r in rows], dtype=float),
        "object_dims": np.array([r["object_dims"] for r in rows], dtype=float),
        "handle_direction": np.array([r["handle_direction"] for r in rows], dtype=float),
        "task": np.array([TASK_NAMES.index(r["task"]) for r in rows], dtype=np.int64),
        "success": np.array([bool(r["result"]["success"]) for r in rows]),
        "reward": np.array([float(r["result"]["reward"]) for r in rows]),
        "friction": np.array([float(r["result"].get("friction", np.nan)) for r in rows]),
        "group": np.array([str(r["mug"]) for r in rows]),
    }


def outcomes_path(folder: str | os.PathLike[str]) -> str:
    """The results file of a collection folder."""
    return os.path.join(os.fspath(folder), "outcomes.jsonl")


def read_outcome_records(
    folder: str | os.PathLike[str],
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``(config, records)`` of another collection's ``outcomes.jsonl``, read only (a torn last
    line, from a kill in the middle of a write, is left out); raises naming the file if it is
    not one."""
    path = outcomes_path(folder)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no grasp outcomes at {path!r}")
    lines = open(path, "rb").read().split(b"\n")
    lines.pop()  # b"" after the last newline, or a torn line
    try:
        header = json.loads(lines[0]) if lines else None
    except json.JSONDecodeError:
        header = None
    if not isinstance(header, dict) or header.get("kind") != OUTCOMES_KIND:
        raise ValueError(f"{path!r} is not a grasp-outcome file ({OUTCOMES_KIND})")
    try:
        return dict(header.get("config") or {}), [json.loads(x) for x in lines[1:] if x.strip()]
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path!r}: a malformed record ({exc})") from None
