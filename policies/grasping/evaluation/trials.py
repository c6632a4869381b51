"""The evaluation trials: which mugs, how each trial is drawn, keyed and shown to a planner, and
the Wilson score interval of a success rate."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.objects import grasp_mug
from tactile_envs.objects.grasp_mugs import mug_label
from tactile_envs.sim.mug_presentation import mug_yaw

__all__ = [
    "RESULTS_KIND",
    "TRIAL_KEY_FIELDS",
    "env_options",
    "make_trials",
    "perceived_trial",
    "trial_key",
    "trial_mugs",
    "wilson_interval",
]

#: The fields that identify a planner's trial in a results file
#: (:class:`tactile_envs.results.ResultsFile`'s ``key_fields``).
TRIAL_KEY_FIELDS = ("planner", "trial", "mug", "task", "yaw", "touch_budget")
#: The ``kind`` of a grasp-evaluation results file.
RESULTS_KIND = "tactile_envs.evaluate_grasp"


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


def trial_mugs(spec: str | Sequence[str], count: int | None = None) -> tuple[Any, ...]:
    """The mugs evaluated for a mug spec (as TaskGrasp-v0's ``mugs`` would sample them); of a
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


def env_options(trial: dict[str, Any]) -> dict[str, Any]:
    """The ``TaskGrasp-v0`` reset options of a trial (mug, task, yaw)."""
    return {k: trial[k] for k in ("mug", "task", "yaw")}


def perceived_trial(trial: dict[str, Any], obs: dict[str, np.ndarray]) -> dict[str, Any]:
    """The trial as a planner sees it: plus the observed ``object_dims`` and ``handle_direction``
    (the truth, or the tactile estimate; :class:`policies.grasping.GraspPlanner`)."""
    return {
        **trial,
        "object_dims": np.asarray(obs["object_dims"], dtype=float),
        "handle_direction": np.asarray(obs["handle_direction"], dtype=float),
    }


def trial_key(name: str, i: int, tr: dict[str, Any]) -> tuple:
    """The results-file key (:data:`TRIAL_KEY_FIELDS`) of planner ``name``'s trial ``i``."""
    budget = tr.get("touch_budget")
    return (
        name,
        float(i),
        tr["mug"],
        tr["task"],
        float(tr["yaw"]),
        None if budget is None else float(budget),
    )
