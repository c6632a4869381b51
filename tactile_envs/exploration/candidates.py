"""Candidate touch points and their features: the one place that names the candidate columns.

A candidate set is K points of the estimated surface (the zero level set of the posterior mean,
Eq. 3.9) chosen by farthest-point sampling, started at the surface point of highest posterior
variance (evenly spread and deterministic). Each candidate carries the features the thesis's
criteria need (Section 3.3): position and outward normal in the region's normalised coordinates,
posterior variance (Eq. 3.8), mutual-information gain phi (Eq. 3.14) and surface variation gamma
(Eq. 3.18). Policies and feature extractors read the columns by name through
:data:`FEATURE_INDEX` (or :func:`feature_column`), never by position.

A short surface (fewer than K points) is padded by repeating valid candidates; ``mask`` marks the
distinct ones. Points within ``exclusion_radius`` of an *excluded target* (one whose touch was
unreachable or landed on an already touched spot) are left out of the pool before sampling, so a
policy cannot choose the same dead end twice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..estimation import EstimatorConfig, ShapeEstimator

__all__ = [
    "CANDIDATE_FEATURES",
    "FEATURE_INDEX",
    "CandidateSet",
    "build_candidates",
    "feature_bounds",
    "feature_column",
    "fibonacci_sphere",
]

#: Columns of a candidate table (``obs["candidates"]``), in order.
CANDIDATE_FEATURES: tuple[str, ...] = (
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
#: Column index of each candidate feature.
FEATURE_INDEX: dict[str, int] = {name: i for i, name in enumerate(CANDIDATE_FEATURES)}
#: The position and normal column ranges.
POSITION = slice(FEATURE_INDEX["x"], FEATURE_INDEX["z"] + 1)
NORMAL = slice(FEATURE_INDEX["normal_x"], FEATURE_INDEX["normal_z"] + 1)


def feature_column(table: np.ndarray, name: str) -> np.ndarray:
    """Column ``name`` of a candidate table of shape (..., K, len(CANDIDATE_FEATURES))."""
    if name not in FEATURE_INDEX:
        raise ValueError(f"unknown candidate feature {name!r}; known: {list(CANDIDATE_FEATURES)}")
    return table[..., FEATURE_INDEX[name]]


def feature_bounds(config: EstimatorConfig) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of each feature (float32, length ``len(CANDIDATE_FEATURES)``).

    Positions lie within [-2, 2] (the region spans [-1, 1] on its longest side), normals are unit
    vectors, the variance lies in [0, sigma_0^2] and phi in [-phi_max, phi_max] with
    ``phi_max = 1/2 log((sigma_0^2 + sigma_eps^2) / sigma_eps^2)`` (Eq. 3.14 at zero and full
    variance); gamma of Eq. (3.18) lies in [0, 1].
    """
    s0 = config.sigma_0**2
    phi_max = 0.5 * np.log((s0 + config.noise_var) / config.noise_var)
    lo = np.array([-2, -2, -2, -1, -1, -1, 0, -phi_max, 0], dtype=np.float32)
    hi = np.array([2, 2, 2, 1, 1, 1, s0, phi_max, 1], dtype=np.float32)
    return lo, hi


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly evenly spread unit vectors (a Fibonacci lattice), shape (n, 3)."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)


@dataclass(frozen=True)
class CandidateSet:
    """K candidate touch points of one decision.

    Attributes
    ----------
    points:
        World positions (K, 3) (metres): the targets the touch executor approaches.
    normals:
        Outward unit normals (K, 3); a touch approaches along ``-normal``.
    mask:
        (K,) int8, 1 for a distinct candidate, 0 for padding.
    table:
        (K, len(CANDIDATE_FEATURES)) float32 features, columns :data:`CANDIDATE_FEATURES`,
        clipped to :func:`feature_bounds`.
    """

    points: np.ndarray
    normals: np.ndarray
    mask: np.ndarray
    table: np.ndarray

    def __len__(self) -> int:
        return len(self.mask)

    def column(self, name: str) -> np.ndarray:
        """Feature ``name`` of every candidate (a view of :attr:`table`)."""
        return feature_column(self.table, name)


def build_candidates(
    estimator: ShapeEstimator,
    k: int,
    *,
    excluded: np.ndarray | None = None,
    exclusion_radius: float = 0.0,
) -> CandidateSet:
    """The K candidates of ``estimator``'s current estimated surface (see the module docstring).

    ``excluded`` are normalised target points (n, 3) whose neighbourhood (``exclusion_radius``,
    normalised units) leaves the pool; if that would empty the pool it is ignored. Without any
    estimated surface the candidates fall back to K points on a sphere around the region centre
    (radius a quarter of the region's longest side), all valid.
    """
    region = estimator.region
    surf = estimator.surface
    lo, hi = feature_bounds(estimator.config)
    if surf.is_empty:
        dirs = fibonacci_sphere(k)
        radius = 0.25 * float(np.max(region.hi - region.lo))
        points = region.centre + radius * dirs
        normals = dirs
        mask = np.ones(k, dtype=np.int8)
        u = region.to_normalised(points)
    else:
        pool = None
        if excluded is not None and len(excluded) and exclusion_radius > 0:
            d, _ = cKDTree(np.asarray(excluded, float)).query(surf.vertices, k=1)
            keep = np.flatnonzero(d > exclusion_radius)
            if len(keep):
                pool = keep
        idx = estimator.candidate_indices(k, pool=pool)
        n_valid = len(idx)
        reps = np.resize(idx, k)  # pad by repeating the valid candidates
        u = surf.vertices[reps]
        points = estimator.surface_points[reps]
        normals = surf.normals_at(reps)
        mask = np.zeros(k, dtype=np.int8)
        mask[:n_valid] = 1
    m = int(mask.sum())
    feats = estimator.candidate_features(u[:m], normalised=True)
    table = np.zeros((k, len(CANDIDATE_FEATURES)), dtype=np.float64)
    table[:, POSITION] = u
    table[:, NORMAL] = normals
    for name in ("variance", "mi_gain", "surface_variation"):
        table[:m, FEATURE_INDEX[name]] = feats[name]
    if m:
        table[m:] = table[np.arange(m, k) % m]
    table = np.clip(table, lo, hi).astype(np.float32)
    return CandidateSet(points=points, normals=normals, mask=mask, table=table)
