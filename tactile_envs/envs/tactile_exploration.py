"""``TactileExploration-v0``: active tactile shape estimation with a GPIS (thesis Chapter 3)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tactile_envs.estimation import EstimatorConfig, ShapeEstimator
from tactile_envs.exploration import (
    CANDIDATE_FEATURES,
    INITIAL_PROTOCOLS,
    TOUCH_OUTCOMES,
    ApproachLine,
    ExplorationTask,
    TaskSettings,
    feature_bounds,
    yaw_pose,
)
from tactile_envs.exploration.placement import ObjectSampler
from tactile_envs.gpis import surface_error
from tactile_envs.shape_prior.prior import check_prior_mean, resolve_prior_mean
from tactile_envs.sim import DEFAULT_OBJECT_POSITION
from tactile_envs.sim.scene_cache import SceneCache
from tactile_envs.sim.touch import RayTouch
from tactile_envs.threads import blas_limit
from tactile_envs.validation import check_choice, positive_float, positive_int

from .arguments import (
    REWARD_METRICS,
    TOUCH_MODELS,
    can_render,
    check_grid_memory,
    discrete_action,
    point_action,
)

__all__ = ["CANDIDATE_FEATURES", "TactileExplorationEnv"]


class TactileExplorationEnv(gym.Env):
    r"""A Barrett WAM with a BarrettHand touches an unknown object to estimate its shape.

    ## Description
    The object stands on a table in front of a simulated 7-DOF Barrett WAM (MuJoCo). The agent
    chooses where to touch next; the fingertip (BarrettHand finger F3) approaches the chosen point
    along a line and stops where its tactile pad fires (thesis Section 3.3.3, Fig. 3.14). Each
    contact is a zero-level observation of the object's implicit surface, and the Gaussian Process
    Implicit Surface (GPIS, Eq. 3.7/3.8) posterior is updated incrementally. The estimated shape is
    the zero level set of the posterior mean (Eq. 3.9). This is the thesis's tactile exploration
    loop (Table 3.2), with the policy left to the agent: the thesis's mutual-information +
    curvature sampler is :class:`policies.MultiFidelity`.

    The episode itself (region, estimate, ground truth, candidates, the contact/miss rule,
    metrics) is a physics-free :class:`~tactile_envs.exploration.ExplorationTask`
    (``env.unwrapped.task``); this class adds the Gymnasium spaces, the MuJoCo touch executor and
    the packing of observations.

    ## Action Space
    ``action_type="candidate"`` (default): ``Discrete(K)``. Action ``k`` touches candidate ``k`` of
    ``obs["candidates"]``, approaching along its inward estimated normal. ``action_type="point"``:
    ``Box(-1, 1, (3,), float32)``, a target in the normalised coordinates of the region of interest
    (see Observation Space); it is projected to the nearest estimated-surface point and approached
    along that point's inward normal (Section 3.3.3).

    | action_type | space | meaning |
    |---|---|---|
    | candidate | Discrete(K) | index of a candidate touch point |
    | point | Box(-1, 1, (3,)) | target point, region-normalised coordinates |

    A candidate whose mask is 0 (the estimated surface had fewer than K points, so the list was
    padded by repeating candidates) is still touched (it repeats a valid candidate) and
    ``info["masked_action"]`` is True. Non-integer, out-of-range or non-finite actions raise
    ``ValueError``.

    Every approach line starts on the boundary of the region of interest (always free space), so a
    target inside the object gives a contact before it, one outside a contact beyond it. The
    outcome of a touch (:data:`~tactile_envs.exploration.TOUCH_OUTCOMES`) becomes evidence in
    :meth:`ExplorationTask.apply <tactile_envs.exploration.ExplorationTask.apply>`: a *contact*
    conditions the GPIS on ``f = 0`` there; a *repeat* (a contact on an already touched spot) does
    the same and excludes its target from later candidate sets; a *miss* (``info["miss"]``, the
    line meets nothing) adds the line as free-space (exterior) evidence; an *unreachable* target
    (physics touches: no IK solution) adds nothing and is excluded. So no policy can stall by
    choosing the same dead end again, and ``obs["last_touch"]`` tells it what happened. With
    ``contact_normals`` the contact's normal (ray: the true surface normal at the hit; physics: the
    MuJoCo contact frame; flipped if it points into the object) is also a gradient observation,
    in ``info["contact_normal"]`` (zeros without one).

    ## Observation Space
    A ``Dict`` of ``Box``/``MultiBinary`` (accepted by SB3's ``MultiInputPolicy``); positions are in
    the region's normalised coordinates (the region's longest side spans [-1, 1]):

    | key | shape | content |
    |---|---|---|
    | mean | (R, R, R) | posterior mean (Eq. 3.7) on the grid, clipped to [-10, 10] |
    | variance | (R, R, R) | posterior variance (Eq. 3.8) on the grid |
    | touches | (N, 3) | contact points so far, zero-padded; N = initial + budget |
    | touch_count | (1,) | number of valid rows in ``touches`` |
    | touch_normals | (N, 3) | measured unit normal of each touch row (0: none, or normals off) |
    | candidates | (K, 9) | per candidate (see :data:`CANDIDATE_FEATURES`) |
    | candidate_mask | (K,) | 1 for a distinct candidate, 0 for padding |
    | last_touch | (4,) | one-hot outcome of the last touch: contact, repeat, miss, unreachable |

    The candidate features are: position (3), outward normal (3), posterior variance (Eq. 3.8),
    MI gain phi (Eq. 3.14) and surface variation gamma (Eq. 3.18). Candidates are K points of the
    estimated surface (marching-cubes vertices of the posterior mean's zero level set) chosen by
    farthest-point sampling, started at the surface point of highest posterior variance: evenly
    spread and deterministic.

    ## Rewards
    ``reward = reward_error + reward_travel`` with ``reward_error`` the decrease of the
    reconstruction error caused by the touch (``reward_metric``, default the Chamfer distance
    normalised by the object's bounding-box diagonal; an estimate with no surface counts as an
    error of one diagonal, so the reward is always finite) and ``reward_travel = -travel_cost *
    travel`` (metres of fingertip travel). Both parts are in ``info``. ``metric_points=n`` scores
    the reward and the metrics in ``info`` on a fixed sample of ``n`` of the object's reference
    points (seed 0, the same every episode; ``ReferenceSurface.subsample``) instead of all of
    them (4000 for the built-in objects): cheaper steps, and metrics that estimate the full ones
    (``env.unwrapped.task.evaluate`` still scores on every point).

    ## Starting State
    ``reset`` picks the object (``object``: a name, a mesh path, or a list sampled with the env's
    ``np_random``; a split of the object suite, ``"suite:train"``, ``"suite:val"`` or
    ``"suite:test"``, draws one of its ids per reset), optionally randomises its yaw, position and
    scale, and performs the initial touches: ``initial_touches="axes"`` (default; approach lines
    through the region centre along +-x, +-y at mid height and -z from above, plus the bottom point
    under the top one at table height, Section 3.5.4) or ``"extremes"`` (the object's true extreme
    points along +-x, +-y, +-z, as in the thesis's simulations, Section 3.5.3).

    ## Episode End
    Terminates when ``touch_budget`` touches have been made (default 50). Truncation is left to the
    ``TimeLimit`` wrapper (``max_episode_steps`` = 50 for the registered id). ``step`` after
    termination raises ``RuntimeError`` (call ``reset``).
    ``info["is_success"]`` is True when the normalised Hausdorff distance is below
    ``success_threshold``.

    ## Batched episodes
    ``gymnasium.make_vec("TactileExploration-v0", num_envs=N, vectorization_mode=
    "vector_entry_point", **kwargs)`` steps N episodes in one process
    (:class:`~tactile_envs.envs.TactileExplorationVectorEnv`): slot i seeded ``s + i`` equals this
    env seeded ``s + i``; same-step autoreset by default. For stable-baselines3 wrap it in
    :class:`~tactile_envs.envs.sb3_vec_env.SB3VecEnv`. Ray touches build no robot scene: a reset
    on a new object costs a read of its cached mesh and the initial touches.

    ## Arguments
    ``gymnasium.make("TactileExploration-v0", **kwargs)`` with

    | kwarg | default | meaning |
    |---|---|---|
    | object | "duck" | name, mesh path, suite split (``"suite:train"``), or list of them |
    | object_size | None | largest extent (m), 0.02-0.4; None: the object's default |
    | object_kwargs | None | extra arguments of ``make_object`` (e.g. ``{"up_axis": "y"}``) |
    | R | 32 | grid resolution per axis (41 reproduces the thesis) |
    | K | 128 | number of candidates |
    | action_type | "candidate" | "candidate" or "point" |
    | touch_model | "ray" | "ray" (the object's mesh alone, fast) or "physics" (the arm) |
    | touch_budget | 50 | touches per episode (after the initial ones) |
    | initial_touches | "axes" | "axes" or "extremes" |
    | sigma_0, sigma_l, noise_var | 1, 0.25, 0.05 | SE kernel (Eq. 3.4), normalised units |
    | prior_mean | "sphere" | GPIS prior mean: 0.0 (thesis), "sphere", "learned", "learned:PATH" |
    | contact_noise | 0.0 | std (m) of Gaussian contact noise (a learned prior's fit assumes it) |
    | contact_normals | False | contact normals as GPIS gradient observations |
    | normal_noise_deg | 0.0 | angular noise (deg, [0, 90)) of the measured normal |
    | approach_evidence | "miss" | "miss" or "segment": free space along every approach too |
    | reward_metric | "chamfer_norm" | metric whose decrease is rewarded |
    | metric_points | None | score reward and info metrics on this many reference points |
    | travel_cost | 0.0 | reward per metre of fingertip travel (subtracted) |
    | success_threshold | 0.05 | normalised Hausdorff for ``is_success`` |
    | randomize_pose | False | random yaw and +-2 cm position on the table |
    | repeat_radius | None | contact distance (normalised) of a repeat; None: 0.1 sigma_l |
    | exclusion_radius | None | radius (normalised) around excluded targets; None: 0.5 sigma_l |
    | scale_range | None | (lo, hi) multiplier of the object size, sampled per reset |
    | region_margin | 0.2 | margin of the region of interest (fraction of the object extent) |
    | render_mode | None | "rgb_array" |
    | render_size | (480, 360) | (width, height) of rendered frames |
    | render_camera | "closeup" | scene camera: "closeup" or "overview" |
    | blas_threads | 1 | BLAS threads inside reset/step (None: leave the process setting) |
    | scene_cache_size | 8 | robot scenes kept per env (physics touches and rendering) |

    ``blas_threads=1`` matters: a step does many small factorisations (K x K), and a threaded
    BLAS on a loaded machine (vector envs, parallel evaluation) was measured 100x slower on them.

    ## Version History
    * v0: the first release. What changed since is not a kwarg, so ``TactileExploration-v0`` is
      now v1 under the old id and ``make`` warns, naming the differences
      (:mod:`tactile_envs.env_versions`); make ``TactileExploration-v1``.
    * v1: the env as documented here. Since v0: ``obs["last_touch"]``; repeated and unreachable
      targets leave the candidate sets, ``info["repeat"]``; ``step`` after termination raises;
      an estimate with no surface counts as one bounding-box diagonal in the reward (it gave
      -inf); ``contact_normals``, ``normal_noise_deg``, ``approach_evidence``,
      ``obs["touch_normals"]``, ``metric_points``, ``object_kwargs`` (their defaults keep v0's
      behaviour).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        object: str | Sequence[str] = "duck",
        *,
        object_size: float | None = None,
        object_kwargs: dict[str, Any] | None = None,
        R: int = 32,
        K: int = 128,
        action_type: Literal["candidate", "point"] = "candidate",
        touch_model: Literal["ray", "physics"] = "ray",
        touch_budget: int = 50,
        initial_touches: Literal["axes", "extremes"] = "axes",
        sigma_0: float = 1.0,
        sigma_l: float = 0.25,
        noise_var: float = 0.05,
        prior_mean: float | str = "sphere",
        contact_noise: float = 0.0,
        contact_normals: bool = False,
        normal_noise_deg: float = 0.0,
        approach_evidence: Literal["miss", "segment"] = "miss",
        reward_metric: str = "chamfer_norm",
        metric_points: int | None = None,
        travel_cost: float = 0.0,
        success_threshold: float = 0.05,
        randomize_pose: bool = False,
        scale_range: tuple[float, float] | None = None,
        region_margin: float = 0.2,
        repeat_radius: float | None = None,
        exclusion_radius: float | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 360),
        render_camera: str = "closeup",
        blas_threads: int | None = 1,
        scene_cache_size: int = 8,
    ) -> None:
        self.objects = ObjectSampler.create(
            object,
            size=object_size,
            object_kwargs=object_kwargs,
            scale_range=scale_range,
            randomize_pose=bool(randomize_pose),
        )
        self.K = positive_int(K, "K", minimum=2)
        self.action_type = check_choice(action_type, "action_type", ("candidate", "point"))
        self.touch_model = check_choice(touch_model, "touch_model", TOUCH_MODELS)
        self.touch_budget = positive_int(touch_budget, "touch_budget", minimum=1)
        self.initial_touches = check_choice(initial_touches, "initial_touches", INITIAL_PROTOCOLS)
        if render_mode is not None:
            check_choice(render_mode, "render_mode", tuple(self.metadata["render_modes"]))
        resolution = positive_int(R, "R", minimum=8)
        check_grid_memory(resolution, 6 + self.touch_budget)
        self.contact_noise = positive_float(contact_noise, "contact_noise", allow_zero=True)
        self.config = EstimatorConfig(
            resolution=resolution,
            sigma_0=float(sigma_0),
            sigma_l=float(sigma_l),
            noise_var=float(noise_var),
            prior_mean=check_prior_mean(prior_mean),
            contact_noise=self.contact_noise,  # the estimate knows its sensor's noise
        )
        self.config.kernel()  # validates the hyperparameters
        # a learned model is read (and its margin checked) here, not at the first reset
        resolve_prior_mean(prior_mean, margin=float(region_margin))
        self.reward_metric = check_choice(reward_metric, "reward_metric", REWARD_METRICS)
        self.travel_cost = positive_float(travel_cost, "travel_cost", allow_zero=True)
        self.success_threshold = positive_float(
            success_threshold, "success_threshold", allow_zero=True
        )
        self.settings = TaskSettings(
            K,
            region_margin,
            repeat_radius,
            exclusion_radius,
            contact_normals=contact_normals,
            normal_noise_deg=normal_noise_deg,
            approach_evidence=approach_evidence,
            metric_points=metric_points,
        )
        self.render_mode = render_mode
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.render_camera = render_camera
        if blas_threads is not None:
            blas_threads = positive_int(blas_threads, "blas_threads", minimum=1)
        self.blas_threads = blas_threads
        self.scene_cache_size = positive_int(scene_cache_size, "scene_cache_size", minimum=1)

        self.n_initial = 6
        self.max_touches = self.n_initial + self.touch_budget
        k, r, n, s0 = self.K, resolution, self.max_touches, self.config.sigma_0**2
        feat_lo, feat_hi = feature_bounds(self.config)
        nf = len(CANDIDATE_FEATURES)
        self.observation_space = spaces.Dict(
            {
                "mean": spaces.Box(-10.0, 10.0, (r, r, r), np.float32),
                "variance": spaces.Box(0.0, s0, (r, r, r), np.float32),
                "touches": spaces.Box(-2.0, 2.0, (n, 3), np.float32),
                "touch_count": spaces.Box(0.0, float(n), (1,), np.float32),
                "touch_normals": spaces.Box(-1.0, 1.0, (n, 3), np.float32),
                "candidates": spaces.Box(
                    np.tile(feat_lo, (k, 1)), np.tile(feat_hi, (k, 1)), (k, nf), np.float32
                ),
                "candidate_mask": spaces.MultiBinary(k),
                "last_touch": spaces.MultiBinary(len(TOUCH_OUTCOMES)),
            }
        )
        if self.action_type == "candidate":
            self.action_space = spaces.Discrete(k)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)

        self._scenes = SceneCache(self.scene_cache_size, self.touch_model, self.contact_noise)
        self._task: ExplorationTask | None = None
        self._scene_key: tuple | None = None
        self._ray: RayTouch | None = None  # noise-free ray touches (look-ahead)
        self._own: Any = None  # the env's own touch model

    @property
    def R(self) -> int:
        """Grid resolution per axis."""
        return self.config.resolution

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode: place the object, make the initial touches, build the posterior.

        ``options`` may override ``object`` (a name or path) for this episode, and give
        ``yaw`` (rad) and ``position_offset`` (m, (2,) on the table, at most
        :data:`MAX_POSITION_OFFSET` per axis) explicitly.
        """
        super().reset(seed=seed)
        with blas_limit(self.blas_threads):
            return self._reset(dict(options or {}))

    def _reset(self, options: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        placement = self.objects.sample(self.np_random, options)
        obj = self.objects.make_object(placement)
        self._scene_key = placement.key
        pose = yaw_pose(
            placement.yaw, np.asarray(DEFAULT_OBJECT_POSITION) + np.r_[placement.offset, 0.0]
        )
        # Ray touches need the object's mesh alone; the robot scene is built only for physics
        # touches and rendering (and then placed where the episode's object stands).
        self._ray = RayTouch(obj.ray_caster, pose)
        self._own = self._ray
        if self.touch_model == "ray" and self.contact_noise > 0.0:
            self._own = RayTouch(obj.ray_caster, pose, noise_std=self.contact_noise)
        self._task = ExplorationTask(obj, pose, self.config, self.settings)
        if self.touch_model != "ray":
            self._own = self._scenes_entry()[1]["own"]
        contacts = self._task.make_initial_touches(
            self.initial_touches, self._execute, self.np_random
        )
        info = self._info()
        info["initial_contacts"] = contacts
        return self._obs(), info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Touch the chosen target once, update the GPIS, and score the new estimate."""
        task = self._task
        if task is None:
            raise RuntimeError("call reset() before step()")
        if task.touches_taken >= self.touch_budget:
            raise RuntimeError(
                f"the episode has terminated (touch_budget={self.touch_budget} touches taken); "
                "call reset()"
            )
        with blas_limit(self.blas_threads):
            return self._step(action)

    def _step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        task = self._task
        masked = False
        if self.action_type == "candidate":
            k = discrete_action(action, self.K)
            masked = not bool(task.candidates.mask[k])
            line = task.line_for_candidate(k)
        else:
            line = task.line_for_point(point_action(action))
        before = surface_error(task.metrics, self.reward_metric)
        result = self._execute(line)
        outcome = task.apply(line, result, rng=self.np_random)
        reward_error = before - surface_error(task.metrics, self.reward_metric)
        reward_travel = -self.travel_cost * float(result.travel)
        terminated = task.touches_taken >= self.touch_budget
        info = self._info()
        contact = result.point if result.status == "contact" else np.full(3, np.nan)
        info.update(
            contact_point=np.asarray(contact, dtype=np.float64),
            contact_normal=np.zeros(3) if task.last_normal is None else task.last_normal.copy(),
            miss=outcome == "miss",
            unreachable=outcome == "unreachable",
            repeat=outcome == "repeat",
            travel=float(result.travel),
            pad=result.pad,
            reward_error=reward_error,
            reward_travel=reward_travel,
            masked_action=masked,
            target=line.target.copy(),
        )
        reward = float(reward_error + reward_travel)
        return self._obs(), reward, bool(terminated), False, info

    def render(self) -> np.ndarray | None:
        """An ``rgb_array`` frame of ``render_size``: left half the MuJoCo scene (contacts as
        small red markers), right half the estimated surface over the true object's outline, seen
        from the same camera direction (layout: :mod:`tactile_envs.estimate_frame`)."""
        if not can_render(self.render_mode, self._task is not None):
            return None
        from tactile_envs.estimate_frame import EstimateFrame

        scene = self._scene()
        scene.set_markers(self._task.estimator.touches, radius=0.004)
        if getattr(self, "_estimate_frame", None) is None:
            self._estimate_frame = EstimateFrame()  # made lazily: the outline cache
        return self._estimate_frame.render(scene, self._task, self.render_size, self.render_camera)

    def close(self) -> None:
        """Release the renderers and MuJoCo scenes."""
        self._scenes.close()

    def action_masks(self) -> np.ndarray:
        """Valid-candidate mask for ``sb3_contrib.MaskablePPO`` (``action_type="candidate"``)."""
        if self._task is None:
            return np.ones(self.K, dtype=bool)
        return self._task.candidates.mask.astype(bool)

    # ------------------------------------------------------------------ public helpers
    @property
    def task(self) -> ExplorationTask:
        """The episode (:class:`~tactile_envs.exploration.ExplorationTask`)."""
        if self._task is None:
            raise RuntimeError("call reset() first")
        return self._task

    @property
    def estimator(self) -> ShapeEstimator:
        """The episode's :class:`~tactile_envs.estimation.ShapeEstimator` (GPIS state)."""
        return self.task.estimator

    def simulate_touch(self, line: ApproachLine) -> Any:
        """The :class:`~tactile_envs.sim.TouchResult` a noise-free ray touch along ``line`` would
        give, without changing any state (look-ahead oracles)."""
        return self._ray.touch(
            line.target, line.direction, standoff=line.standoff, max_travel=line.length
        )

    def save_reconstruction(self, path: str, *, policy: str | None = None) -> str:
        """Save a PNG of the estimated surface beside the ground truth, contacts marked."""
        from tactile_envs.viz import save_episode_png

        return save_episode_png(path, self.task, policy=policy)

    # ------------------------------------------------------------------ internals
    def _scenes_entry(self) -> tuple[Any, dict[str, Any]]:
        """The episode's robot scene and its executors, built on first use, the object placed."""
        fresh = self._scene_key not in self._scenes
        entry = self._scenes.get(self._scene_key, self._task.obj)
        if fresh or not np.array_equal(entry[0].object_pose, self._task.pose):
            entry[0].set_object_pose(self._task.pose)
        return entry

    def _scene(self) -> Any:
        return self._scenes_entry()[0]

    def _execute(self, line: ApproachLine) -> Any:
        """Touch along ``line`` with the env's touch model (the region boundary is free space)."""
        return self._own.touch(
            line.target,
            line.direction,
            self.np_random,
            standoff=line.standoff,
            max_travel=line.length,
        )

    def _obs(self) -> dict[str, np.ndarray]:
        return self._task.observation(self.max_touches, self.config.sigma_0**2)

    def _info(self) -> dict[str, Any]:
        info = self._task.summary()
        info["is_success"] = bool(info["hausdorff_norm"] < self.success_threshold)
        return info

    # ------------------------------------------------------------------ pickling
    def __setstate__(self, state: dict[str, Any]) -> None:
        # The scene cache pickles empty: physics touches rebuild the episode's scene.
        self.__dict__.update(state)
        if self._task is not None and self.touch_model != "ray":
            self._own = self._scenes_entry()[1]["own"]
