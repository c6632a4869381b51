"""The planners an evaluation compares, fitted on one grasp training set."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from policies.grasping import (
    CodebookOracle,
    CodebookPlanner,
    GraspPlanner,
    PredictorPlanner,
    RehearsalPlanner,
    SuccessPredictor,
)
from policies.som import GraspCodebook, KMeansCodebook, NearestNeighbourGrasp, RandomCodebookGrasp
from tactile_envs._paths import assets_dir

__all__ = ["EXTRA_PLANNERS", "PLANNERS", "PREDICTOR_FILE", "check_planner_name", "fit_planners"]

#: The planners run by default.
PLANNERS = ("som", "kmeans", "nearest", "random")
#: Planners that are run only when named (costly, or learned from grasp outcomes).
EXTRA_PLANNERS = ("oracle", "rehearsal", "predictor")
#: The grasp-success predictor's shipped training table (``predictor``; ``predictor:PATH`` names
#: another, written by ``scripts/collect_grasp_outcomes.py --fit PATH``).
PREDICTOR_FILE = assets_dir() / "grasps" / "success_outcomes.npz"


def check_planner_name(name: str) -> str:
    """``name`` if it names a planner :func:`fit_planners` can build (a saved model or predictor
    it names must exist), else a ``ValueError`` listing the allowed names."""
    if name.startswith("learned:"):
        path = Path(name.split(":", 1)[1])
        if not (path.is_file() or path.with_suffix(".zip").is_file()):
            raise ValueError(f"no saved model at {str(path)!r} in {name!r}")
    elif name == "predictor" or name.startswith("predictor:"):
        path = Path(name.split(":", 1)[1]) if ":" in name else PREDICTOR_FILE
        if not path.is_file():
            raise ValueError(
                f"no grasp success predictor at {str(path)!r} for {name!r} "
                "(scripts/collect_grasp_outcomes.py --fit PATH writes one)"
            )
    elif name not in PLANNERS + EXTRA_PLANNERS:
        raise ValueError(
            f"unknown planner {name!r}; choose from {', '.join(PLANNERS + EXTRA_PLANNERS)}, "
            "predictor:PATH or learned:PATH"
        )
    return name


def fit_planners(
    dataset: Any,
    codebook: GraspCodebook,
    seed: int,
    names: Sequence[str] = PLANNERS,
    adapt_grasps: bool = True,
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, GraspPlanner]:
    """The planners named (:data:`PLANNERS`, :data:`EXTRA_PLANNERS`, ``predictor:PATH`` or
    ``learned:PATH``), fitted on ``dataset`` (SOM: ``codebook``); each fits its grasp to the
    trial's mug unless ``adapt_grasps`` is False. ``env_kwargs``: the ``TaskGrasp-v0`` settings
    the grasps will be executed under (the rehearsal planner rehearses under their worst case)."""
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
        elif name == "predictor" or name.startswith("predictor:"):
            path = name.split(":", 1)[1] if ":" in name else PREDICTOR_FILE
            out[name] = PredictorPlanner(codebook, SuccessPredictor.load(path), fit)
        elif name.startswith("learned:"):
            from policies.learned import LearnedGraspPlanner

            path = name.split(":", 1)[1]
            out[name] = LearnedGraspPlanner.load(path, {"adapt_grasps": fit})
        else:
            check_planner_name(name)  # raises: names the allowed planners
    return out
