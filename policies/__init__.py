"""Hand-coded thesis policies, baselines and learned-agent wrappers.

Exploration (thesis Chapter 3): :class:`RandomTouch`, :class:`MaxVariance`,
:class:`MutualInformation` (Table 3.1), :class:`MultiFidelity` (Table 3.2, the thesis's sampler)
and :class:`GreedyOracle` (ground-truth look-ahead upper bound), :class:`PosteriorLookahead`
(the same look-ahead on posterior samples: a teacher that sees only what an agent sees);
:func:`run_episode` runs one on ``TactileExploration-v0``. Grasp planning (Chapter 4):
:mod:`policies.som`. Touch, then grasp: :func:`touch_then_grasp_episode` (the scripted baseline
of ``TouchThenGrasp-v0``).
"""

from . import exploration, lookahead, rollout, touch_then_grasp
from .exploration import *  # noqa: F403 - the hand-coded policies (exploration.__all__)
from .lookahead import *  # noqa: F403 - PosteriorLookahead
from .rollout import *  # noqa: F403 - POLICIES, make_policy, run_episode
from .touch_then_grasp import *  # noqa: F403 - touch_then_grasp_episode


def __getattr__(name: str):
    if name == "LearnedPolicy":
        from .learned import LearnedPolicy

        return LearnedPolicy
    raise AttributeError(f"module 'policies' has no attribute {name!r}")


__all__ = sorted(
    [
        *exploration.__all__,
        *lookahead.__all__,
        *rollout.__all__,
        *touch_then_grasp.__all__,
        "LearnedPolicy",
    ]
)
