"""Task-oriented grasp planning policies (thesis Chapter 4) on top of :mod:`policies.som`.

- :class:`GraspPlanner`: the planner interface, ``plan_trial(trial) -> grasp record psi``;
  :class:`CodebookPlanner` puts any codebook with ``select`` (the multi-step SOM, k-means, nearest
  neighbour, random) behind it and fits the retrieved grasp to the mug (:func:`fit_to_trial`);
  :class:`CodebookOracle` is the codebook in hindsight; :class:`RehearsalPlanner` rehearses the
  SOM's shortlist on a MuJoCo model of the perceived mug and executes the best;
  :class:`PredictorPlanner` ranks every codebook grasp of the task by a :class:`SuccessPredictor`
  learned from grasps executed on train-family mugs and executes the most probable.
- :class:`ScriptedDemonstrator`, :func:`demonstration_trial`, :func:`collect_demonstrations`: the
  scripted MuJoCo trainer that produces the grasp training set (Sections 4.4, 4.7.3) and the
  demonstrations of the codebook update (Section 4.6.2).

The learned planner is :class:`policies.learned.LearnedGraspPlanner`.
"""

from .demonstrator import ScriptedDemonstrator, collect_demonstrations, demonstration_trial
from .oracle import CodebookOracle
from .planner import (
    CodebookPlanner,
    GraspPlanner,
    GraspSelector,
    fit_to_trial,
    handle_direction,
    trial_query,
)
from .predictor import PredictorChoice, PredictorPlanner, SuccessPredictor, grasp_features
from .rehearsal import RehearsalPlanner

__all__ = [
    "CodebookOracle",
    "CodebookPlanner",
    "GraspPlanner",
    "GraspSelector",
    "PredictorChoice",
    "PredictorPlanner",
    "RehearsalPlanner",
    "ScriptedDemonstrator",
    "SuccessPredictor",
    "collect_demonstrations",
    "demonstration_trial",
    "fit_to_trial",
    "grasp_features",
    "handle_direction",
    "trial_query",
]
