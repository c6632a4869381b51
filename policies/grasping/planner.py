"""The one interface of a task-oriented grasp planner, and codebook selection behind it.

A *trial* is one grasping situation of ``TaskGrasp-v0`` (thesis Section 4.7.4): a mug (a registry
name such as ``"mug_sushi"``), a task (``"transportation"`` or ``"delivery"``) and the mug's yaw
(rad), optionally with what the robot perceived of the mug: ``"object_dims"`` (L, W, H in metres)
and ``"handle_direction"`` (world, unit), the env's observation, which with tactile perception
is an estimate from touch. Without them a planner is told the truth (the thesis's assumption,
Section 4.7.4). A :class:`GraspPlanner` maps a trial to the 25-number grasp record psi (Eq. 4.5)
it would execute: ``plan_trial(trial) -> record``. Every planner of ``scripts/evaluate_grasp.py``
implements it: :class:`CodebookPlanner` (the multi-step SOM codebook and the k-means,
nearest-neighbour and random baselines), :class:`~policies.grasping.oracle.CodebookOracle` and
:class:`policies.learned.LearnedGraspPlanner`.

The codebook planners query the codebook as Section 4.6.1 does for a novel object (Fig. 4.4): with
the task psi^T, the object's dims psi^O and the approach direction psi^D the task rules ask for
given the observed handle direction (:func:`tactile_envs.grasp_records.preferred_approach`; "the
approaching directions are used to represent the orientations of the objects"). With
``adapt_grasps=True`` (the default) the retrieved grasp is then fitted to the queried mug
(:func:`fit_to_trial`: :func:`tactile_envs.grasp_adaptation.adapt_grasp_record`, turned to the
query's approach direction and moved for its dims); ``False`` returns it as demonstrated.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from tactile_envs.grasp_adaptation import adapt_grasp_record
from tactile_envs.grasp_records import preferred_approach
from tactile_envs.objects import grasp_mug

__all__ = [
    "CodebookPlanner",
    "GraspPlanner",
    "GraspSelector",
    "fit_to_trial",
    "handle_direction",
    "trial_perception",
    "trial_query",
]

#: A trial: ``{"mug": registry name, "task": task name, "yaw": rad}`` (``TaskGrasp-v0`` options),
#: optionally ``"object_dims"`` and ``"handle_direction"``: what was perceived.
Trial = Mapping[str, Any]


def handle_direction(mug: str, yaw: float) -> np.ndarray:
    """World handle direction of a mug at ``yaw`` (what ``TaskGrasp-v0`` observes)."""
    h = np.asarray(grasp_mug(mug).handle_direction, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * h[0] - s * h[1], s * h[0] + c * h[1], h[2]])


def trial_perception(trial: Trial) -> tuple[np.ndarray, np.ndarray]:
    """What the planner knows of the trial's mug: ``(dims, world handle direction)``, the
    trial's perceived ones when it has them, else the truth."""
    if "object_dims" in trial:
        dims = np.asarray(trial["object_dims"], dtype=float).reshape(3)
    else:
        dims = np.asarray(grasp_mug(trial["mug"]).dims, dtype=float)
    if "handle_direction" in trial:
        handle = np.asarray(trial["handle_direction"], dtype=float).reshape(3)
    else:
        handle = handle_direction(trial["mug"], trial["yaw"])
    return dims, handle


def trial_query(trial: Trial) -> tuple[str, np.ndarray, np.ndarray]:
    """The codebook query of a trial: ``(task, object dims, preferred approach direction)``.

    Dims and handle direction are the trial's perceived ones when it has them, else the truth.
    """
    dims, handle = trial_perception(trial)
    return trial["task"], dims, preferred_approach(trial["task"], handle)


def fit_to_trial(record: Any, trial: Trial) -> np.ndarray:
    """``record`` fitted to the trial's mug as perceived (its dims and handle direction), by
    the rule of the record's own task: :func:`tactile_envs.grasp_adaptation.adapt_grasp_record`."""
    return adapt_grasp_record(record, *trial_perception(trial))


class GraspPlanner(abc.ABC):
    """A task-oriented grasp planner: ``plan_trial(trial)`` -> the grasp record psi to execute."""

    #: Short name used in result tables.
    name: str = "planner"

    @abc.abstractmethod
    def plan_trial(self, trial: Trial) -> np.ndarray:
        """The 25-number grasp record (Eq. 4.5) chosen for ``trial`` (mug, task, yaw)."""

    def close(self) -> None:  # noqa: B027 (optional hook; most planners hold nothing)
        """Release what the planner holds (simulators, files); a no-op by default."""

    def reseed(self, key: int) -> None:  # noqa: B027 (optional hook; most planners are determined)
        """Make the planner's own random draws for the next trial a function of ``key`` (the
        trial's seed), so that a trial's grasp does not depend on which process plans it or in
        which order; a no-op for deterministic planners."""


class GraspSelector(Protocol):
    """Anything ranking grasps for a query as :meth:`policies.som.GraspCodebook.select` does."""

    def select(
        self, task: object, object_dims: object, approach: object = None, n_candidates: int = 5
    ) -> list[Any]: ...


class CodebookPlanner(GraspPlanner):
    """A grasp codebook or baseline (anything with ``select``) as a :class:`GraspPlanner`.

    ``plan_trial`` asks ``selector.select`` for the best candidate of the trial's query
    (:func:`trial_query`) and returns its representative grasp record. ``selector``: a
    :class:`policies.som.GraspCodebook`, a fitted :class:`policies.som.MultiStepSOM`,
    :class:`~policies.som.KMeansCodebook`, :class:`~policies.som.NearestNeighbourGrasp` or
    :class:`~policies.som.RandomCodebookGrasp`. ``adapt_grasps``: fit the grasp to the trial's
    mug (:func:`fit_to_trial`; default) or return it as demonstrated.
    """

    def __init__(
        self, selector: GraspSelector, name: str = "codebook", adapt_grasps: bool = True
    ) -> None:
        if not callable(getattr(selector, "select", None)):
            raise TypeError(
                f"selector must have select(task, object_dims, approach, n_candidates), got "
                f"{type(selector).__name__}"
            )
        self.selector = selector
        self.name = name
        self.adapt_grasps = bool(adapt_grasps)

    def reseed(self, key: int) -> None:
        if callable(getattr(self.selector, "reseed", None)):
            self.selector.reseed(key)

    def plan_trial(self, trial: Trial) -> np.ndarray:
        task, dims, approach = trial_query(trial)
        best = self.selector.select(task, dims, approach=approach, n_candidates=1)[0]
        record = np.asarray(best.record, dtype=float)
        return fit_to_trial(record, trial) if self.adapt_grasps else record

    def __repr__(self) -> str:
        return (
            f"CodebookPlanner({type(self.selector).__name__}, name={self.name!r}, "
            f"adapt_grasps={self.adapt_grasps})"
        )
