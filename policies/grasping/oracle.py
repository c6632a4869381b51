"""The codebook oracle: every grasp of a SOM codebook tried in hindsight (an upper bound).

For a trial, :class:`CodebookOracle` ranks all representative grasps of the trial's task: those of
the approach-direction neurons nearest the preferred approach first (widening one direction neuron
at a time, Fig. 4.4's step 2), each group by the distance of its psi^O part to the mug's dims (step
3). An evaluator executes them in that order until one succeeds; the trial is a success if any does,
so no planner that picks one grasp of this codebook can do better. Its first grasp is the SOM
planner's own choice, which is what :meth:`CodebookOracle.plan_trial` returns. With
``adapt_grasps=True`` (default) every grasp is fitted to the trial's mug, as the SOM planner's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .planner import GraspPlanner, Trial, fit_to_trial, trial_query

if TYPE_CHECKING:
    from policies.som import GraspCodebook

__all__ = ["CodebookOracle"]


class CodebookOracle(GraspPlanner):
    """Every codebook grasp of the task, in the order of :meth:`ranked_records` (hindsight)."""

    name = "oracle"

    def __init__(self, codebook: GraspCodebook, adapt_grasps: bool = True) -> None:
        self.codebook = codebook
        self.adapt_grasps = bool(adapt_grasps)

    def ranked_records(self, trial: Trial) -> list[np.ndarray]:
        """All leaves of the trial's task: nearest approach direction first, then by dims."""
        task, dims, approach = trial_query(trial)
        every = 10**6
        n_all = len(self.codebook.select(task, dims, None, n_candidates=every))
        seen: set[int] = set()
        out: list[np.ndarray] = []
        k = 0
        while len(out) < n_all:
            k += 1
            for cand in self.codebook.select(
                task, dims, approach=approach, n_candidates=every, n_directions=k
            ):
                if cand.leaf_index not in seen:
                    seen.add(cand.leaf_index)
                    out.append(np.asarray(cand.record, dtype=float))
        if self.adapt_grasps:
            out = [fit_to_trial(r, trial) for r in out]
        return out

    def plan_trial(self, trial: Trial) -> np.ndarray:
        """The first grasp of :meth:`ranked_records` (the SOM planner's own choice)."""
        return self.ranked_records(trial)[0]
