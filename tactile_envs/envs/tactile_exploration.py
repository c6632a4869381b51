"""``TactileExploration-v0``: active tactile shape estimation with a GPIS (thesis Chapter 3)."""

from __future__ import annotations

import contextlib
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tactile_envs.estimation import EstimatorConfig, ReferenceSurface, ShapeEstimator
from tactile_envs.gpis import Region
from tactile_envs.objects import ShapeObject, make_object

__all__ = ["CANDIDATE_FEATURES", "TactileExplorationEnv"]

#: Columns of ``obs["candidates"]``.
CANDIDATE_FEATURES = (
    "x",
    "y",
    "z",
    "normal_x",
    "normal_y",
    "normal_z",
    "variance",
    "mi_gain",
    "surface_variation",
)


@dataclass
class _Episode:
    """Everything that changes within an episode (kept together so pickling is explicit)."""

    obj: ShapeObject
    pose: np.ndarray  # (4, 4) world pose of the object's resting frame
    region: Region
    estimator: ShapeEstimator
    reference: ReferenceSurface  # world reference surface points, metrics precomputed
    occupancy: np.ndarray  # true inside-mask on the estimator's grid
    metrics: dict[str, float]
    touches_taken: int = 0
    cand_points: np.ndarray | None = None  # world (K, 3)
    cand_normals: np.ndarray | None = None
    cand_mask: np.ndarray | None = None
    cand_features: np.ndarray | None = None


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
    target inside the object gives a contact before it, one outside a contact beyond it; a line
    that meets nothing is a *miss* (``info["miss"]``): a valid step whose line is added as
    free-space (exterior) evidence.

    ## Observation Space
    A ``Dict`` of ``Box``/``MultiBinary`` (accepted by SB3's ``MultiInputPolicy``); positions are in
    the region's normalised coordinates (the region's longest side spans [-1, 1]):

    | key | shape | content |
    |---|---|---|
    | mean | (R, R, R) | posterior mean (Eq. 3.7) on the grid, clipped to [-10, 10] |
    | variance | (R, R, R) | posterior variance (Eq. 3.8) on the grid |
    | touches | (N, 3) | contact points so far, zero-padded; N = initial + budget |
    | touch_count | (1,) | number of valid rows in ``touches`` |
    | candidates | (K, 9) | per candidate (see :data:`CANDIDATE_FEATURES`) |
    | candidate_mask | (K,) | 1 for a distinct candidate, 0 for padding |

    The candidate features are: position (3), outward normal (3), posterior variance (Eq. 3.8),
    MI gain phi (Eq. 3.14) and surface variation gamma (Eq. 3.18). Candidates are K points of the
    estimated surface (marching-cubes vertices of the posterior mean's zero level set) chosen by
    farthest-point sampling, started at the surface point of highest posterior variance: evenly
    spread and deterministic.

    ## Rewards
    ``reward = reward_error + reward_travel`` with ``reward_error`` the decrease of the
    reconstruction error caused by the touch (``reward_metric``, default the Chamfer distance
    normalised by the object's bounding-box diagonal) and ``reward_travel = -travel_cost *
    travel`` (metres of fingertip travel). Both parts are in ``info``.

    ## Starting State
    ``reset`` picks the object (``object``: a name, a mesh path, or a list sampled with the env's
    ``np_random``), optionally randomises its yaw, position and scale, and performs the initial
    touches: ``initial_touches="axes"`` (default; approach lines through the region centre along
    +-x, +-y at mid height and -z from above, plus the bottom point under the top one at table
    height, Section 3.5.4) or ``"extremes"`` (the object's true extreme points along +-x, +-y, +-z,
    as in the thesis's simulations, Section 3.5.3).

    ## Episode End
    Terminates when ``touch_budget`` touches have been made (default 50). Truncation is left to the
    ``TimeLimit`` wrapper (``max_episode_steps`` = 50 for the registered id).
    ``info["is_success"]`` is True when the normalised Hausdorff distance is below
    ``success_threshold``.

    ## Arguments
    ``gymnasium.make("TactileExploration-v0", **kwargs)`` with

    | kwarg | default | meaning |
    |---|---|---|
    | object | "duck" | name, mesh path, or list of them |
    | object_size | None | largest extent (m); None: the object's default |
    | object_kwargs | None | extra arguments of ``make_object`` (e.g. ``{"up_axis": "y"}``) |
    | R | 32 | grid resolution per axis (41 reproduces the thesis) |
    | K | 128 | number of candidates |
    | action_type | "candidate" | "candidate" or "point" |
    | touch_model | "ray" | "ray" (mj_ray, fast) or "physics" (the arm executes the touch) |
    | touch_budget | 50 | touches per episode (after the initial ones) |
    | initial_touches | "axes" | "axes" or "extremes" |
    | sigma_0, sigma_l, noise_var | 1, 0.25, 0.05 | SE kernel (Eq. 3.4), normalised units |
    | prior_mean | "sphere" | GPIS prior mean (0.0 = thesis zero mean) |
    | contact_noise | 0.0 | std (m) of Gaussian noise on contact positions |
    | reward_metric | "chamfer_norm" | metric whose decrease is rewarded |
    | travel_cost | 0.0 | reward per metre of fingertip travel (subtracted) |
    | success_threshold | 0.05 | normalised Hausdorff for ``is_success`` |
    | randomize_pose | False | random yaw and +-2 cm position on the table |
    | scale_range | None | (lo, hi) multiplier of the object size, sampled per reset |
    | region_margin | 0.2 | margin of the region of interest (fraction of the object extent) |
    | render_mode | None | "rgb_array" |
    | render_size | (480, 360) | (width, height) of rendered frames |
    | render_camera | "closeup" | scene camera: "closeup" or "overview" |
    | blas_threads | 1 | BLAS threads inside reset/step (None: leave the process setting) |
    | scene_cache_size | 8 | MuJoCo scenes kept per env (one per object and scale) |

    ``blas_threads=1`` matters: a step does many small factorisations (K x K), and a threaded
    BLAS on a loaded machine (vector envs, parallel evaluation) was measured 100x slower on them.

    ## Version History
    * v0: initial release.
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
        prior_mean: float | Literal["sphere"] = "sphere",
        contact_noise: float = 0.0,
        reward_metric: str = "chamfer_norm",
        travel_cost: float = 0.0,
        success_threshold: float = 0.05,
        randomize_pose: bool = False,
        scale_range: tuple[float, float] | None = None,
        region_margin: float = 0.2,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 360),
        render_camera: str = "closeup",
        blas_threads: int | None = 1,
        scene_cache_size: int = 8,
    ) -> None:
        specs = [object] if isinstance(object, str) else list(object)
        if not specs or not all(isinstance(s, str) for s in specs):
            raise ValueError(
                f"object must be a name, a mesh path, or a list of them, got {object!r}"
            )
        self.object_specs = tuple(specs)
        if object_kwargs is not None and not isinstance(object_kwargs, dict):
            raise ValueError(f"object_kwargs must be a dict or None, got {object_kwargs!r}")
        self.object_kwargs = dict(object_kwargs or {})
        self.object_size = object_size
        # Fail early on unknown names, with the list of known ones.
        for s in self.object_specs:
            make_object(s, size=object_size, **self.object_kwargs)
        self.R = _int_at_least(R, "R", 8)
        self.K = _int_at_least(K, "K", 2)
        if action_type not in ("candidate", "point"):
            raise ValueError(f"action_type must be 'candidate' or 'point', got {action_type!r}")
        if touch_model not in ("ray", "physics"):
            raise ValueError(f"touch_model must be 'ray' or 'physics', got {touch_model!r}")
        if initial_touches not in ("axes", "extremes"):
            raise ValueError(
                f"initial_touches must be 'axes' or 'extremes', got {initial_touches!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got "
                f"{render_mode!r}"
            )
        self.action_type = action_type
        self.touch_model = touch_model
        self.touch_budget = _int_at_least(touch_budget, "touch_budget", 1)
        self.initial_touches = initial_touches
        self.config = EstimatorConfig(
            resolution=self.R,
            sigma_0=float(sigma_0),
            sigma_l=float(sigma_l),
            noise_var=float(noise_var),
            prior_mean=prior_mean,
        )
        self.config.kernel()  # validates the hyperparameters
        self.contact_noise = _float_at_least(contact_noise, "contact_noise", 0.0)
        allowed_metrics = ("chamfer_norm", "hausdorff_norm", "featured_hausdorff_norm", "chamfer")
        if reward_metric not in allowed_metrics:
            raise ValueError(
                f"reward_metric must be one of {allowed_metrics}, got {reward_metric!r}"
            )
        self.reward_metric = reward_metric
        self.travel_cost = _float_at_least(travel_cost, "travel_cost", 0.0)
        self.success_threshold = _float_at_least(success_threshold, "success_threshold", 0.0)
        self.randomize_pose = bool(randomize_pose)
        if scale_range is not None:
            lo, hi = (float(v) for v in scale_range)
            if not (0 < lo <= hi):
                raise ValueError(
                    f"scale_range must be (lo, hi) with 0 < lo <= hi, got {scale_range!r}"
                )
            scale_range = (lo, hi)
        self.scale_range = scale_range
        self.region_margin = _float_at_least(region_margin, "region_margin", 0.0)
        self.render_mode = render_mode
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.render_camera = render_camera
        if blas_threads is not None:
            blas_threads = _int_at_least(blas_threads, "blas_threads", 1)
        self.blas_threads = blas_threads
        self.scene_cache_size = _int_at_least(scene_cache_size, "scene_cache_size", 1)

        self.n_initial = 6
        self.max_touches = self.n_initial + self.touch_budget
        k, r, n = self.K, self.R, self.max_touches
        s0 = self.config.sigma_0**2
        phi_max = 0.5 * np.log((s0 + self.config.noise_var) / self.config.noise_var)
        feat_lo = np.array([-2, -2, -2, -1, -1, -1, 0, -phi_max, 0], dtype=np.float32)
        feat_hi = np.array([2, 2, 2, 1, 1, 1, s0, phi_max, 1], dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "mean": spaces.Box(-10.0, 10.0, (r, r, r), np.float32),
                "variance": spaces.Box(0.0, s0, (r, r, r), np.float32),
                "touches": spaces.Box(-2.0, 2.0, (n, 3), np.float32),
                "touch_count": spaces.Box(0.0, float(n), (1,), np.float32),
                "candidates": spaces.Box(
                    np.tile(feat_lo, (k, 1)), np.tile(feat_hi, (k, 1)), (k, 9), np.float32
                ),
                "candidate_mask": spaces.MultiBinary(k),
            }
        )
        if action_type == "candidate":
            self.action_space = spaces.Discrete(k)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)

        self._scenes: OrderedDict[tuple, Any] = OrderedDict()
        self._ep: _Episode | None = None
        self._executor: Any = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode: place the object, make the initial touches, build the posterior.

        ``options`` may override ``object`` (a name or path) for this episode, and give
        ``yaw`` (rad) and ``position_offset`` (m, (2,) on the table) explicitly.
        """
        super().reset(seed=seed)
        with _blas_limit(self.blas_threads):
            return self._reset(dict(options or {}))

    def _reset(self, options: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        rng = self.np_random
        spec = options.pop("object", None)
        if spec is None:
            spec = self.object_specs[int(rng.integers(len(self.object_specs)))]
        scale = 1.0
        if self.scale_range is not None:
            scale = float(rng.uniform(*self.scale_range))
        yaw, offset = 0.0, np.zeros(2)
        if self.randomize_pose:
            yaw = float(rng.uniform(0.0, 2 * np.pi))
            offset = rng.uniform(-0.02, 0.02, size=2)
        if "yaw" in options:
            yaw = float(options.pop("yaw"))
        if "position_offset" in options:
            offset = np.asarray(options.pop("position_offset"), dtype=np.float64).reshape(2)
        if options:
            raise ValueError(
                f"unknown reset option(s) {sorted(options)}; allowed: object, yaw, position_offset"
            )
        obj = self._make_object(spec, scale)
        scene, executor = self._scene_for(obj, spec, scale)
        pose = _yaw_pose(yaw, _default_object_position() + np.array([*offset, 0.0]))
        set_object_pose(scene, pose)
        self._executor = executor

        reference = ReferenceSurface(_transform(obj.reference_points, pose))
        lo, hi = _world_bounds(obj, pose)
        margin = self.region_margin * float(np.max(hi - lo))
        region = Region(lo - margin, hi + margin)
        estimator = ShapeEstimator(region, self.config, interior_anchor=0.5 * (lo + hi))
        grid_world = region.to_world(estimator.posterior.grid.points)
        occupancy = obj.contains(_inverse_transform(grid_world, pose)).reshape(
            estimator.posterior.grid.shape
        )
        self._ep = _Episode(
            obj=obj,
            pose=pose,
            region=region,
            estimator=estimator,
            reference=reference,
            occupancy=occupancy,
            metrics={},
        )
        init_info = self._initial_touches(obj, pose, region)
        self._refresh()
        info = self._info(step=None)
        info["initial_contacts"] = init_info
        return self._obs(), info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Touch the chosen target once, update the GPIS, and score the new estimate."""
        if self._ep is None:
            raise RuntimeError("call reset() before step()")
        with _blas_limit(self.blas_threads):
            return self._step(action)

    def _step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        ep = self._ep
        masked = False
        if self.action_type == "candidate":
            k = _discrete_action(action, self.K)
            masked = not bool(ep.cand_mask[k])
            target, normal = ep.cand_points[k], ep.cand_normals[k]
        else:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise ValueError(f"point action must be 3 finite numbers, got {action!r}")
            if np.any(np.abs(a) > 1.0 + 1e-6):
                raise ValueError(f"point action must lie in [-1, 1]^3, got {a.tolist()}")
            target, normal = self._project_to_surface(ep.region.to_world(a))
        before = ep.metrics[self.reward_metric]
        result = self._touch(target, -normal)
        ep.touches_taken += 1
        self._refresh()
        after = ep.metrics[self.reward_metric]
        travel = float(result["travel"])
        reward_error = float(before - after)
        reward_travel = -self.travel_cost * travel
        reward = reward_error + reward_travel
        terminated = ep.touches_taken >= self.touch_budget
        info = self._info(step=result)
        info.update(
            reward_error=reward_error,
            reward_travel=reward_travel,
            masked_action=masked,
            target=target.copy(),
        )
        return self._obs(), float(reward), bool(terminated), False, info

    def render(self) -> np.ndarray | None:
        """The MuJoCo scene (``rgb_array``) with the contacts as red and the next candidates as
        small blue markers."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        if self._ep is None:
            raise RuntimeError("call reset() before render()")
        scene = self._executor.scene
        scene.set_markers(self._ep.estimator.touches, radius=0.004)
        w, h = self.render_size
        return scene.render(w, h, camera=self.render_camera)

    def close(self) -> None:
        """Release the renderers and MuJoCo scenes."""
        for scene, _ in self._scenes.values():
            scene.close()
        self._scenes.clear()
        self._executor = None

    def action_masks(self) -> np.ndarray:
        """Valid-candidate mask for ``sb3_contrib.MaskablePPO`` (``action_type="candidate"``)."""
        if self._ep is None or self._ep.cand_mask is None:
            return np.ones(self.K, dtype=bool)
        return self._ep.cand_mask.astype(bool)

    # ------------------------------------------------------------------ public helpers
    @property
    def estimator(self) -> ShapeEstimator:
        """The episode's :class:`~tactile_envs.estimation.ShapeEstimator` (GPIS state)."""
        if self._ep is None:
            raise RuntimeError("call reset() first")
        return self._ep.estimator

    @property
    def region(self) -> Region:
        """The episode's region of interest (world coordinates)."""
        if self._ep is None:
            raise RuntimeError("call reset() first")
        return self._ep.region

    @property
    def reference_points(self) -> np.ndarray:
        """Ground-truth surface points of the current object in world coordinates."""
        if self._ep is None:
            raise RuntimeError("call reset() first")
        return self._ep.reference.points

    @property
    def current_object(self) -> ShapeObject:
        """The object of the current episode (in its resting frame)."""
        if self._ep is None:
            raise RuntimeError("call reset() first")
        return self._ep.obj

    def candidate_targets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World positions, outward normals and mask of the current K candidates."""
        if self._ep is None:
            raise RuntimeError("call reset() first")
        ep = self._ep
        return ep.cand_points.copy(), ep.cand_normals.copy(), ep.cand_mask.copy()

    def evaluate(self, estimator: ShapeEstimator) -> dict[str, float]:
        """Metrics of any estimator (e.g. a look-ahead copy) against the current ground truth."""
        ep = self._ep
        if ep is None:
            raise RuntimeError("call reset() first")
        return estimator.metrics(ep.reference, reference_occupancy=ep.occupancy)

    def simulate_touch(self, target: np.ndarray, direction: np.ndarray) -> dict[str, Any]:
        """The contact a touch would give (ray model, no state change): for look-ahead oracles."""
        return self._line_contact(np.asarray(target, float), np.asarray(direction, float), "ray")

    def save_reconstruction(self, path: str) -> str:
        """Save a PNG of the estimated surface beside the ground truth, contacts marked."""
        from tactile_envs.viz import save_reconstruction_png

        if self._ep is None:
            raise RuntimeError("call reset() first")
        ep = self._ep
        return save_reconstruction_png(
            path,
            ep.estimator,
            ep.reference.points,
            title=f"{ep.obj.name}: {ep.estimator.n_touches} contacts, "
            f"Hausdorff {ep.metrics['hausdorff_norm']:.3f} (norm.)",
        )

    # ------------------------------------------------------------------ internals
    def _make_object(self, spec: str, scale: float) -> ShapeObject:
        base = make_object(spec, size=self.object_size, **self.object_kwargs)
        if scale == 1.0:
            return base
        return make_object(spec, size=float(base.extent.max()) * scale, **self.object_kwargs)

    def _scene_for(self, obj: ShapeObject, spec: str, scale: float) -> tuple[Any, Any]:
        from tactile_envs.sim import TouchExecutor, build_scene

        key = (spec, self.object_size, round(scale, 6))
        if key in self._scenes:
            self._scenes.move_to_end(key)
            return self._scenes[key]
        scene = build_scene(obj)
        executor = TouchExecutor(scene, mode=self.touch_model, noise_std=self.contact_noise)
        self._scenes[key] = (scene, executor)
        while len(self._scenes) > self.scene_cache_size:
            _, (old, _) = self._scenes.popitem(last=False)
            old.close()
        return scene, executor

    def _initial_touches(self, obj: ShapeObject, pose: np.ndarray, region: Region) -> list[dict]:
        est = self._ep.estimator
        out = []
        if self.initial_touches == "extremes":
            for p in _transform(obj.extreme_points(), pose):
                est.add_touch(p)
                out.append({"status": "given", "point": p})
            return out
        lo, hi = _world_bounds(obj, pose)
        c = 0.5 * (lo + hi)
        top = self._touch(np.array([c[0], c[1], hi[2]]), np.array([0.0, 0.0, -1.0]))
        out.append(top)
        mid_z = 0.5 * (lo[2] + (top["point"][2] if top["status"] == "contact" else hi[2]))
        for axis in (0, 1):
            for sign in (1.0, -1.0):
                u = np.zeros(3)
                u[axis] = -sign
                p = np.array([c[0], c[1], mid_z])
                out.append(self._touch(p, u))
        # Section 3.5.4: the bottom point under the top one, at table height (it stands there).
        xy = top["point"][:2] if top["status"] == "contact" else c[:2]
        bottom = np.array([xy[0], xy[1], lo[2]])
        est.add_touch(bottom)
        out.append({"status": "given", "point": bottom})
        return out

    def _line_contact(self, target: np.ndarray, u: np.ndarray, mode: str | None = None) -> dict:
        """Touch along the line through ``target`` in direction ``u``, from the region boundary."""
        ep = self._ep
        u = u / max(float(np.linalg.norm(u)), 1e-12)
        t_in, t_out = _line_box(target, u, ep.region.lo, ep.region.hi)
        standoff = max(-t_in, 1e-3)
        # A target on (or beyond) the far face of the region still gets a short line past it.
        max_travel = standoff + max(t_out, 1e-3)
        executor = self._executor
        if mode == "ray" and executor.mode != "ray":
            from tactile_envs.sim import TouchExecutor

            executor = TouchExecutor(executor.scene, mode="ray")
        # Every approach starts on the region boundary: free space by construction.
        res = executor.touch(
            target, u, rng=self.np_random, standoff=standoff, max_travel=max_travel
        )
        start = target - standoff * u
        return {
            "status": res.status,
            "point": np.asarray(res.point, dtype=np.float64) if res.status == "contact" else None,
            "normal": None if res.normal is None else np.asarray(res.normal, dtype=np.float64),
            "force": float(res.force),
            "pad": res.pad,
            "cell": res.cell,
            "travel": float(res.travel),
            "start": start,
            "end": start + max_travel * u,
        }

    def _touch(self, target: np.ndarray, u: np.ndarray) -> dict:
        res = self._line_contact(target, u)
        est = self._ep.estimator
        if res["status"] == "contact":
            est.add_touch(res["point"], free_space=res["start"])
        elif res["status"] == "miss":
            # The whole line is free space: the target itself and the line's midpoint.
            est.add_free_space(np.stack([target, 0.5 * (res["start"] + res["end"])]))
        return res

    def _project_to_surface(self, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        est = self._ep.estimator
        pts = est.surface_points
        if len(pts) == 0:
            c = self._ep.region.centre
            n = point - c
            norm = float(np.linalg.norm(n))
            return point, (n / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0]))
        i = int(np.argmin(np.sum((pts - point) ** 2, axis=1)))
        return pts[i].copy(), est.surface_normals[i].copy()

    def _refresh(self) -> None:
        """Recompute the metrics and the candidate set after the posterior changed."""
        ep = self._ep
        est = ep.estimator
        ep.metrics = self.evaluate(est)
        idx = est.candidate_indices(self.K)
        if len(idx) == 0:
            # No zero level set: fall back to points on a sphere around the region centre.
            dirs = _fibonacci_sphere(self.K)
            radius = 0.25 * float(np.max(ep.region.hi - ep.region.lo))
            pts = ep.region.centre + radius * dirs
            normals = dirs
            mask = np.ones(self.K, dtype=np.int8)
        else:
            n_valid = len(idx)
            reps = np.resize(idx, self.K)  # pad by repeating the valid candidates
            pts = est.surface_points[reps]
            normals = est.surface_normals[reps]
            mask = np.zeros(self.K, dtype=np.int8)
            mask[:n_valid] = 1
        feats = est.candidate_features(pts[: int(mask.sum())])
        m = int(mask.sum())
        table = np.zeros((self.K, 9), dtype=np.float64)
        table[:, :3] = ep.region.to_normalised(pts)
        table[:, 3:6] = normals
        table[:m, 6] = feats["variance"]
        table[:m, 7] = feats["mi_gain"]
        table[:m, 8] = feats["surface_variation"]
        table[m:] = table[np.arange(m, self.K) % max(m, 1)] if m else table[m:]
        ep.cand_points, ep.cand_normals, ep.cand_mask = pts, normals, mask
        space = self.observation_space["candidates"]
        ep.cand_features = np.clip(table, space.low, space.high).astype(np.float32)

    def _obs(self) -> dict[str, np.ndarray]:
        ep = self._ep
        est = ep.estimator
        touches = np.zeros((self.max_touches, 3), dtype=np.float32)
        t = est.touches[-self.max_touches :]
        touches[: len(t)] = ep.region.to_normalised(t) if len(t) else touches[:0]
        s0 = self.config.sigma_0**2
        return {
            "mean": np.clip(est.mean_grid(), -10.0, 10.0).astype(np.float32),
            "variance": np.clip(est.variance_grid(), 0.0, s0).astype(np.float32),
            "touches": np.clip(touches, -2.0, 2.0),
            "touch_count": np.array([len(t)], dtype=np.float32),
            "candidates": ep.cand_features.copy(),
            "candidate_mask": ep.cand_mask.copy(),
        }

    def _info(self, step: dict | None) -> dict[str, Any]:
        ep = self._ep
        est = ep.estimator
        info: dict[str, Any] = {k: float(v) for k, v in ep.metrics.items()}
        info.update(
            object=ep.obj.name,
            n_touches=int(est.n_touches),
            touches_taken=int(ep.touches_taken),
            nu=float(est.mean_variance()),
            alpha=float(est.alpha()),
            is_success=bool(ep.metrics["hausdorff_norm"] < self.success_threshold),
        )
        if step is not None:
            contact = step["point"] if step["point"] is not None else np.full(3, np.nan)
            info.update(
                contact_point=np.asarray(contact, dtype=np.float64),
                miss=step["status"] == "miss",
                unreachable=step["status"] == "unreachable",
                travel=float(step["travel"]),
                pad=step["pad"],
            )
        return info

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        # MuJoCo scenes and renderers are rebuilt lazily after unpickling.
        state["_scenes"] = OrderedDict()
        state["_executor"] = None
        state["_pickled_scene_key"] = None
        if self._ep is not None:
            state["_pickled_scene_key"] = next(reversed(self._scenes), None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        key = state.pop("_pickled_scene_key", None)
        self.__dict__.update(state)
        if self._ep is not None and key is not None:
            spec, _, scale = key
            scene, executor = self._scene_for(self._ep.obj, spec, scale)
            set_object_pose(scene, self._ep.pose)
            self._executor = executor


# ---------------------------------------------------------------------- small helpers
_BLAS_CONTROLLER: Any = None


def _blas_limit(threads: int | None) -> Any:
    """Context limiting BLAS threads (a cached threadpoolctl controller: ~30 us per use)."""
    global _BLAS_CONTROLLER
    if threads is None:
        return contextlib.nullcontext()
    if _BLAS_CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _BLAS_CONTROLLER = ThreadpoolController()
    return _BLAS_CONTROLLER.limit(limits=threads, user_api="blas")


def _int_at_least(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _float_at_least(value: Any, name: str, minimum: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number >= {minimum}, got {value!r}") from None
    if not np.isfinite(v) or v < minimum:
        raise ValueError(f"{name} must be a finite number >= {minimum}, got {value!r}")
    return v


def _discrete_action(action: Any, k: int) -> int:
    a = np.asarray(action)
    if a.size != 1 or not np.issubdtype(a.dtype, np.number):
        raise ValueError(f"candidate action must be one integer in [0, {k}), got {action!r}")
    v = a.reshape(()).item()
    if isinstance(v, float) and (not np.isfinite(v) or v != int(v)):
        raise ValueError(f"candidate action must be an integer in [0, {k}), got {action!r}")
    v = int(v)
    if not 0 <= v < k:
        raise ValueError(f"candidate action must be in [0, {k}), got {v}")
    return v


def _yaw_pose(yaw: float, position: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    pose = np.eye(4)
    pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    pose[:3, 3] = position
    return pose


def _transform(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    return np.asarray(points, dtype=np.float64) @ pose[:3, :3].T + pose[:3, 3]


def _inverse_transform(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    return (np.asarray(points, dtype=np.float64) - pose[:3, 3]) @ pose[:3, :3]


def _world_bounds(obj: ShapeObject, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = _transform(obj.mesh.vertices, pose)
    return v.min(axis=0), v.max(axis=0)


def _line_box(p: np.ndarray, u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """Parameters ``t_in <= t_out`` where the line ``p + t u`` enters and leaves the box."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - p) / u
        t2 = (hi - p) / u
    tmin = np.where(np.abs(u) > 1e-12, np.minimum(t1, t2), -np.inf)
    tmax = np.where(np.abs(u) > 1e-12, np.maximum(t1, t2), np.inf)
    return float(np.max(tmin)), float(np.min(tmax))


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)


def _default_object_position() -> np.ndarray:
    """Default object position (where the arm reaches the object's top and four sides)."""
    from tactile_envs.sim import DEFAULT_OBJECT_POSITION

    return np.asarray(DEFAULT_OBJECT_POSITION, dtype=np.float64)


def set_object_pose(scene: Any, pose: np.ndarray) -> None:
    """Move the scene's (static) object to ``pose`` without recompiling."""
    scene.set_object_pose(pose)
