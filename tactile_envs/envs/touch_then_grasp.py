"""``TouchThenGrasp-v0``: touch an unknown mug to learn its shape, then grasp it for a task."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tactile_envs.exploration import CANDIDATE_FEATURES, TOUCH_OUTCOMES, feature_bounds
from tactile_envs.exploration.task import TaskSettings
from tactile_envs.grasp_adaptation import adapt_grasp_record
from tactile_envs.grasp_query import DIRECTION_TOLERANCE_DEG, codebook_choice
from tactile_envs.grasp_records import FIELD_SLICES, TASK_NAMES
from tactile_envs.perception import (
    DEFAULT_PERCEPTION_CONFIG,
    MugPerception,
    fingertip_radius_for,
)
from tactile_envs.shape_prior.prior import check_prior_mean, resolve_prior_mean
from tactile_envs.sim.grasp import GraspConfig
from tactile_envs.sim.grasp_scene import GRASP_OBJECT_POSITION
from tactile_envs.sim.scene_cache import SceneCache
from tactile_envs.validation import check_choice, positive_float, positive_int

from .arguments import TOUCH_MODELS, discrete_action
from .task_grasp import TaskGraspEnv

__all__ = ["TouchThenGraspEnv"]


class TouchThenGraspEnv(gym.Env):
    r"""Explore a mug by touch, then grasp it for a task with a codebook grasp.

    ## Description
    The mug, task and yaw of ``TaskGrasp-v0`` (thesis Chapter 4), but the mug's dims and handle
    direction are not given: the agent learns them by touch (thesis Chapter 3) and decides when it
    knows enough. ``reset`` places the mug and makes the handle-seeking initial touches of
    :class:`tactile_envs.perception.MugPerception` (rings of horizontal touches at three heights
    and a lip search for the body's profile, touches on the lip, tangent lines at several heights
    that find the handle; free, like the thesis's initial touches). Each step then
    either touches one of the ``K`` candidates of the exploration task (points of the GPIS
    estimate, approached along their inward normal, ray touches by default) or ends the
    exploration and grasps: the grasp is the codebook's representative grasp chosen for the
    current estimate by the thesis's query (:func:`tactile_envs.grasp_query.codebook_choice`:
    task, approach direction for the estimated handle direction, nearest dims), fitted to the
    estimate and executed as in ``TaskGrasp-v0``.

    ## Action Space
    ``Discrete(K + 1)``: ``k < K`` touches candidate ``k``; ``K`` grasps. When the touch budget
    is spent the grasp follows the last touch in the same step (a forced grasp).

    ## Observation Space
    ``Dict``:

    | key | shape | content |
    |---|---|---|
    | candidates | (K, 9) | features (:data:`~tactile_envs.exploration.CANDIDATE_FEATURES`) |
    | candidate_mask | (K,) | 1 for a distinct candidate, 0 for padding |
    | last_touch | (4,) | one-hot outcome of the last touch: contact, repeat, miss, unreachable |
    | touch_count | (1,) | policy touches taken so far |
    | task | (2,) | one-hot task: transportation [1, 0], delivery [0, 1] |
    | object_dims | (3,) | estimated main-body L, W, H (m) |
    | handle_direction | (3,) | estimated unit handle direction (world, horizontal) |

    ## Rewards
    ``-touch_cost`` per touch; the grasp step adds ``TaskGrasp-v0``'s reward (lift 0.5, task
    0.25, disturbance 0.25, its parts in ``info``).

    ## Starting State
    As ``TaskGrasp-v0``: mug, task and yaw drawn from ``self.np_random`` (``options`` may fix
    ``mug``, ``task``, ``yaw``), then the initial touches.

    ## Episode End
    Terminates with the grasp (action ``K``, or forced when ``touch_budget`` touches are spent).

    ## Info
    Every step: ``estimated_dims``, ``true_dims``, ``dims_error_mm`` (3,),
    ``handle_angle_error_deg``, ``n_touches`` (all touches, initial ones included),
    ``touches_taken`` (policy touches), ``outcome``; the grasp step adds ``TaskGrasp-v0``'s grasp
    info (``is_success``, ``reward_*``, ...) and ``grasp_index``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | mugs | "training" | as ``TaskGrasp-v0`` |
    | tasks | both | subset of ("transportation", "delivery") |
    | codebook | None | as ``TaskGrasp-v0`` (the shipped codebook) |
    | K | 32 | candidates per touch decision |
    | touch_budget | 20 | most policy touches before the forced grasp |
    | touch_cost | 0.01 | reward subtracted per touch |
    | touch_model | "ray" | "ray" or "physics" |
    | fingertip_radius | None | ray touches: the fingertip swept along each line (m); None = the |
    |  |  | BarrettHand's 9 mm, 0 = a zero-radius line (idealised, the first release's) |
    | direction_tolerance_deg | 15 | width of the query's direction neighbourhood |
    | disturbance_scale | 2.0 | as ``TaskGrasp-v0`` |
    | grasp_config | None | as ``TaskGrasp-v0`` |
    | scene_cache_size | 4 | mugs kept per env (grasp and touch scenes) |
    | arm | "wam" | as ``TaskGrasp-v0``: the WAM or "floating" (mocap-welded wrist) |
    | handle_azimuth_range | "auto" | as ``TaskGrasp-v0``: how the mug is presented |
    | adapt_grasps | True | as ``TaskGrasp-v0``: fit the grasp to the estimated mug |
    | prior_mean | "sphere" | perception's GPIS prior: number, "sphere", "learned[:PATH]" |
    | grasp_choice | None | None: the thesis's query; else a callable that picks the grasp |
    |  |  | (:meth:`choose_grasp`), e.g. ``policies.grasping.PredictorChoice()`` |

    ## Version History
    * v0: the first release: the grasp by the free-floating wrist at any yaw with the thesis
      mugs' codebook, executed as demonstrated, friction 1.0, the nominal mug mass, no upright
      test; the first mug perception's initial touches and body fit. ``TouchThenGrasp-v0``
      registers the settings that are kwargs
      (:data:`tactile_envs.env_versions.TOUCH_THEN_GRASP_V0_KWARGS`: ``codebook="thesis"``,
      ``arm="floating"``, ``handle_azimuth_range=None``, ``adapt_grasps=False``, a
      ``grasp_config`` with 180 deg tilt limits) and ``make`` warns that the rest is v1's: the
      perception, friction and mass drawn per reset (this env has no kwargs for them) and the
      mug-table collisions of wall and handle.
    * v1: today's: the initial touches of :class:`~tactile_envs.perception.MugPerception`
      (profile rings, lip search, tangent lines), the grasp by the WAM (``TaskGrasp-v1``'s
      default) with the mug families' codebook, fitted to the estimated mug (``adapt_grasps``),
      friction and mass drawn per reset, the upright test.
    """

    metadata = {"render_modes": [], "render_fps": 4}

    def __init__(
        self,
        mugs: str | Sequence[str] = "training",
        tasks: Sequence[str] = TASK_NAMES,
        codebook: Any = None,
        K: int = 32,
        touch_budget: int = 20,
        touch_cost: float = 0.01,
        touch_model: str = "ray",
        direction_tolerance_deg: float = DIRECTION_TOLERANCE_DEG,
        disturbance_scale: float = 2.0,
        grasp_config: GraspConfig | None = None,
        scene_cache_size: int = 4,
        arm: str = "wam",
        handle_azimuth_range: Any = "auto",
        adapt_grasps: bool = True,
        prior_mean: float | str = "sphere",
        fingertip_radius: float | None = None,
        grasp_choice: Callable[..., int] | None = None,
    ) -> None:
        self.K = positive_int(K, "K", minimum=2)
        if grasp_choice is not None and not callable(grasp_choice):
            raise ValueError(
                f"grasp_choice must be None (the thesis's query) or a callable, got "
                f"{grasp_choice!r}"
            )
        self.chooser = grasp_choice
        self.perception_config = DEFAULT_PERCEPTION_CONFIG.replace(
            prior_mean=check_prior_mean(prior_mean)
        )
        resolve_prior_mean(prior_mean, margin=TaskSettings().region_margin)  # reads a model now
        self.touch_budget = positive_int(touch_budget, "touch_budget", minimum=1)
        self.touch_cost = positive_float(touch_cost, "touch_cost", allow_zero=True)
        self.touch_model = check_choice(touch_model, "touch_model", TOUCH_MODELS)
        self.fingertip_radius = fingertip_radius_for(self.touch_model, fingertip_radius)
        self.direction_tolerance_deg = positive_float(
            direction_tolerance_deg, "direction_tolerance_deg", allow_zero=True
        )
        self.grasp_env = TaskGraspEnv(
            mugs=mugs,
            tasks=tasks,
            codebook=codebook,
            disturbance_scale=disturbance_scale,
            grasp_config=grasp_config,
            scene_cache_size=scene_cache_size,
            arm=arm,
            handle_azimuth_range=handle_azimuth_range,
            adapt_grasps=adapt_grasps,
        )
        self._touch_scenes = SceneCache(positive_int(scene_cache_size, "scene_cache_size"))
        lo, hi = feature_bounds(DEFAULT_PERCEPTION_CONFIG)
        k = self.K
        self.observation_space = spaces.Dict(
            {
                "candidates": spaces.Box(
                    np.tile(lo, (k, 1)),
                    np.tile(hi, (k, 1)),
                    (k, len(CANDIDATE_FEATURES)),
                    np.float32,
                ),
                "candidate_mask": spaces.MultiBinary(k),
                "last_touch": spaces.MultiBinary(len(TOUCH_OUTCOMES)),
                "touch_count": spaces.Box(0.0, float(self.touch_budget), (1,), np.float32),
                "task": spaces.Box(0.0, 1.0, (2,), np.float32),
                "object_dims": spaces.Box(0.0, 0.5, (3,), np.float32),
                "handle_direction": spaces.Box(-1.0, 1.0, (3,), np.float32),
            }
        )
        self.action_space = spaces.Discrete(k + 1)
        self._perception: MugPerception | None = None
        self._done = True

    @property
    def codebook_records(self) -> np.ndarray:
        """The codebook's representative grasps (K_codebook, 25)."""
        return self.grasp_env.codebook_records

    @property
    def perception(self) -> MugPerception:
        """The episode's :class:`~tactile_envs.perception.MugPerception`."""
        if self._perception is None:
            raise RuntimeError("call reset() first")
        return self._perception

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        inner_seed = int(self.np_random.integers(2**31 - 1))
        _, info = self.grasp_env.reset(seed=inner_seed, options=options)
        ep = self.grasp_env._episode
        scene = self._touch_scenes.get(ep["mug"], ep["obj"])[0]
        self._perception = MugPerception(
            ep["obj"],
            ep["yaw"],
            touch_model=self.touch_model,
            fingertip_radius=self.fingertip_radius,
            n_candidates=self.K,
            scene=scene,
            config=self.perception_config,
            position=self.grasp_env._scene(ep["mug"]).rest_position,  # where the grasp finds it
            workspace_centre=GRASP_OBJECT_POSITION[:2],  # where mugs are presented
        )
        self._perception.initial_touches()
        self._done = False
        return self._obs(), {**info, **self._info()}

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._perception is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended (the grasp was made): call reset()")
        a = discrete_action(action, self.K + 1)
        per = self._perception
        reward = 0.0
        outcome = "grasp"
        if a < self.K:
            outcome = per.touch_candidate(a)
            reward -= self.touch_cost
        info: dict[str, Any] = {}
        if a == self.K or per.task.touches_taken >= self.touch_budget:
            grasp_reward, info = self._grasp()
            reward += grasp_reward
            self._done = True
        info.update(self._info())
        info["outcome"] = outcome
        return self._obs(), float(reward), bool(self._done), False, info

    def grasp_choice(self) -> int:
        """The codebook index the grasp action would execute now: :meth:`choose_grasp` for the
        current estimate."""
        est = self.perception.estimate()
        return self.choose_grasp(self.grasp_env._episode["task"], est.dims, est.handle_direction)

    def choose_grasp(self, task: str, dims: Any, handle_direction: Any) -> int:
        """The codebook index to execute for a task and a belief about the mug (dims, handle).

        By default the thesis's query (:func:`~tactile_envs.grasp_query.codebook_choice`). With
        a ``grasp_choice`` callable, ``grasp_choice(indices, records, task, dims,
        handle_direction, query_index)`` picks one of ``indices`` (the codebook's grasps of the
        task) given ``records``, those grasps as the grasp env would execute them (fitted to the
        belief when ``adapt_grasps``), the belief as the grasp env observes it (float32) and
        the query's own choice."""
        query = codebook_choice(
            self.codebook_records, task, dims, handle_direction, self.direction_tolerance_deg
        )
        if self.chooser is None:
            return query
        records = np.asarray(self.codebook_records, dtype=np.float64)
        code = records[:, FIELD_SLICES["task"]]
        indices = np.flatnonzero(np.argmax(code, axis=1) == TASK_NAMES.index(task))
        seen = np.clip(np.asarray(dims, dtype=np.float64), 0.0, 0.5)
        seen = seen.astype(np.float32).astype(np.float64)
        handle = np.asarray(handle_direction, dtype=np.float32).astype(np.float64)
        fitted = records[indices]
        if self.grasp_env.adapt_grasps:
            fitted = np.stack([adapt_grasp_record(r, seen, handle) for r in fitted])
        k = int(self.chooser(indices, fitted, task, seen, handle, query))
        if k not in set(indices.tolist()):
            raise ValueError(
                f"grasp_choice returned {k}, not a codebook index of the task {task!r} "
                f"(allowed: {indices.tolist()})"
            )
        return k

    def action_masks(self) -> np.ndarray:
        """Valid actions (``sb3_contrib.MaskablePPO``): distinct candidates and the grasp."""
        mask = np.ones(self.K + 1, dtype=bool)
        if self._perception is not None:
            mask[: self.K] = self._perception.task.candidates.mask.astype(bool)
        return mask

    def close(self) -> None:
        self.grasp_env.close()
        self._touch_scenes.close()

    # ------------------------------------------------------------------ internals
    def _grasp(self) -> tuple[float, dict[str, Any]]:
        # the grasp is fitted to what touch found (the grasp env would otherwise use the truth)
        self.grasp_env.set_perceived_mug(self.perception.estimate())
        k = self.grasp_choice()
        _, reward, _, _, info = self.grasp_env.step(k)
        info["grasp_index"] = k
        return float(reward), info

    def _obs(self) -> dict[str, np.ndarray]:
        per = self.perception
        task = per.task
        cand = task.candidates
        est = per.estimate()
        last = np.zeros(len(TOUCH_OUTCOMES), dtype=np.int8)
        if task.last_outcome is not None and per.task.touches_taken > 0:
            last[TOUCH_OUTCOMES.index(task.last_outcome)] = 1
        code = np.zeros(2, dtype=np.float32)
        code[TASK_NAMES.index(self.grasp_env._episode["task"])] = 1.0
        return {
            "candidates": cand.table.copy(),
            "candidate_mask": cand.mask.copy(),
            "last_touch": last,
            "touch_count": np.array([task.touches_taken], dtype=np.float32),
            "task": code,
            "object_dims": np.clip(est.dims, 0.0, 0.5).astype(np.float32),
            "handle_direction": est.handle_direction.astype(np.float32),
        }

    def _info(self) -> dict[str, Any]:
        per = self.perception
        info = per.errors()
        info["touches_taken"] = int(per.task.touches_taken)
        return info
