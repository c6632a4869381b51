"""Approximate convex decomposition, for physics engines that collide meshes by their convex hull.

MuJoCo replaces every mesh geom by its convex hull for collision. For a non-convex object that
matters: a hollow mug becomes a solid blob, the duck's neck and the teapot's handle hole are filled,
and a fingertip stops on the hull instead of on the surface. Splitting the object into convex
pieces, one geom each, keeps the concavities.

Method (hierarchical, driven by the object's own signed distance ``f``):

1. voxelise the region with ``f``; the interior voxel centres are the solid's samples, and each mesh
   vertex is attached to its nearest interior voxel;
2. start from a few k-means clusters of the interior voxels (``scipy.cluster.vq.kmeans2``,
   seeded); each cluster's piece is the convex hull of its voxels and attached vertices;
3. a piece's *concavity* is the largest ``f`` over the grid points inside its hull (how far the
   hull bulges out of the solid); split the worst piece in two by k-means, and repeat until every
   concavity is within ``tolerance`` or ``max_parts`` pieces are used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.cluster.vq import kmeans2
from scipy.spatial import QhullError, cKDTree

if TYPE_CHECKING:  # a type hint only: shape.py imports this module
    from tactile_envs.objects.shape import ShapeObject

__all__ = ["convex_decomposition"]


def _hull(points: NDArray[np.float64]) -> trimesh.Trimesh | None:
    if len(points) < 4:
        return None
    try:
        hull = trimesh.convex.convex_hull(points)
    except QhullError:  # flat or degenerate sets have no volume anyway
        return None
    return hull if hull.is_watertight and hull.volume > 0 else None


def _concavity(
    hull: trimesh.Trimesh, outside: NDArray[np.float64], values: NDArray[np.float64]
) -> float:
    """Largest signed distance over the given exterior grid points inside ``hull`` (0 if none)."""
    lo, hi = hull.bounds
    near = np.flatnonzero(np.all((outside >= lo) & (outside <= hi), axis=1))
    if len(near) == 0:
        return 0.0
    normals = hull.face_normals
    offsets = np.einsum("ij,ij->i", normals, hull.triangles[:, 0]) + 1e-12
    # Test face planes in small batches, dropping points as soon as one plane rejects them.
    for start in range(0, len(normals), 16):
        keep = np.all(
            outside[near] @ normals[start : start + 16].T <= offsets[start : start + 16], axis=1
        )
        near = near[keep]
        if len(near) == 0:
            return 0.0
    return float(values[near].max())


def convex_decomposition(
    obj: ShapeObject,
    max_parts: int = 48,
    tolerance: float | None = None,
    spacing: float | None = None,
    seed: int = 0,
) -> list[trimesh.Trimesh]:
    """Split ``obj`` into convex hulls whose union approximates the solid (see the module doc).

    Parameters
    ----------
    obj: the object.
    max_parts: the most pieces to return.
    tolerance: largest allowed concavity (m; default 1% of the bounding-box diagonal).
    spacing: voxel size (m; default 1/100 of the largest extent).
    seed: seed of the k-means initialisation.

    Returns watertight convex :class:`trimesh.Trimesh` pieces in the resting frame, worst-first
    splitting stopped at ``tolerance`` or ``max_parts``.
    """
    max_parts = int(max_parts)
    if max_parts < 1:
        raise ValueError(f"max_parts must be a positive integer, got {max_parts!r}")
    tol = 0.01 * obj.diagonal if tolerance is None else float(tolerance)
    h = float(obj.extent.max()) / 100.0 if spacing is None else float(spacing)
    if not (np.isfinite(h) and h > 0 and np.isfinite(tol) and tol > 0):
        raise ValueError(f"spacing and tolerance must be positive, got {spacing!r}, {tolerance!r}")
    rng = np.random.default_rng(seed)
    lo, hi = obj.bounds
    axes = [np.arange(lo[i] + 0.5 * h, hi[i], h) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    values = obj.signed_distance(grid)
    interior = grid[values < 0.0]
    # Only grid points farther out than the tolerance can make a piece fail, so only they are
    # tested against the hulls (the score of a piece that passes is then 0).
    far = values > tol
    outside, out_values = grid[far], values[far]
    verts = np.asarray(obj.vertices)
    if len(interior) < 8:
        return [trimesh.convex.convex_hull(verts)]
    _, attach = cKDTree(interior).query(verts)

    def piece(members: NDArray[np.int64]) -> trimesh.Trimesh | None:
        on_surface = verts[np.isin(attach, members)]
        return _hull(np.concatenate([interior[members], on_surface]))

    def split(members: NDArray[np.int64], k: int) -> list[NDArray[np.int64]]:
        k = min(k, len(members))
        init = interior[members[rng.choice(len(members), size=k, replace=False)]]
        _, labels = kmeans2(interior[members], init, minit="matrix", iter=20)
        return [members[labels == j] for j in range(k) if np.any(labels == j)]

    clusters = split(np.arange(len(interior)), min(8, max_parts))
    hulls = [piece(c) for c in clusters]
    scores = [_concavity(hp, outside, out_values) if hp is not None else 0.0 for hp in hulls]
    while len(clusters) < max_parts:
        worst = int(np.argmax(scores))
        if scores[worst] <= tol or len(clusters[worst]) < 8:
            break
        parts = split(clusters.pop(worst), 2)
        hulls.pop(worst)
        scores.pop(worst)
        if len(parts) < 2:  # k-means could not separate it: keep it as it is
            parts_h = [piece(p) for p in parts]
            clusters += parts
            hulls += parts_h
            scores += [0.0] * len(parts)
            continue
        for p in parts:
            hp = piece(p)
            clusters.append(p)
            hulls.append(hp)
            scores.append(_concavity(hp, outside, out_values) if hp is not None else 0.0)
    return [hp for hp in hulls if hp is not None]
