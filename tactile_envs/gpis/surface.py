"""Estimated surface (Eq. 3.9) by marching cubes; surface variation ``gamma`` (Eq. 3.15-3.18)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Literal

import numpy as np
import scipy.ndimage
from scipy.spatial import cKDTree

from ..validation import finite_float, points_array, positive_int
from .region import Region, RegularGrid

if TYPE_CHECKING:
    from .posterior import MeanGradient

__all__ = ["EstimatedSurface", "estimate_surface", "surface_variation"]


class EstimatedSurface:
    """The estimated surface ``X_o_hat`` of Eq. (3.9): marching-cubes vertices, normals and faces.

    ``vertices`` (V, 3) lie on the ``level`` set of the posterior mean, in the grid's coordinates;
    ``normals`` (V, 3) are unit *outward* normals (direction of increasing mean, f < 0 inside);
    ``faces`` (F, 3) index ``vertices``. An empty surface (no zero crossing) has V = F = 0.

    ``normals`` may be given as a function of vertex indices (``f(idx) -> (len(idx), 3)``)
    instead of an array: then they are computed when first read, and :meth:`normals_at` computes
    only the rows asked for (a step reads the normals of its K candidates, not of every vertex).
    """

    __slots__ = ("_normal_fn", "_normals", "faces", "level", "vertices")

    def __init__(
        self,
        vertices: np.ndarray,
        normals: np.ndarray | Callable[[np.ndarray], np.ndarray],
        faces: np.ndarray,
        level: float = 0.0,
    ) -> None:
        self.vertices = vertices
        self.faces = faces
        self.level = level
        if callable(normals):
            self._normals, self._normal_fn = None, normals
        else:
            self._normals, self._normal_fn = normals, None

    @property
    def normals(self) -> np.ndarray:
        """Unit outward normals at every vertex, (V, 3)."""
        if self._normals is None:
            self._normals = self._normal_fn(np.arange(len(self.vertices)))
            self._normal_fn = None
        return self._normals

    def normals_at(self, idx: np.ndarray) -> np.ndarray:
        """``normals[idx]``, computing only those rows when the normals are not yet computed."""
        idx = np.asarray(idx, dtype=np.int64)
        if self._normals is not None:
            return self._normals[idx]
        return self._normal_fn(idx)

    def __getstate__(self) -> dict:
        return {
            "vertices": self.vertices,
            "normals": self.normals,
            "faces": self.faces,
            "level": self.level,
        }

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["vertices"], state["normals"], state["faces"], state["level"])

    @classmethod
    def empty(cls, level: float = 0.0) -> EstimatedSurface:
        """The surface with no points (the mean has no ``level`` crossing)."""
        return cls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), level)

    @property
    def is_empty(self) -> bool:
        """True when there are no surface points."""
        return self.vertices.shape[0] == 0

    @property
    def n_points(self) -> int:
        """Number of vertices (candidate surface points)."""
        return int(self.vertices.shape[0])

    def __len__(self) -> int:
        return self.n_points

    def to_world(self, region: Region) -> EstimatedSurface:
        """The same surface with vertices mapped from normalised to world coordinates of ``region``.

        Normals are unchanged: the normalised map is an isotropic scaling plus a translation.
        """
        normals = self._normals if self._normals is not None else self._normal_fn
        return EstimatedSurface(region.to_world(self.vertices), normals, self.faces, self.level)

    def subsample(self, max_points: int, rng: np.random.Generator | None = None) -> np.ndarray:
        """Indices of at most ``max_points`` vertices: evenly strided, or drawn from ``rng``."""
        max_points = positive_int(max_points, "max_points")
        n = self.n_points
        if n <= max_points:
            return np.arange(n)
        if rng is None:
            return np.linspace(0, n - 1, max_points).round().astype(np.int64)
        return np.sort(rng.choice(n, size=max_points, replace=False))

    def to_trimesh(self):  # -> trimesh.Trimesh (optional dependency)
        """A ``trimesh.Trimesh`` of the surface (vertex normals attached)."""
        import trimesh

        return trimesh.Trimesh(
            self.vertices, self.faces, vertex_normals=self.normals, process=False
        )


def _voxel_index(grid: RegularGrid, points: np.ndarray) -> np.ndarray:
    idx = np.rint((points - grid.lo) / grid.spacing).astype(np.int64)
    return np.clip(idx, 0, np.asarray(grid.shape) - 1)


def _keep_enclosing(
    field: np.ndarray,
    grid: RegularGrid,
    level: float,
    seeds: np.ndarray,
    touches: np.ndarray | None = None,
    radius: int = 2,
) -> np.ndarray:
    """``field`` with every inside component (field < level) not holding a seed made outside.

    With ``touches``, components within ``radius`` voxels of a touch are kept too.
    """
    inside = field < level
    labels, n_labels = scipy.ndimage.label(inside, structure=np.ones((3, 3, 3), dtype=bool))
    if n_labels <= 1:
        return field
    idx = _voxel_index(grid, seeds)
    keep = set(labels[tuple(idx.T)].tolist()) - {0}
    if touches is not None and len(touches):
        # Every voxel of each touch's (2 radius + 1)^3 block at once: an offset clipped to the
        # grid lands on a voxel of the same (boundary-clipped) block, so the label set is the
        # blocks' union.
        r = np.arange(-radius, radius + 1)
        offsets = np.stack(np.meshgrid(r, r, r, indexing="ij"), -1).reshape(-1, 3)
        vox = _voxel_index(grid, touches)[:, None, :] + offsets[None, :, :]
        vox = np.clip(vox.reshape(-1, 3), 0, np.asarray(grid.shape) - 1)
        keep.update(np.unique(labels[vox[:, 0], vox[:, 1], vox[:, 2]]).tolist())
        keep.discard(0)
    missing = [i for i, s in enumerate(idx) if labels[tuple(s)] == 0]
    if missing:
        # A seed in an outside voxel: use the nearest inside voxel's component.
        _, nearest = scipy.ndimage.distance_transform_edt(~inside, return_indices=True)
        for i in missing:
            s = tuple(idx[i])
            keep.add(int(labels[tuple(nearest[:, s[0], s[1], s[2]])]))
    drop = inside & ~np.isin(labels, list(keep))
    out = field.copy()
    out[drop] = level + np.abs(field[drop] - level)
    return out


def estimate_surface(
    source: object,
    grid: RegularGrid | None = None,
    *,
    level: float = 0.0,
    keep: Literal["all", "supported", "enclosing", "largest"] = "supported",
    interior_points: np.ndarray | None = None,
    contact_points: np.ndarray | None = None,
    step_size: int = 1,
    normals: Literal["gradient", "marching_cubes"] = "gradient",
) -> EstimatedSurface:
    """Zero level set of the posterior mean (Eq. 3.9) by ``skimage.measure.marching_cubes``.

    Parameters
    ----------
    source:
        A :class:`~tactile_envs.gpis.posterior.GPISPosterior` with a grid, or a mean field array of
        shape ``grid.shape`` (then ``grid`` is required).
    level:
        The level set to extract (0 for Eq. 3.9).
    keep:
        Which connected inside regions (mean < level, 26-connected) keep their surface.
        ``"enclosing"``: only those containing the ``interior_points`` (default: the posterior's
        interior anchors, y < 0; without any, the grid point of lowest mean; a seed in an outside
        voxel counts for the nearest inside region). ``"supported"`` (default): those, plus every
        region within 2 voxels of a touch (``contact_points``, default the posterior's y = 0
        observations): it drops the spurious far pieces a zero-mean GPIS leaves but, unlike
        ``"enclosing"``, keeps touched parts that the mean has split off the body (measured on the
        bunny, 50 random touches: ``"enclosing"`` lost the ears and doubled the Hausdorff
        distance). ``"largest"``: the largest inside region. ``"all"``: everything.
    step_size:
        Marching-cubes step in voxels (1 = full resolution).
    normals:
        ``"gradient"`` (default): see below. ``"marching_cubes"``: skimage's per-vertex normals,
        negated to point outward (the same vertices, no gradient evaluation: for callers that
        read only the vertices, e.g. a metric).

    Normals are outward: the normalised gradient of the mean, analytic when ``source`` is a
    posterior, else by central differences interpolated trilinearly. (skimage's own normals point
    toward decreasing values, i.e. inward here; they are the fallback where the gradient vanishes.)
    """
    from skimage.measure import marching_cubes

    from .posterior import GPISPosterior

    level = finite_float(level, "level")
    step_size = positive_int(step_size, "step_size")
    if keep not in ("all", "supported", "enclosing", "largest"):
        raise ValueError(f"keep must be 'all', 'supported', 'enclosing' or 'largest', got {keep!r}")
    posterior = source if isinstance(source, GPISPosterior) else None
    if posterior is not None:
        if posterior.grid is None:
            raise ValueError("estimate_surface needs a posterior with a grid")
        grid = posterior.grid
        field = posterior.mean_grid()
        if interior_points is None:
            interior_points = posterior.interior_points
        if contact_points is None:
            contact_points = posterior.contact_points
    else:
        if not isinstance(grid, RegularGrid):
            raise TypeError("estimate_surface(field, grid): grid must be a RegularGrid")
        field = np.asarray(source, dtype=np.float64)
        if field.shape != grid.shape:
            raise ValueError(f"field must have the grid's shape {grid.shape}, got {field.shape}")
        if not np.all(np.isfinite(field)):
            raise ValueError("field must be finite")
    if not (field.min() < level < field.max()):
        return EstimatedSurface.empty(level)
    if keep in ("enclosing", "supported"):
        seeds = (
            None if interior_points is None else points_array(interior_points, "interior_points")
        )
        if seeds is None or len(seeds) == 0:
            seeds = grid.points[np.argmin(field)][None, :]
        touches = None
        if keep == "supported" and contact_points is not None:
            touches = points_array(contact_points, "contact_points")
        field = _keep_enclosing(field, grid, level, seeds, touches)
    elif keep == "largest":
        labels, n_labels = scipy.ndimage.label(field < level, structure=np.ones((3, 3, 3), bool))
        if n_labels > 1:
            sizes = np.bincount(labels.ravel())
            sizes[0] = 0
            drop = (labels > 0) & (labels != int(np.argmax(sizes)))
            field = field.copy()
            field[drop] = level + np.abs(field[drop] - level)
    if not (field.min() < level < field.max()):
        return EstimatedSurface.empty(level)
    verts, faces, mc_normals, _ = marching_cubes(
        field, level=level, spacing=tuple(grid.spacing), step_size=step_size, allow_degenerate=False
    )
    verts = verts + grid.lo
    if normals not in ("gradient", "marching_cubes"):
        raise ValueError(f"normals must be 'gradient' or 'marching_cubes', got {normals!r}")
    faces = faces.astype(np.int64)
    if normals == "gradient" and posterior is not None:
        lazy = _GradientNormals(posterior.mean_gradient(), verts, mc_normals)
        return EstimatedSurface(verts, lazy, faces, level)
    if normals == "marching_cubes":
        grad = -mc_normals
    else:
        coords = ((verts - grid.lo) / grid.spacing).T
        grads = np.gradient(field, *grid.spacing)
        grad = np.stack(
            [scipy.ndimage.map_coordinates(g, coords, order=1, mode="nearest") for g in grads],
            axis=1,
        )
    return EstimatedSurface(verts, _unit_normals(grad, mc_normals), faces, level)


def _unit_normals(grad: np.ndarray, mc_normals: np.ndarray) -> np.ndarray:
    """``grad`` normalised; skimage's (inward) normals, negated, where the gradient vanishes."""
    grad = np.asarray(grad, dtype=np.float64)
    norm = np.linalg.norm(grad, axis=1)
    ok = norm > 1e-12
    normals = np.empty_like(grad)
    normals[ok] = grad[ok] / norm[ok, None]
    fallback = -mc_normals[~ok]
    normals[~ok] = fallback / np.maximum(np.linalg.norm(fallback, axis=1), 1e-12)[:, None]
    return normals


class _GradientNormals:
    """Outward normals of marching-cubes vertices from the posterior mean's analytic gradient,
    computed for the vertex indices asked for (picklable)."""

    def __init__(self, gradient: MeanGradient, vertices: np.ndarray, mc_normals: np.ndarray):
        self.gradient, self.vertices, self.mc_normals = gradient, vertices, mc_normals

    def __call__(self, idx: np.ndarray) -> np.ndarray:
        return _unit_normals(self.gradient(self.vertices[idx]), self.mc_normals[idx])


def surface_variation(
    points: np.ndarray,
    k: int = 16,
    *,
    query_points: np.ndarray | None = None,
    centre: Literal["point", "centroid"] = "point",
    return_normals: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Surface variation ``gamma = 3 lambda_min / (lambda_1 + lambda_2 + lambda_3)`` (Eq. 3.18).

    For each query point ``x_o`` (default: every point of ``points``, excluding itself from its
    neighbours), the ``k`` nearest neighbours ``x'_oj`` among ``points`` (``cKDTree``) give the
    covariance ``C = 1/k sum_j (x'_oj - x_o)(x'_oj - x_o)^T`` of Eq. (3.15), centred on ``x_o``
    itself as the thesis writes (``centre="point"``); ``centre="centroid"`` centres on the
    neighbours' mean instead (3x the classic PCA surface variation). Both lie in [0, 1].
    Eigenvalues by a batched ``np.linalg.eigh``/``eigvalsh`` (Eq. 3.16). ``gamma`` is 0 on a
    plane and grows with curvature; a degenerate neighbourhood (all neighbours at ``x_o``) gives 0.

    With ``return_normals`` also returns the unit eigenvector of ``lambda_min`` (the normal estimate
    of Section 3.3.2; its sign is arbitrary).
    """
    pts = points_array(points, "points", allow_empty=False)
    k = positive_int(k, "k")
    if centre not in ("point", "centroid"):
        raise ValueError(f"centre must be 'point' or 'centroid', got {centre!r}")
    exclude_self = query_points is None
    query = pts if exclude_self else points_array(query_points, "query_points")
    available = len(pts) - (1 if exclude_self else 0)
    if k > available:
        raise ValueError(f"k={k} needs at least {k + int(exclude_self)} points, got {len(pts)}")
    if len(query) == 0:
        empty = np.zeros(0)
        return (empty, np.zeros((0, 3))) if return_normals else empty
    tree = cKDTree(pts)
    _, idx = tree.query(query, k=k + 1 if exclude_self else k)
    idx = np.asarray(idx).reshape(len(query), -1)
    if exclude_self:
        idx = idx[:, 1:]
    nbrs = pts[idx]  # (m, k, 3)
    origin = query if centre == "point" else nbrs.mean(axis=1)
    d = nbrs - origin[:, None, :]
    cov = np.matmul(d.transpose(0, 2, 1), d) / k  # batched 3x3 d^T d (faster than einsum)
    if return_normals:
        lam, vec = np.linalg.eigh(cov)
    else:
        lam = np.linalg.eigvalsh(cov)
    lam = np.maximum(lam, 0.0)
    total = lam.sum(axis=1)
    gamma = np.where(total > 0, 3.0 * lam[:, 0] / np.where(total > 0, total, 1.0), 0.0)
    if return_normals:
        return gamma, vec[:, :, 0]
    return gamma
