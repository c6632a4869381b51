"""The state of a tactile shape estimate: GPIS posterior, estimated surface and touch candidates.

This is the physics-free object that the :class:`~tactile_envs.envs.TactileExplorationEnv` keeps
per episode and that the thesis policies (``policies/``) can also drive directly, without any
simulator: add touches, read the estimated surface (Eq. 3.9), score candidate touch points by
posterior variance (Eq. 3.8), mutual-information gain (Eq. 3.14) and surface variation
(Eq. 3.18), and compute the multi-fidelity weight alpha (Eq. 3.22).

Coordinates: every public method takes and returns *world* coordinates (metres) unless its name
says ``normalised``; the GPIS itself works in the normalised coordinates of the region of interest
(:class:`~tactile_envs.gpis.Region`: longest side = 2 units), so the thesis's hyperparameters
(sigma_l 0.2-0.3, sigma_eps^2 0.01-0.05) carry over to objects of any size.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from .gpis import (
    EstimatedSurface,
    GPISPosterior,
    ReferenceSurface,
    Region,
    SquaredExponentialKernel,
    estimate_surface,
    mi_denominators,
    multi_fidelity_weight,
    shape_metrics,
    surface_variation,
)
from .sampling import farthest_point_sampling
from .shape_prior.prior import resolve_prior_mean
from .validation import positive_float

__all__ = ["EstimatorConfig", "ReferenceSurface", "ShapeEstimator", "farthest_point_sampling"]


@dataclass(frozen=True)
class EstimatorConfig:
    """Hyperparameters of a :class:`ShapeEstimator` (thesis defaults where it gives them).

    Attributes
    ----------
    resolution:
        Grid points per axis of the posterior mean/variance grid ``R`` (thesis: 41 for the duck,
        51 for the bunny; 32 keeps RL observations small).
    sigma_0, sigma_l, noise_var:
        SE kernel of Eq. (3.4) in normalised units; ``noise_var`` is sigma_eps^2.
    prior_mean:
        ``0.0`` (the thesis's zero mean with Williams-Fitzgibbon anchors), ``"sphere"`` (a sphere
        fitted to the touches; removes most spurious far level-set pieces), ``"learned"`` (the
        shipped shape basis learned on the object suite, refitted to the touches; see
        :mod:`tactile_envs.shape_prior`) or ``"learned:PATH"`` (a model file of your own).
    surface_keep:
        Which level-set components form the estimated surface: ``"supported"`` (default) keeps the
        inside regions that hold the interior anchor or lie within 2 voxels of a touch, dropping
        spurious far pieces but not touched parts the mean split off the body (measured on the
        bunny's ears: Hausdorff 0.11 vs 0.23 of the diagonal for ``"enclosing"`` at R = 32).
    k_neighbours:
        Neighbourhood size ``k`` of the surface variation (Eq. 3.15).
    free_space:
        Add the start of each approach line (where the fingertip moved through free space) as an
        exterior observation ``y = +1``.
    grid_dtype:
        ``"float32"`` (default; within 1e-5 of float64) or ``"float64"`` storage of the grid state.
    surface_normals:
        Normals of the estimated surface: ``"gradient"`` (default, the posterior mean's analytic
        gradient) or ``"marching_cubes"`` (skimage's, cheaper; the vertices are the same, so the
        metrics are too: what a look-ahead that reads only the metrics uses).
    contact_noise:
        Standard deviation (m) of the contacts' position noise the estimate assumes (the touch
        sensor's, a property of the robot). A learned prior's regression adds its variance, in
        normalised units (times the region's scale), to the basis's own surface error; the GP's
        ``noise_var`` is unchanged. 0: noiseless contacts.
    """

    resolution: int = 32
    sigma_0: float = 1.0
    sigma_l: float = 0.25
    noise_var: float = 0.05
    prior_mean: float | str = "sphere"
    surface_keep: Literal["supported", "enclosing", "largest", "all"] = "supported"
    k_neighbours: int = 16
    free_space: bool = True
    grid_dtype: Literal["float32", "float64"] = "float32"
    surface_normals: Literal["gradient", "marching_cubes"] = "gradient"
    contact_noise: float = 0.0

    def kernel(self) -> SquaredExponentialKernel:
        """The SE kernel of Eq. (3.4) with these hyperparameters."""
        return SquaredExponentialKernel(self.sigma_0, self.sigma_l, self.noise_var)

    def replace(self, **changes: object) -> EstimatorConfig:
        """A copy with some fields changed (unknown names raise ``TypeError``)."""
        return replace(self, **changes)


@dataclass
class _Cache:
    surface: EstimatedSurface | None = None
    surface_world: np.ndarray | None = None
    nu: float | None = None
    extra: dict = field(default_factory=dict)


class ShapeEstimator:
    """GPIS shape estimate of one object from touches (thesis Section 3.2, Table 3.2 steps 3-9).

    Parameters
    ----------
    region:
        The region of interest ``Upsilon`` (world coordinates) that contains the object.
    config:
        :class:`EstimatorConfig`; defaults follow the thesis (sigma_0 = 1, sigma_l = 0.25,
        sigma_eps^2 = 0.05).
    interior_anchor:
        World point known to be inside the object (Williams & Fitzgibbon's y = -1 anchor); default
        the region's centre.
    region_margin:
        The margin the region was built with (fraction of the object's largest extent), checked
        against a learned prior's (``None``: not checked).
    """

    def __init__(
        self,
        region: Region,
        config: EstimatorConfig | None = None,
        *,
        interior_anchor: np.ndarray | None = None,
        region_margin: float | None = None,
    ) -> None:
        if not isinstance(region, Region):
            raise TypeError(
                f"region must be a tactile_envs.gpis.Region, got {type(region).__name__}"
            )
        self.region = region
        self.config = EstimatorConfig() if config is None else config
        if not isinstance(self.config, EstimatorConfig):
            raise TypeError(f"config must be an EstimatorConfig, got {type(config).__name__}")
        if self.config.grid_dtype not in ("float32", "float64"):
            raise ValueError(
                f"grid_dtype must be 'float32' or 'float64', got {self.config.grid_dtype!r}"
            )
        if getattr(self.config, "surface_normals", "gradient") not in (
            "gradient",
            "marching_cubes",
        ):
            raise ValueError(
                "surface_normals must be 'gradient' or 'marching_cubes', got "
                f"{self.config.surface_normals!r}"
            )
        self.kernel = self.config.kernel()
        anchor = None if interior_anchor is None else region.to_normalised(interior_anchor)
        noise = positive_float(self.config.contact_noise, "contact_noise", allow_zero=True)
        prior = resolve_prior_mean(
            self.config.prior_mean,
            margin=region_margin,
            contact_noise=(noise * region.scale) ** 2,
        )
        self.posterior = GPISPosterior.for_region(
            region,
            self.config.resolution,
            self.kernel,
            prior_mean=prior,
            interior_anchor=anchor,
            grid_dtype=np.dtype(self.config.grid_dtype),
        )
        self._touches: list[np.ndarray] = []
        self._normals: list[np.ndarray] = []
        self._cache = _Cache()

    # ------------------------------------------------------------------ updates
    def add_touch(
        self,
        point: np.ndarray,
        *,
        free_space: np.ndarray | None = None,
        normal: np.ndarray | None = None,
        normal_noise_var: float | None = None,
    ) -> None:
        """Condition on a surface contact ``point`` (y = 0) and optional free-space points (y = +1).

        ``free_space`` (world, (3,) or (k, 3)) are points the fingertip passed through before the
        contact; they are used only when ``config.free_space`` is set and they lie in the region.
        ``normal`` (outward, any length): also observe ``grad f = s n / |n|`` there, ``s`` the
        posterior's ``gradient_scale`` (a gradient observation,
        :meth:`GPISPosterior.add_surface_normals`), with per-component noise variance
        ``normal_noise_var`` (default the kernel's ``noise_var``).

        The inputs are checked before anything is added, so a bad one leaves the estimate as it
        was. The posterior applies the touch at its next query; if that update fails the posterior
        is unchanged and keeps it queued (counted both here and in ``posterior.n_observations``).
        """
        p = self._world_point(point, "point")
        free = None if free_space is None else self._free_space_points(free_space)
        u = self.region.to_normalised(p)
        if normal is None:
            self.posterior.add_surface_point(u)
            self._normals.append(np.zeros(3))
        else:
            self.posterior.add_surface_normals(
                u[None, :], np.reshape(normal, (1, -1)), normal_noise_var=normal_noise_var
            )
            self._normals.append(np.asarray(normal, dtype=np.float64).reshape(3).copy())
        self._touches.append(p)
        if free is not None:
            self.add_free_space(free)
        self._cache = _Cache()

    def add_free_space(self, points: np.ndarray, values: np.ndarray | None = None) -> None:
        """Exterior evidence: points known to be outside the object (y = +1 or ``values`` > 0)."""
        if not self.config.free_space:
            return
        pts = self._free_space_points(points)
        inside = self.region.contains(pts)
        if np.any(inside) and values is not None:
            vals = np.broadcast_to(np.asarray(values, dtype=np.float64), (len(pts),))[inside]
            if not np.all(vals > 0):
                raise ValueError(f"free-space values must be > 0, got {values!r}")
            self.posterior.add_observations(self.region.to_normalised(pts[inside]), vals)
            self._cache = _Cache()
        elif np.any(inside):
            self.posterior.add_exterior_points(self.region.to_normalised(pts[inside]))
            self._cache = _Cache()

    # ------------------------------------------------------------------ state
    @property
    def touches(self) -> np.ndarray:
        """World positions of the surface contacts so far, shape (n, 3)."""
        return np.array(self._touches).reshape(-1, 3)

    @property
    def touch_normals(self) -> np.ndarray:
        """The normal observed with each touch (n, 3); zeros for a touch without one."""
        normals = getattr(self, "_normals", [])  # absent in estimators pickled before normals
        if len(normals) != len(self._touches):
            return np.zeros((len(self._touches), 3))
        return np.array(normals).reshape(-1, 3)

    @property
    def n_touches(self) -> int:
        """Number of surface contacts conditioned on."""
        return len(self._touches)

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        """Shape ``(R, R, R)`` of the posterior grids."""
        return tuple(self.posterior.grid.shape)

    def grid_points(self) -> np.ndarray:
        """World coordinates of the posterior grid points, shape (R^3, 3) in grid order."""
        return self.region.to_world(self.posterior.grid.points)

    def mean_grid(self) -> np.ndarray:
        """Posterior mean ``mu`` of Eq. (3.7) on the R^3 grid (a fresh array)."""
        return self.posterior.mean_grid()

    def variance_grid(self) -> np.ndarray:
        """Posterior variance ``V`` of Eq. (3.8) on the R^3 grid (a fresh array)."""
        return self.posterior.variance_grid()

    @property
    def surface(self) -> EstimatedSurface:
        """Estimated surface (Eq. 3.9) in normalised coordinates, cached until the next touch."""
        if self._cache.surface is None:
            self._cache.surface = estimate_surface(
                self.posterior,
                keep=self.config.surface_keep,
                normals=getattr(self.config, "surface_normals", "gradient"),
            )
        return self._cache.surface

    @property
    def surface_points(self) -> np.ndarray:
        """Estimated-surface points in world coordinates, shape (m, 3)."""
        if self._cache.surface_world is None:
            self._cache.surface_world = self.region.to_world(self.surface.vertices)
        return self._cache.surface_world

    @property
    def surface_normals(self) -> np.ndarray:
        """Outward unit normals at :attr:`surface_points` (the mean's gradient direction)."""
        return self.surface.normals

    def mean_variance(self) -> float:
        """``nu_n = tr(V(X | X_sn)) / N``, the mean predicted variance over the grid (Eq. 3.22)."""
        if self._cache.nu is None:
            self._cache.nu = float(self.posterior.mean_variance())
        return self._cache.nu

    def alpha(self) -> float:
        """Multi-fidelity weight ``alpha_{n+1}`` of Eq. (3.22) (nu normalised by sigma_0^2)."""
        return multi_fidelity_weight(self.mean_variance(), self.kernel.sigma_0)

    # ------------------------------------------------------------------ candidates
    def candidate_indices(self, k: int, *, pool: np.ndarray | None = None) -> np.ndarray:
        """Indices into :attr:`surface_points` of ``k`` candidates by farthest-point sampling.

        FPS spreads candidates evenly over the estimated surface and is deterministic: it starts
        from the surface point of highest posterior variance. ``pool`` (indices) restricts the
        choice to those surface points.
        """
        surf = self.surface
        if surf.is_empty:
            return np.zeros(0, dtype=np.int64)
        if "vertex_variance" not in self._cache.extra:
            _, var = self.posterior.predict(surf.vertices)
            self._cache.extra["vertex_variance"] = var
        var = self._cache.extra["vertex_variance"]
        if pool is None:
            return farthest_point_sampling(surf.vertices, k, start=int(np.argmax(var)))
        pool = np.asarray(pool, dtype=np.int64)
        start = int(np.argmax(var[pool]))
        return pool[farthest_point_sampling(surf.vertices[pool], k, start=start)]

    def candidate_features(
        self, points: np.ndarray, *, normalised: bool = False
    ) -> dict[str, np.ndarray]:
        """Posterior variance, MI gain phi (Eq. 3.14) and surface variation gamma (Eq. 3.18).

        ``points`` are candidate touch points (normally on the estimated surface). The MI
        denominator conditions each candidate on the *other* candidates only, with their prior
        covariance (the reading of Eq. 3.14 that makes the thesis's results possible). gamma uses
        the ``k`` nearest estimated-surface points around each candidate.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        u = pts if normalised else self.region.to_normalised(pts)
        m = len(u)
        if m == 0:
            z = np.zeros(0)
            return {"variance": z, "mi_gain": z.copy(), "surface_variation": z.copy()}
        _, var = self.posterior.predict(u)
        var = np.maximum(var, 0.0)
        nv = self.kernel.noise_var
        den = mi_denominators(u, self.kernel)
        phi = 0.5 * np.log((var + nv) / den)
        surf = self.surface.vertices
        k = min(self.config.k_neighbours, len(surf))
        if k >= 3:
            gamma = surface_variation(surf, k, query_points=u)
        else:
            gamma = np.zeros(m)
        return {"variance": var, "mi_gain": phi, "surface_variation": np.asarray(gamma)}

    # ------------------------------------------------------------------ evaluation
    def metrics(
        self,
        reference_points: np.ndarray | ReferenceSurface,
        *,
        reference_gamma: np.ndarray | None = None,
        reference_occupancy: np.ndarray | None = None,
        featured_share: float = 0.2,
    ) -> dict[str, float]:
        """Reconstruction error against the true surface (Hausdorff Eq. 3.35, Chamfer, featured
        Hausdorff, F-score, and IoU when ``reference_occupancy`` (the true inside-mask on this
        estimator's grid) is given); distances in metres and normalised by the bbox diagonal.

        Pass a :class:`ReferenceSurface` to reuse its precomputed tree and featured mask."""
        occ = None
        if reference_occupancy is not None:
            occ = (np.asarray(reference_occupancy, bool), self.mean_grid() < 0.0)
        if isinstance(reference_points, ReferenceSurface):
            return reference_points.metrics(self.surface_points, occ)
        return shape_metrics(
            reference_points,
            self.surface_points,
            reference_gamma=reference_gamma,
            occupancy=occ,
            featured_share=featured_share,
            k=self.config.k_neighbours,
        )

    def copy(self, *, queue_only: bool = False) -> ShapeEstimator:
        """An independent copy (cheap: the posterior shares its immutable grid blocks).

        ``queue_only=True``: a look-ahead copy whose posterior is a
        :meth:`~tactile_envs.gpis.GPISPosterior.queue_view` (O(1)): touches added to it are
        queued, never applied, and only ``posterior.pending_observations()`` may be read.
        """
        new = object.__new__(ShapeEstimator)
        new.region = self.region
        new.config = self.config
        new.kernel = self.kernel
        new.posterior = self.posterior.queue_view() if queue_only else self.posterior.copy()
        new._touches = list(self._touches)
        new._normals = list(getattr(self, "_normals", []))
        new._cache = _Cache()
        return new

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _free_space_points(points: np.ndarray) -> np.ndarray:
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if pts.ndim != 2 or pts.shape[-1] != 3 or not np.all(np.isfinite(pts)):
            raise ValueError(
                f"free-space points must be finite (k, 3) world points, got {points!r}"
            )
        return pts

    @staticmethod
    def _world_point(point: np.ndarray, name: str) -> np.ndarray:
        p = np.asarray(point, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"{name} must be a finite 3-vector, got {point!r}")
        return p.copy()
