"""Evaluating task-oriented grasp planners on unknown mugs in MuJoCo (thesis Section 4.7.4), the
engine of ``scripts/evaluate_grasp.py``.

- :mod:`.trials`: the evaluation trials (:func:`trial_mugs`, :func:`make_trials`: every mug x task
  with a seeded yaw and seed, repeated per touch budget), how a planner sees one
  (:func:`perceived_trial`) and its key in a results file (:func:`trial_key`); the 95% Wilson
  score interval of a success rate (:func:`wilson_interval`).
- :mod:`.planners`: the compared planners (SOM, k-means, nearest, random, the codebook oracle,
  ``learned:PATH``) fitted on one grasp training set (:func:`fit_planners`).
- :mod:`.engine`: every planner on the same trials in ``TaskGrasp-v0`` with raw actions
  (:func:`evaluate`), each asked in an env-holding worker (local processes or Ray tasks) with
  what that worker's env observed; trials streamed to a results file (:func:`open_results`,
  :func:`read_results`) so that a run can resume.
- :mod:`.reports`: success rates with Wilson intervals as a table and JSON
  (:func:`summary_table`, :func:`summary_json`), tactile perception errors, oracle attempts.
- :mod:`.curve`: the SOM's learning curve with codebook updates vs frozen (Section 4.6.2).
- :mod:`.figures`: success vs touch budget, rendered successes and failures, the SOM's grasps on
  the novel mugs (Figs. 4.19-4.21).
"""

from .curve import curve_lines, learning_curve
from .engine import INFO_FIELDS, evaluate, open_results, read_results, run_oracle, run_trials
from .figures import budget_figure, grasp_figure, outcome_figure
from .planners import EXTRA_PLANNERS, PLANNERS, PREDICTOR_FILE, check_planner_name, fit_planners
from .reports import (
    attempts_lines,
    budget_label,
    mcnemar_p,
    paired_lines,
    perception_table,
    short_mug_label,
    summary_json,
    summary_table,
)
from .trials import (
    RESULTS_KIND,
    TRIAL_KEY_FIELDS,
    env_options,
    make_trials,
    perceived_trial,
    trial_key,
    trial_mugs,
    wilson_interval,
)

__all__ = [
    "EXTRA_PLANNERS",
    "INFO_FIELDS",
    "PLANNERS",
    "PREDICTOR_FILE",
    "RESULTS_KIND",
    "TRIAL_KEY_FIELDS",
    "attempts_lines",
    "budget_figure",
    "budget_label",
    "check_planner_name",
    "curve_lines",
    "env_options",
    "evaluate",
    "fit_planners",
    "grasp_figure",
    "learning_curve",
    "make_trials",
    "mcnemar_p",
    "open_results",
    "outcome_figure",
    "paired_lines",
    "perceived_trial",
    "perception_table",
    "read_results",
    "run_oracle",
    "run_trials",
    "short_mug_label",
    "summary_json",
    "summary_table",
    "trial_key",
    "trial_mugs",
    "wilson_interval",
]
