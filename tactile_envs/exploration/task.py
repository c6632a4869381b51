"""One tactile exploration episode, free of physics: the thesis's loop of Table 3.2, steps 3-9.

:class:`ExplorationTask` owns everything an episode knows about one object: the region of
interest ``Upsilon`` (Section 3.2.1), the GPIS shape estimate (:class:`ShapeEstimator`), the ground
truth used only for scoring (reference surface points and the true inside-mask on the grid), the
initial touches (Section 3.5.3/3.5.4), the candidate set of the next decision, and the metrics
(Hausdorff Eq. 3.35, Chamfer, featured Hausdorff, F-score, IoU). Touches are executed elsewhere
(a MuJoCo touch executor, a ray caster, a robot): the task says which approach line to try
(:meth:`line_for_candidate`, :meth:`line_for_point`) and :meth:`apply` is the one place where the
outcome of a touch becomes evidence:

==============  ==========================================================================
outcome         evidence
==============  ==========================================================================
contact         ``f(contact) = 0``; the start of the approach line is free space (``f > 0``)
repeat          a contact within ``repeat_radius`` of an earlier one: the same evidence, and
                the target is excluded from later candidate sets (it teaches nothing new)
miss            the whole line is free space: its target and midpoint get ``f > 0``
unreachable     no evidence (the arm could not get there); the target is excluded
==============  ==========================================================================

Two settings (:class:`TaskSettings`) make a contact say more, separately or together:

* ``contact_normals=True``: the touch's measured normal (``result.normal``: the true surface
  normal at a ray hit, the contact frame in physics mode) becomes a gradient observation,
  ``grad f(contact) = s n`` (``n`` the unit outward normal in normalised coordinates, ``s`` the
  slope :attr:`TaskSettings.gradient_scale`), optionally tilted by ``normal_noise_deg`` of angular
  noise drawn from the ``rng`` passed to :meth:`ExplorationTask.apply`. A missing, non-finite or
  zero-length normal raises ``ValueError``; one pointing into the object (``dot(n, direction) >
  0``) is flipped (:func:`~tactile_envs.exploration.evidence.measured_normal`).
* ``approach_evidence="segment"``: points along the free part of the approach, every
  ``segment_spacing`` (default ``2 sigma_l``) back from the contact, are exterior observations with
  the value ``min(s d, 1)``, ``d`` their normalised distance to the contact along the line and
  ``s`` the ``gradient_scale`` (a label that rises with the slope the normals observe, capped at
  the exterior anchors' +1). Misses are unchanged.

Excluded targets take every estimated-surface point within ``exclusion_radius`` out of the later
candidate pools (:func:`~tactile_envs.exploration.candidates.build_candidates`), so no policy can
choose the same dead end twice, and the outcome of the last touch is part of what the next
decision sees (:attr:`last_outcome`).

:meth:`copy` gives an independent episode for look-ahead (the posterior is copied, the ground truth
shared): ``task.copy().apply(line, simulated)`` is exactly what the real touch would do, which is
how :class:`policies.GreedyOracle` bounds the env it runs in. Metrics and candidates are computed
lazily, once per change, so a look-ahead that reads only the metrics never builds a candidate set.

Coordinates: world (metres) unless a name says ``normalised`` (the region's normalised frame, its
longest side spanning [-1, 1], in which the GPIS works).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np

from ..estimation import EstimatorConfig, ReferenceSurface, ShapeEstimator
from ..gpis import Region
from ..objects import ShapeObject
from ..validation import check_choice, positive_float, positive_int
from .candidates import CandidateSet, build_candidates
from .evidence import (
    APPROACH_EVIDENCE,
    check_normal_noise_deg,
    measured_normal,
    perturb_normal,
    segment_points,
)
from .lines import ApproachLine, approach_line

__all__ = [
    "INITIAL_PROTOCOLS",
    "TOUCH_OUTCOMES",
    "ExplorationTask",
    "TaskSettings",
    "TouchLike",
    "transform_points",
    "yaw_pose",
]

#: Outcomes of a touch as :meth:`ExplorationTask.apply` classifies them (one-hot in
#: ``obs["last_touch"]`` of ``TactileExploration-v0``).
TOUCH_OUTCOMES: tuple[str, ...] = ("contact", "repeat", "miss", "unreachable")
#: Initial-touch protocols: ``"axes"`` (what a robot can do) and ``"extremes"`` (the thesis's
#: simulations, which give the true extreme points).
INITIAL_PROTOCOLS: tuple[str, ...] = ("axes", "extremes")


class TouchLike(Protocol):
    """What :meth:`ExplorationTask.apply` reads of a touch result (e.g. the sim's TouchResult)."""

    status: str  # "contact", "miss" or "unreachable"
    point: np.ndarray | None  # world contact point when status == "contact"
    # With contact_normals=True also: normal, the outward unit normal at the contact (world).


def yaw_pose(yaw: float, position: np.ndarray) -> np.ndarray:
    """(4, 4) pose: a rotation by ``yaw`` about the world z axis, then a translation."""
    c, s = np.cos(yaw), np.sin(yaw)
    pose = np.eye(4)
    pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    pose[:3, 3] = position
    return pose


def transform_points(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``points`` (n, 3) in the object's frame mapped to the world by ``pose`` (4, 4)."""
    return np.asarray(points, dtype=np.float64) @ pose[:3, :3].T + pose[:3, 3]


def _inverse_transform(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    return (np.asarray(points, dtype=np.float64) - pose[:3, 3]) @ pose[:3, :3]


@dataclass(frozen=True)
class TaskSettings:
    """How an :class:`ExplorationTask` runs its episodes (checked when made).

    Attributes
    ----------
    n_candidates:
        ``K``, candidates per decision.
    region_margin:
        Margin of the region of interest around the object's bounding box, as a fraction of its
        largest extent (the region is known to the robot; the object inside it is not).
    repeat_radius:
        A contact closer than this to an earlier contact (normalised units) is a *repeat*.
        ``None``: ``0.1 sigma_l``.
    exclusion_radius:
        Surface points closer than this to an excluded target (normalised units) leave later
        candidate pools. ``None``: ``0.5 sigma_l``, about half the spacing of 128 candidates on
        an object of the region's size.
    contact_normals:
        Also condition on each contact's measured normal (a gradient observation).
    normal_noise_deg:
        Angular noise of the measured normal (degrees, in [0, 90)): the true normal tilted by
        ``|N(0, normal_noise_deg)|`` towards a random tangent direction.
    gradient_scale:
        Slope ``s`` of the observed gradient, ``grad f = s n`` (normalised units). ``None``: one
        over the region margin in normalised units (3.5 at ``region_margin=0.2``): the exterior
        anchors and line starts (``f = +1``) lie about one margin outside the surface, so that
        is the slope the value observations already imply (clipped to [1, 10]; measured: a unit
        slope, the sphere prior's, made the estimates worse than point touches).
    normal_noise_var:
        Noise variance of each gradient component. ``None``: ``s^2 (0.01 +
        sin^2(normal_noise_deg))`` (a floor for what an SE GP cannot represent, plus the sensor's
        angular error).
    approach_evidence:
        ``"miss"`` (the thesis: free space from a missed line and each line's start) or
        ``"segment"`` (also points along the free part of every approach that made contact).
    segment_spacing:
        Spacing (normalised units) of the ``"segment"`` points. ``None``: ``2 sigma_l`` (measured
        better than ``sigma_l``).
    region:
        The region of interest ``(lo, hi)`` (world, metres) when the robot knows a workspace box
        rather than the object's box: the touches, the grid and the candidates stay inside it and
        ``region_margin`` only sets the gradient slope (as for an object box that fills the region
        but for the margin). ``None``: the object's bounding box plus ``region_margin`` (the
        thesis's setting).
    metric_points:
        Score :attr:`ExplorationTask.metrics` on this many of the reference points, a fixed
        sample (:meth:`ReferenceSurface.subsample`, seed 0, the same for every episode of an
        object) instead of all of them: cheaper metrics (an env's reward and ``info``), which
        then estimate the full ones (``ExplorationTask.evaluate`` and :attr:`reference` stay
        full). ``None``: every reference point.
    """

    n_candidates: int = 128
    region_margin: float = 0.2
    repeat_radius: float | None = None
    exclusion_radius: float | None = None
    contact_normals: bool = False
    normal_noise_deg: float = 0.0
    gradient_scale: float | None = None
    normal_noise_var: float | None = None
    approach_evidence: Literal["miss", "segment"] = "miss"
    segment_spacing: float | None = None
    metric_points: int | None = None
    region: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    def __post_init__(self) -> None:
        if self.region is not None:
            try:
                lo, hi = (np.asarray(v, dtype=float).reshape(3) for v in self.region)
            except (TypeError, ValueError):
                raise ValueError(
                    f"region must be (lo, hi), two points of 3 metres, got {self.region!r}"
                ) from None
            if not (np.all(np.isfinite([*lo, *hi])) and np.all(hi > lo)):
                raise ValueError(
                    f"region must have finite corners with hi > lo, got {self.region!r}"
                )
            object.__setattr__(self, "region", (tuple(lo.tolist()), tuple(hi.tolist())))
        positive_int(self.n_candidates, "K", minimum=2)
        positive_float(self.region_margin, "region_margin", allow_zero=True)
        for name in ("repeat_radius", "exclusion_radius"):
            if getattr(self, name) is not None:
                positive_float(getattr(self, name), name, allow_zero=True)
        if not isinstance(self.contact_normals, (bool, np.bool_)):
            raise TypeError(f"contact_normals must be True or False, got {self.contact_normals!r}")
        check_normal_noise_deg(self.normal_noise_deg)
        for name in ("gradient_scale", "normal_noise_var", "segment_spacing"):
            if getattr(self, name) is not None:
                positive_float(getattr(self, name), name)
        check_choice(self.approach_evidence, "approach_evidence", APPROACH_EVIDENCE)
        if self.metric_points is not None:
            positive_int(self.metric_points, "metric_points", minimum=16)


class ExplorationTask:
    """One episode of tactile shape estimation of ``obj`` placed at ``pose``.

    Parameters
    ----------
    obj:
        The object (its resting frame: z up, standing on z = 0).
    pose:
        (4, 4) world pose of the object's resting frame.
    config:
        GPIS hyperparameters and grid resolution (:class:`EstimatorConfig`).
    settings:
        :class:`TaskSettings` (candidates per decision, region margin, repeat and exclusion
        radii).
    """

    def __init__(
        self,
        obj: ShapeObject,
        pose: np.ndarray,
        config: EstimatorConfig,
        settings: TaskSettings | None = None,
    ) -> None:
        settings = TaskSettings() if settings is None else settings
        self.obj = obj
        self.pose = np.asarray(pose, dtype=np.float64)
        self.n_candidates = int(settings.n_candidates)
        self.repeat_radius = settings.repeat_radius
        if self.repeat_radius is None:
            self.repeat_radius = 0.1 * config.sigma_l
        self.exclusion_radius = settings.exclusion_radius
        if self.exclusion_radius is None:
            self.exclusion_radius = 0.5 * config.sigma_l
        self.contact_normals = bool(settings.contact_normals)
        self.normal_noise_deg = float(settings.normal_noise_deg)
        self.approach_evidence = settings.approach_evidence
        self.segment_spacing = settings.segment_spacing
        if self.segment_spacing is None:
            self.segment_spacing = 2.0 * float(config.sigma_l)
        self.last_normal: np.ndarray | None = None  # measured normal of the last contact (world)
        verts = transform_points(obj.mesh.vertices, self.pose)
        self.bounds = (verts.min(axis=0), verts.max(axis=0))
        if settings.region is None:
            lo, hi = self.bounds
            margin = float(settings.region_margin) * float(np.max(hi - lo))
            region = Region(lo - margin, hi + margin)
        else:  # a known workspace box: nothing of the object's own box
            region = Region(*(np.asarray(v, dtype=float) for v in settings.region))
            lo, hi = region.lo, region.hi
            m = float(settings.region_margin)
            margin = m * float(np.max(hi - lo)) / (1.0 + 2.0 * m)
        self.estimator = ShapeEstimator(
            region, config, interior_anchor=0.5 * (lo + hi), region_margin=settings.region_margin
        )
        self.gradient_scale = settings.gradient_scale
        if self.gradient_scale is None:
            self.gradient_scale = float(np.clip(1.0 / max(margin * region.scale, 1e-9), 1.0, 10.0))
        self.estimator.posterior.gradient_scale = float(self.gradient_scale)
        self.normal_noise_var = settings.normal_noise_var
        if self.normal_noise_var is None:
            sin2 = float(np.sin(np.deg2rad(self.normal_noise_deg))) ** 2
            self.normal_noise_var = self.gradient_scale**2 * (0.01 + sin2)
        # gamma is pose-invariant: the object computes it once for all its episodes.
        self.reference = ReferenceSurface(
            transform_points(obj.reference_points, self.pose), gamma=obj.reference_gamma
        )
        self.metric_reference = self.reference
        if settings.metric_points is not None:
            self.metric_reference = self.reference.subsample(settings.metric_points, seed=0)
        grid = self.estimator.grid_points()
        self.occupancy = obj.contains(_inverse_transform(grid, self.pose)).reshape(
            self.estimator.grid_shape
        )
        self.touches_taken = 0
        self.initial_contacts = 0  # contacts made by the initial touches
        self.last_outcome: str | None = None
        self._excluded: list[np.ndarray] = []  # normalised targets
        self._clear_cache()

    # ------------------------------------------------------------------ state
    @property
    def region(self) -> Region:
        """The region of interest (world coordinates)."""
        return self.estimator.region

    @property
    def excluded_targets(self) -> np.ndarray:
        """Targets excluded from later candidate sets, world coordinates (n, 3)."""
        pts = np.array(self._excluded).reshape(-1, 3)
        return self.region.to_world(pts) if len(pts) else pts

    @property
    def candidates(self) -> CandidateSet:
        """The K candidates of the next decision (built once per change)."""
        if self._candidates is None:
            self._candidates = build_candidates(
                self.estimator,
                self.n_candidates,
                excluded=np.array(self._excluded).reshape(-1, 3),
                exclusion_radius=self.exclusion_radius,
            )
        return self._candidates

    def mean_grid(self) -> np.ndarray:
        """Posterior mean on the R^3 grid (Eq. 3.7); one array per change, do not modify."""
        if self._mean is None:
            self._mean = self.estimator.mean_grid()
        return self._mean

    @property
    def metrics(self) -> dict[str, float]:
        """Reconstruction errors of the current estimate against the ground truth (on
        ``metric_points`` of the reference points when :class:`TaskSettings` gives them)."""
        if self._metrics is None:
            occupancy = (self.occupancy, self.mean_grid() < 0.0)
            reference = getattr(self, "metric_reference", self.reference)
            self._metrics = reference.metrics(self.estimator.surface_points, occupancy)
        return self._metrics

    def evaluate(self, estimator: ShapeEstimator) -> dict[str, float]:
        """Metrics of any estimator on this task's grid (e.g. one a user built) vs the truth."""
        return estimator.metrics(self.reference, reference_occupancy=self.occupancy)

    def surface_calibration(self, k: float = 2.0) -> float:
        """Share of the true surface's points where the posterior mean lies within ``k``
        posterior standard deviations (latent, Eq. 3.8) of zero: how often the GPIS's variance
        covers the error of its estimate (the metric reference points; the truth is read here,
        for scoring only)."""
        pts = self.region.to_normalised(self.metric_reference.points)
        mean, var = self.estimator.posterior.predict(pts)
        return float(np.mean(np.abs(mean) <= float(k) * np.sqrt(np.maximum(var, 0.0))))

    def estimated_mesh(self) -> Any:
        """The current estimate (Eq. 3.9) as a ``trimesh.Trimesh`` in world coordinates (metres).

        The vertices, outward vertex normals and faces of the estimator's level set
        (:attr:`ShapeEstimator.surface`, the components its ``surface_keep`` keeps), faces wound
        counter-clockwise seen from outside; ``mesh.export("estimate.ply")`` (or ``.glb``) writes
        it. Marching cubes closes the surface wherever the kept inside region stays off the
        boundary of the grid (the region of interest), so the mesh is then watertight. Where a
        kept region reaches that boundary, the mean is padded by one outside layer and the surface
        extracted again with its vertices clamped onto the region's box: the mesh is capped
        there, closed and inside the region. No estimated surface: an empty mesh.
        """
        from ..gpis import EstimatedSurface, RegularGrid, estimate_surface

        est = self.estimator
        surface = est.surface
        mesh = surface.to_world(self.region).to_trimesh()
        if surface.is_empty or mesh.is_watertight:
            return mesh
        grid, post = est.posterior.grid, est.posterior
        field = np.asarray(self.mean_grid(), dtype=np.float64)
        padded = np.pad(field, 1, constant_values=max(float(field.max()), surface.level + 1.0))
        step = grid.spacing
        outer = RegularGrid(grid.lo - step, grid.hi + step, tuple(np.add(grid.shape, 2)))
        capped = estimate_surface(
            padded,
            outer,
            level=surface.level,
            keep=est.config.surface_keep,
            interior_points=post.interior_points,
            contact_points=post.contact_points,
        )
        verts = np.clip(capped.vertices, grid.lo, grid.hi)
        capped = EstimatedSurface(verts, capped.normals, capped.faces, capped.level)
        return capped.to_world(self.region).to_trimesh()

    def observation(self, max_touches: int, max_variance: float) -> dict[str, np.ndarray]:
        """The episode as ``TactileExploration-v0``'s observation dict (its docstring's table).

        ``touches`` and ``touch_normals`` hold the last ``max_touches`` touches (normalised
        coordinates, zero-padded); the grid mean is clipped to [-10, 10], the variance to
        [0, ``max_variance``].
        """
        est = self.estimator
        cand = self.candidates
        touches = np.zeros((max_touches, 3), dtype=np.float32)
        t = est.touches[-max_touches:]
        touches[: len(t)] = self.region.to_normalised(t) if len(t) else touches[:0]
        normals = np.zeros_like(touches)
        normals[: len(t)] = est.touch_normals[-max_touches:]
        last = np.zeros(len(TOUCH_OUTCOMES), dtype=np.int8)
        if self.last_outcome is not None:
            last[TOUCH_OUTCOMES.index(self.last_outcome)] = 1
        return {
            "mean": np.clip(self.mean_grid(), -10.0, 10.0).astype(np.float32),
            "variance": np.clip(est.variance_grid(), 0.0, max_variance).astype(np.float32),
            "touches": np.clip(touches, -2.0, 2.0),
            "touch_count": np.array([len(t)], dtype=np.float32),
            "touch_normals": np.clip(normals, -1.0, 1.0),
            "candidates": cand.table.copy(),
            "candidate_mask": cand.mask.copy(),
            "last_touch": last,
        }

    def summary(self) -> dict[str, Any]:
        """The metrics plus the episode's counters (an env's ``info``)."""
        est = self.estimator
        info: dict[str, Any] = {k: float(v) for k, v in self.metrics.items()}
        info.update(
            object=self.obj.name,
            n_touches=int(est.n_touches),
            touches_taken=int(self.touches_taken),
            nu=float(est.mean_variance()),
            alpha=float(est.alpha()),
        )
        return info

    # ------------------------------------------------------------------ touches
    def line_for_candidate(self, k: int) -> ApproachLine:
        """The approach to candidate ``k``: along its inward normal, from the region boundary."""
        cand = self.candidates
        return approach_line(self.region, cand.points[k], -cand.normals[k])

    def line_for_point(self, point_normalised: np.ndarray) -> ApproachLine:
        """The approach to the estimated-surface point nearest ``point_normalised``.

        The target is projected to the nearest estimated-surface point and approached along that
        point's inward normal (Section 3.3.3); without any estimated surface, along the line
        towards the region centre.
        """
        point = self.region.to_world(np.asarray(point_normalised, dtype=np.float64))
        est = self.estimator
        pts = est.surface_points
        if len(pts) == 0:
            n = point - self.region.centre
            norm = float(np.linalg.norm(n))
            normal = n / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
            return approach_line(self.region, point, -normal)
        i = int(np.argmin(np.sum((pts - point) ** 2, axis=1)))
        return approach_line(self.region, pts[i], -est.surface_normals[i])

    def line(self, target: np.ndarray, direction: np.ndarray) -> ApproachLine:
        """The approach through ``target`` (world) along ``direction``."""
        return approach_line(self.region, target, direction)

    def apply(
        self,
        line: ApproachLine,
        result: TouchLike,
        *,
        count: bool = True,
        rng: np.random.Generator | None = None,
    ) -> str:
        """Turn the outcome of a touch along ``line`` into evidence (the table above).

        Returns the outcome (one of :data:`TOUCH_OUTCOMES`). ``count=False`` leaves
        :attr:`touches_taken` alone (initial touches). ``rng`` draws the angular noise of the
        measured normal (``normal_noise_deg > 0``); without it (a look-ahead) the normal is used
        as the touch reports it.
        """
        est = self.estimator
        status = result.status
        self.last_normal = None
        if status == "contact":
            point = np.asarray(result.point, dtype=np.float64)
            outcome = "repeat" if self._is_repeat(point) else "contact"
            normal = None
            if self.contact_normals:
                normal = measured_normal(getattr(result, "normal", None), line.direction)
                if rng is not None and self.normal_noise_deg > 0:
                    normal = perturb_normal(normal, self.normal_noise_deg, rng)
                self.last_normal = normal
            est.add_touch(
                point,
                free_space=line.start,
                normal=normal,
                normal_noise_var=self.normal_noise_var,
            )
            if self.approach_evidence == "segment":
                scale = self.region.scale
                pts, dist = segment_points(line, point, self.segment_spacing / scale)
                if len(pts):
                    values = np.minimum(self.gradient_scale * dist * scale, 1.0)
                    est.add_free_space(pts, values=values)
            if outcome == "repeat":
                self._excluded.append(self.region.to_normalised(line.target))
        elif status == "miss":
            # The whole line is free space: the target itself and the line's midpoint.
            est.add_free_space(np.stack([line.target, line.midpoint]))
            outcome = "miss"
        elif status == "unreachable":
            self._excluded.append(self.region.to_normalised(line.target))
            outcome = "unreachable"
        else:
            raise ValueError(
                f"touch status must be 'contact', 'miss' or 'unreachable', got {status!r}"
            )
        if count:
            self.touches_taken += 1
        self.last_outcome = outcome
        self._clear_cache()
        return outcome

    def add_given_contact(self, point: np.ndarray) -> None:
        """A contact known without a touch (an extreme point, the bottom point on the table)."""
        self.estimator.add_touch(np.asarray(point, dtype=np.float64))
        self._clear_cache()

    def make_initial_touches(
        self,
        protocol: Literal["axes", "extremes"],
        execute: Callable[[ApproachLine], TouchLike],
        rng: np.random.Generator | None = None,
    ) -> list[dict[str, Any]]:
        """The six initial touches; ``execute(line)`` performs one touch (unused by "extremes").

        ``rng`` is passed on to :meth:`apply` (normal noise). Given contacts (the extreme points,
        the bottom point) carry no normal.

        ``"axes"``: approach lines through the centre of the object's bounding box along -z from
        above, then +-x and +-y at mid height (half-way between the table and the top contact),
        plus the bottom point under the top one at table height, where it stands
        (Section 3.5.4). ``"extremes"``: the object's true extreme points along +-x, +-y, +-z, as
        in the thesis's simulations (Section 3.5.3). Returns one ``{"status", "point"}`` per touch.
        """
        if protocol not in INITIAL_PROTOCOLS:
            raise ValueError(
                f"initial touches must be one of {INITIAL_PROTOCOLS}, got {protocol!r}"
            )
        out: list[dict[str, Any]] = []
        if protocol == "extremes":
            for p in transform_points(self.obj.extreme_points(), self.pose):
                self.add_given_contact(p)
                out.append({"status": "given", "point": p})
            self.initial_contacts = self.estimator.n_touches
            return out

        def touch(target: np.ndarray, direction: np.ndarray) -> TouchLike:
            line = self.line(target, direction)
            res = execute(line)
            self.apply(line, res, count=False, rng=rng)
            out.append({"status": res.status, "point": res.point})
            return res

        lo, hi = self.bounds
        c = 0.5 * (lo + hi)
        top = touch(np.array([c[0], c[1], hi[2]]), np.array([0.0, 0.0, -1.0]))
        top_hit = top.status == "contact"
        mid_z = 0.5 * (lo[2] + (top.point[2] if top_hit else hi[2]))
        for axis in (0, 1):
            for sign in (1.0, -1.0):
                u = np.zeros(3)
                u[axis] = -sign
                touch(np.array([c[0], c[1], mid_z]), u)
        xy = top.point[:2] if top_hit else c[:2]
        bottom = np.array([xy[0], xy[1], lo[2]])
        self.add_given_contact(bottom)
        out.append({"status": "given", "point": bottom})
        self.last_outcome = None
        self.initial_contacts = self.estimator.n_touches
        return out

    # ------------------------------------------------------------------ look-ahead
    def copy(self, *, queue_only: bool = False) -> ExplorationTask:
        """An independent episode: the estimate copied, the object and ground truth shared.

        ``queue_only=True`` copies the estimate as a queue (:meth:`ShapeEstimator.copy`): O(1),
        for reading the evidence a touch would add (``copy.apply(line, result)`` then
        ``copy.estimator.posterior.pending_observations()``), not its metrics.
        """
        new = object.__new__(ExplorationTask)
        new.__dict__.update(self.__dict__)
        new.estimator = self.estimator.copy(queue_only=queue_only)
        new._excluded = list(self._excluded)
        new._clear_cache()
        return new

    # ------------------------------------------------------------------ internals
    def _is_repeat(self, point: np.ndarray) -> bool:
        prior = self.estimator.touches
        if len(prior) == 0:
            return False
        d = np.linalg.norm(prior - point, axis=1).min() * self.region.scale
        return bool(d < self.repeat_radius)

    def _clear_cache(self) -> None:
        self._candidates: CandidateSet | None = None
        self._metrics: dict[str, float] | None = None
        self._mean: np.ndarray | None = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.update(_candidates=None, _metrics=None, _mean=None)
        return state
