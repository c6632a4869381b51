"""The learning curve of the SOM planner (thesis Section 4.6.2): a sequence of novel trials run
with codebook updates (a failed grasp replaced by a scripted demonstration, the thesis's "human
assistance") and frozen."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from policies.grasping import CodebookPlanner, ScriptedDemonstrator, handle_direction
from policies.som import GraspCodebook, MultiStepSOM, novel_grasp_record
from tactile_envs.grasp_records import TASK_NAMES, preferred_approach
from tactile_envs.objects import NOVEL_MUGS, grasp_mug
from tactile_envs.sim.mug_presentation import mug_yaw

from . import engine
from .trials import make_trials

__all__ = ["curve_lines", "learning_curve"]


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

    Frozen: the codebook as given, its trials run in ``workers`` (:func:`engine.run_trials`;
    ``backend``, ``address``). With updates (:meth:`MultiStepSOM.from_codebook`), in this
    process, after every trial ``MultiStepSOM.update`` adds the executed record (success) or the
    scripted demonstrator's record on the same mug in the same orientation (failure; the
    demonstrator is given the query's task, dims and approach, Eq. 4.13), refitting that task's
    branch.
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
    frozen_res = engine.run_trials(jobs, workers, env_kwargs, backend=backend, address=address)
    updated = MultiStepSOM.from_codebook(codebook)
    live = CodebookPlanner(
        updated, "som_updated", adapt_grasps
    )  # selects from the current codebook_
    demo = ScriptedDemonstrator(seed=seed, max_attempts=30)
    engine._init_worker(env_kwargs)
    upd_succ = []
    for tr in seq:
        rec = live.plan_trial(tr)
        r = engine._run_trial((tr, rec))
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


def curve_lines(curve: dict[str, np.ndarray]) -> list[str]:
    """Per arm of :func:`learning_curve` (frozen, updated): the successes in the first and
    second half of the sequence and the running success rate."""
    lines = []
    for key, succ in curve.items():
        half = len(succ) // 2
        k1, k2 = int(succ[:half].sum()), int(succ[half:].sum())
        running = np.cumsum(succ) / np.arange(1, len(succ) + 1)
        lines.append(
            f"learning curve {key:8s}: first half {k1}/{half}, second half "
            f"{k2}/{len(succ) - half}, running rate {np.round(running, 2).tolist()}"
        )
    return lines
