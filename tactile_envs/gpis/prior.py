"""Prior mean functions ``m(x)`` of the GPIS (Eq. 3.2, 3.7): constant and sphere.

A prior mean that is negative inside and positive outside (a sphere fitted to the touches) gives the
zero level set a sensible shape far from any touch, where a zero mean would leave the posterior mean
hovering around 0 and marching cubes would pick up spurious pieces (on the Stanford bunny they
dominate the Hausdorff distance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..validation import finite_float, point_array, points_array, positive_float

__all__ = ["ConstantMean", "PriorMean", "PriorModel", "SphereMean", "fit_sphere"]


class PriorMean:
    """Interface of a prior mean: ``m(points) -> (p,)`` and ``m.gradient(points) -> (p, 3)``."""

    def __call__(self, points: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def gradient(self, points: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError


class PriorModel:
    """A prior mean refitted from the touches, as the sphere is (e.g. a learned shape model).

    :class:`~tactile_envs.gpis.GPISPosterior` starts from :meth:`initial` and, after each batch
    of observations that adds surface or free-space points, replaces its mean by
    :meth:`fit` of all of them (normalised coordinates): ``surface`` (n, 3) contacts,
    ``normals`` (n, 3) their unit outward normals (``None`` when no touch sensed one; rows of
    touches without a normal are zero) and ``free`` (m, 3) points known to be outside.
    The GP models the residual ``f - m``, so the update stays exact (:meth:`set_prior_mean`).
    :meth:`fit` may return several hypotheses (a list, always of the same length, ``None`` for
    one not available yet, never all): the posterior
    then keeps the one that has predicted the contacts best before they were made (a
    prequential score, :meth:`GPISPosterior._model_refit`).
    """

    def initial(self) -> PriorMean | list[PriorMean | None]:  # pragma: no cover - interface
        raise NotImplementedError

    def fit(
        self, surface: np.ndarray, normals: np.ndarray | None, free: np.ndarray
    ) -> PriorMean | list[PriorMean | None]:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(frozen=True)
class ConstantMean(PriorMean):
    """``m(x) = value`` (``0`` is the thesis's choice, Section 3.5.3)."""

    value: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", finite_float(self.value, "value"))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        return np.full(np.shape(points)[0], self.value)

    def gradient(self, points: np.ndarray) -> np.ndarray:
        return np.zeros((np.shape(points)[0], 3))


@dataclass(frozen=True, eq=False)
class SphereMean(PriorMean):
    """Signed distance to a sphere, ``m(x) = ||x - centre|| - radius`` (< 0 inside, > 0 outside)."""

    centre: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        c = point_array(self.centre, "centre").copy()
        c.setflags(write=False)
        object.__setattr__(self, "centre", c)
        object.__setattr__(self, "radius", positive_float(self.radius, "radius"))

    def __repr__(self) -> str:
        return f"SphereMean(centre={self.centre.tolist()}, radius={self.radius!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SphereMean):
            return NotImplemented
        return bool(np.array_equal(self.centre, other.centre)) and self.radius == other.radius

    def __hash__(self) -> int:
        return hash((tuple(self.centre), self.radius))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        d = np.asarray(points, dtype=np.float64) - self.centre
        return np.sqrt(np.einsum("ij,ij->i", d, d)) - self.radius

    def gradient(self, points: np.ndarray) -> np.ndarray:
        d = np.asarray(points, dtype=np.float64) - self.centre
        r = np.sqrt(np.einsum("ij,ij->i", d, d))
        return d / np.maximum(r, 1e-12)[:, None]


def fit_sphere(points: np.ndarray, *, method: str = "lsq", radius_scale: float = 1.0) -> SphereMean:
    """Sphere through surface points, as a :class:`SphereMean` prior.

    ``method="lsq"``: algebraic least squares (Kasa fit: ``|x|^2 = 2 c.x + (r^2 - |c|^2)``), which
    falls back to ``"centroid"`` when the points are too few (< 4) or nearly coplanar (the fit's
    radius would exceed 10x the points' spread). ``method="centroid"``: centre = mean of the points,
    radius = their mean distance to it. ``radius_scale`` shrinks/grows the radius (a
    sphere through the extreme points overshoots the object; a factor < 1 compensates).
    """
    pts = points_array(points, "points", allow_empty=False)
    radius_scale = positive_float(radius_scale, "radius_scale")
    if method not in ("lsq", "centroid"):
        raise ValueError(f"method must be 'lsq' or 'centroid', got {method!r}")
    centroid = pts.mean(axis=0)
    spread = float(np.sqrt(np.mean(np.sum((pts - centroid) ** 2, axis=1))))
    if spread <= 0.0:
        raise ValueError("fit_sphere needs points that are not all identical")
    centre, radius = centroid, float(np.mean(np.linalg.norm(pts - centroid, axis=1)))
    if method == "lsq" and pts.shape[0] >= 4:
        a = np.column_stack([2.0 * pts, np.ones(len(pts))])
        b = np.einsum("ij,ij->i", pts, pts)
        sol, _, rank, sv = np.linalg.lstsq(a, b, rcond=None)
        if rank == 4 and sv[-1] > 1e-8 * sv[0]:
            c = sol[:3]
            r2 = sol[3] + c @ c
            if r2 > 0 and np.sqrt(r2) < 10.0 * spread:
                centre, radius = c, float(np.sqrt(r2))
    return SphereMean(centre, radius * radius_scale)
