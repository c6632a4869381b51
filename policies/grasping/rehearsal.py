"""Choosing before executing: the SOM's shortlist rehearsed on a MuJoCo model of the perceived mug.

The thesis's planner (Section 4.6.1, Fig. 4.4) executes the first grasp the codebook retrieves
for the query (task, dims, approach direction). :class:`RehearsalPlanner` takes the first ``k``
grasps of the task in the same order (:class:`~policies.grasping.oracle.CodebookOracle`'s ranking:
nearest approach-direction neurons first, then by dims), each fitted to the mug as perceived,
and rehearses each one in ``TaskGrasp-v0``'s own physics (the same arm, grasp execution and
scoring) on a *model* of the mug built from what the robot perceived, never the mug itself:

- the model is the thesis's procedural mug (:func:`tactile_envs.objects.mugs.make_mug`) of the
  perceived dims psi^O (L, W, H), turned so that its handle points along the perceived handle
  direction;
- the episode's friction and mass are unknown to the planner, so each grasp is rehearsed under
  two conditions of their ranges: the worst case (the lowest friction, the highest mass) and the
  middle of both.

A grasp's score is its mean rehearsal reward over the conditions (``TaskGrasp-v0``'s reward: lift
0.5, task kept and upright 0.25, the share of disturbances resisted 0.25), an estimate of its
expected reward over the unknown friction. The planner executes the grasp with the highest score
(ties: the earlier in the SOM's order), and stops rehearsing at the first with a full score.
Measured on the first 20 mugs of the mug families' test split (80 trials, the WAM, friction
0.5-1.0, true perception): 41/80 (delivery 32/40, transportation 9/40) against the SOM's own
first choice 30/80 and a random codebook grasp 29/80; on the same trials it wins 12 and loses 1
against the SOM. Taking instead the first grasp whose worst-case rehearsal succeeds gave 35/80:
few grasps hold at friction 0.5, and the middle condition ranks the others.

The rehearsal checks everything the env scores before the grasp is executed: the arm's reach
along the palm path (an unreachable grasp fails), the open hand's clearance from the modelled mug
and the table (a collision on approach fails), the closing and the hold. What it cannot know is
the true shape where the model is wrong (a tapered or barrel body, another handle), the true
friction and mass. Transportation stays low because the codebook holds few top grasps that hold
the test mugs at all (the shortlist rarely contains one), not because of the choice.

Cost: up to ``2 k`` simulated grasp trials per plan (about 0.1-0.4 s each on one core), the
model's grasp scene compiled once per perceived dims and condition (cached by the rehearsal envs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from tactile_envs.grasp_records import KINEMATICS_FIELDS, field_columns
from tactile_envs.objects import grasp_mug

from .oracle import CodebookOracle
from .planner import GraspPlanner, Trial, trial_perception

if TYPE_CHECKING:
    from policies.som import GraspCodebook
    from tactile_envs.envs.task_grasp import TaskGraspEnv

__all__ = ["REHEARSAL_ENV_KEYS", "RehearsalPlanner"]

_KINEMATICS = field_columns(KINEMATICS_FIELDS)
#: The ``TaskGrasp-v0`` settings a rehearsal copies from the env it plans for (the rest are the
#: worst case of the ranges, or do not apply to a rehearsal).
REHEARSAL_ENV_KEYS = ("arm", "disturbance_scale", "grasp_config")


class RehearsalPlanner(GraspPlanner):
    """The SOM's first ``k`` grasps of the task, rehearsed on a model of the perceived mug.

    Parameters
    ----------
    codebook:
        The multi-step SOM codebook (:class:`policies.som.GraspCodebook`).
    k:
        Shortlist length (the SOM's first choice and the next ``k - 1``).
    env_kwargs:
        The ``TaskGrasp-v0`` settings of the env the grasp will be executed in: ``arm``,
        ``disturbance_scale``, ``grasp_config`` are copied; ``friction_range`` and ``mass_range``
        give the rehearsal conditions (the worst case: lowest friction, highest mass; and the
        middle of both). Defaults: the env's.
    adapt_grasps:
        Fit each shortlisted grasp to the perceived mug (as the SOM planner does).
    """

    name = "rehearsal"

    def __init__(
        self,
        codebook: GraspCodebook,
        k: int = 8,
        env_kwargs: Mapping[str, Any] | None = None,
        adapt_grasps: bool = True,
    ) -> None:
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise ValueError(f"k (the shortlist length) must be an integer >= 1, got {k!r}")
        from tactile_envs.envs.task_grasp import DEFAULT_FRICTION_RANGE, DEFAULT_MASS_RANGE

        kw = dict(env_kwargs or {})
        friction = tuple(kw.get("friction_range", DEFAULT_FRICTION_RANGE))
        mass = tuple(kw.get("mass_range", DEFAULT_MASS_RANGE))
        self.k = int(k)
        self.oracle = CodebookOracle(codebook, adapt_grasps)
        #: The rehearsal conditions ``((friction, mass scale), ...)``: worst case, then middle.
        self.conditions = (
            (float(min(friction)), float(max(mass))),
            (float(np.mean(friction)), float(np.mean(mass))),
        )
        self.env_kwargs = {key: kw[key] for key in REHEARSAL_ENV_KEYS if key in kw}
        self._envs: list[TaskGraspEnv] = []
        #: The last plan's rehearsal rewards, one tuple (a reward per condition) per rehearsed
        #: grasp, in shortlist order.
        self.last_rehearsals: list[tuple[float, ...]] = []

    def shortlist(self, trial: Trial) -> list[np.ndarray]:
        """The first ``k`` grasps of the task in the SOM's order, fitted to the perceived mug."""
        return self.oracle.ranked_records(trial)[: self.k]

    def _rehearsal_envs(self) -> list[TaskGraspEnv]:
        """One ``TaskGrasp-v0`` per condition (raw actions, friction and mass fixed)."""
        if not self._envs:
            from tactile_envs.envs.task_grasp import TaskGraspEnv

            self._envs = [
                TaskGraspEnv(
                    action_type="raw",
                    mugs="training",  # every rehearsal names its model mug in reset options
                    friction_range=(friction, friction),
                    mass_range=(mass, mass),
                    handle_azimuth_range=None,
                    **self.env_kwargs,
                )
                for friction, mass in self.conditions
            ]
        return self._envs

    @staticmethod
    def model_of(trial: Trial) -> tuple[tuple[float, float, float], float]:
        """The rehearsal's mug model of a trial: ``((L, W, H), yaw)``, a procedural mug of the
        perceived dims turned so that its handle points along the perceived handle direction."""
        dims, handle = trial_perception(trial)
        if not np.all(np.isfinite(dims)) or np.any(dims <= 0):
            raise ValueError(f"perceived object_dims must be 3 positive metres, got {dims}")
        key = tuple(float(x) for x in dims)
        h0 = np.asarray(grasp_mug(key).handle_direction, dtype=float)
        yaw = math.atan2(handle[1], handle[0]) - math.atan2(h0[1], h0[0])
        return key, math.remainder(yaw, math.tau)

    def rehearse(self, trial: Trial, record: np.ndarray) -> tuple[float, ...]:
        """One grasp rehearsed on the trial's mug model: its reward under each condition."""
        dims, yaw = self.model_of(trial)
        action = np.asarray(record, dtype=float)[_KINEMATICS].astype(np.float32)
        rewards = []
        for env in self._rehearsal_envs():
            env.reset(seed=0, options={"mug": dims, "task": trial["task"], "yaw": yaw})
            rewards.append(float(env.step(action)[1]))
        return tuple(rewards)

    def plan_trial(self, trial: Trial) -> np.ndarray:
        """The shortlisted grasp with the highest mean rehearsal reward (the earlier on ties)."""
        candidates = self.shortlist(trial)
        self.last_rehearsals = []
        best, best_score = 0, -math.inf
        for i, record in enumerate(candidates):
            rewards = self.rehearse(trial, record)
            self.last_rehearsals.append(rewards)
            score = float(np.mean(rewards))
            if score > best_score:
                best, best_score = i, score
            if score >= 1.0:  # success under every condition: none can score higher
                break
        return candidates[best]

    def close(self) -> None:
        for env in self._envs:
            env.close()
        self._envs = []

    def __getstate__(self) -> dict[str, Any]:  # sent to workers without its simulators
        state = dict(self.__dict__)
        state["_envs"] = []
        return state

    def __repr__(self) -> str:
        return (
            f"RehearsalPlanner(k={self.k}, conditions={self.conditions}, "
            f"env_kwargs={self.env_kwargs!r})"
        )
