"""The planners an evaluation compares, fitted on one grasp training set."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from policies.grasping import CodebookOracle, CodebookPlanner, GraspPlanner, RehearsalPlanner
from policies.som import GraspCodebook, KMeansCodebook, NearestNeighbourGrasp, RandomCodebookGrasp

__all__ = ["EXTRA_PLANNERS", "PLANNERS", "fit_planners"]

#: The planners run by default.
PLANNERS = ("som", "kmeans", "nearest", "random")
#: Planners that are run only when named (costly).
EXTRA_PLANNERS = ("oracle", "rehearsal")


def fit_planners(
    dataset: Any,
    codebook: GraspCodebook,
    seed: int,
    names: Sequence[str] = PLANNERS,
    adapt_grasps: bool = True,
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, GraspPlanner]:
    """The planners named (:data:`PLANNERS`, :data:`EXTRA_PLANNERS` or ``learned:PATH``), fitted
    on ``dataset`` (SOM: ``codebook``); each fits its grasp to the trial's mug unless
    ``adapt_grasps`` is False. ``env_kwargs``: the ``TaskGrasp-v0`` settings the grasps will be
    executed under (the rehearsal planner rehearses under their worst case)."""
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
        elif name == "rehearsal":
            out[name] = RehearsalPlanner(codebook, env_kwargs=env_kwargs, adapt_grasps=fit)
        elif name.startswith("learned:"):
            from policies.learned import LearnedGraspPlanner

            path = name.split(":", 1)[1]
            out[name] = LearnedGraspPlanner.load(path, {"adapt_grasps": fit})
        else:
            raise ValueError(
                f"unknown planner {name!r}; choose from {PLANNERS + EXTRA_PLANNERS} or learned:PATH"
            )
    return out
