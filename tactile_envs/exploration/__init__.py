"""The tactile exploration episode without physics: task, candidate set, approach lines.

:class:`ExplorationTask` owns one episode (region, GPIS estimate, ground truth, initial touches,
candidates, the one contact/miss/unreachable rule, metrics); ``TactileExploration-v0`` wraps it
with Gymnasium spaces and a MuJoCo touch executor, and look-ahead oracles copy it.
"""

from .candidates import (
    CANDIDATE_FEATURES,
    FEATURE_INDEX,
    CandidateSet,
    build_candidates,
    feature_bounds,
    feature_column,
    fibonacci_sphere,
)
from .lines import ApproachLine, approach_line, line_box
from .sampler import DEFAULT_PHI_MIN, multi_fidelity_objective, multi_fidelity_touch
from .task import (
    INITIAL_PROTOCOLS,
    TOUCH_OUTCOMES,
    ExplorationTask,
    TaskSettings,
    TouchLike,
    transform_points,
    yaw_pose,
)

__all__ = [
    "CANDIDATE_FEATURES",
    "DEFAULT_PHI_MIN",
    "FEATURE_INDEX",
    "INITIAL_PROTOCOLS",
    "TOUCH_OUTCOMES",
    "ApproachLine",
    "CandidateSet",
    "ExplorationTask",
    "TaskSettings",
    "TouchLike",
    "approach_line",
    "build_candidates",
    "feature_bounds",
    "feature_column",
    "fibonacci_sphere",
    "line_box",
    "multi_fidelity_objective",
    "multi_fidelity_touch",
    "transform_points",
    "yaw_pose",
]
