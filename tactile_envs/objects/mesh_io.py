"""Loading OBJ/STL/PLY (any trimesh format) meshes as :class:`ShapeObject` instances.

A loaded mesh is cleaned (UV-seam duplicates merged; zero-area slivers collapsed, never deleted,
so a closed mesh stays closed: :func:`collapse_degenerate_faces`; duplicate faces dropped),
turned so its up axis is +z, scaled so its largest extent equals ``size`` (metres) and put in the
resting frame (x, y centred on the bounding-box centre, bottom at z = 0). Its signed distance is
precomputed on a grid (:func:`tactile_envs.objects._geometry.mesh_sdf_grid`) and evaluated by
trilinear interpolation, fast on the 41^3-51^3 grids of Section 3.5.3; rays are cast against the
triangles exactly.

Watertightness. An inside/outside test needs a closed surface. A mesh that is not watertight is
refused with a :class:`MeshLoadError` unless ``repair=True``, which tries, in order,

1. trimesh's ``fill_holes`` + ``fix_normals`` (closes small planar holes);
2. the documented fallback, a *volumetric remesh*: the inside is decided on a grid by crossing
   parity along x, y and z with a majority vote (a line that leaks through a gap is outvoted by the
   two that do not), the zero level set of the resulting signed distance is meshed by marching
   cubes, giving a closed, outward-wound surface within about one grid cell of the original.

Cleaning is done at unit scale, so a file in any units loads the same way (its largest extent
must lie between 1e-12 and 1e12 file units, and be at least 1e-9 of its distance from the origin
for float64 to resolve it); the mesh is scaled to ``size`` afterwards.

A common OBJ of the Utah teapot is the case in point: four open patches (body with an
open rim, lid, spout open at both ends, handle open at both ends: 160 open edges in six loops), so
it loads only with ``repair=True`` and is closed by the volumetric fallback (hole filling fails).
The usual OBJs of the Stanford bunny, Spot and the Stanford armadillo are closed once the UV-seam
duplicates are merged. All four files are y-up: load them with ``up_axis="y"`` to stand them on
the table.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from tactile_envs.objects._geometry import (
    _GRID_JITTER,
    GridSDF,
    away_from_zero,
    decimate,
    mesh_sdf_grid,
    sample_surface_even,
)
from tactile_envs.objects.shape import ShapeObject

FloatArray = NDArray[np.float64]

__all__ = [
    "MIN_BASE_SHARE",
    "UpAxisWarning",
    "base_share",
    "looks_y_up",
    "MESH_SUFFIXES",
    "collapse_degenerate_faces",
    "MeshFileNotFoundError",
    "MeshLoadError",
    "load_mesh_object",
]

MESH_SUFFIXES: tuple[str, ...] = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")
"""File suffixes accepted by :func:`load_mesh_object` (formats trimesh reads without extras)."""

_UP_ROTATIONS = {
    "z": np.eye(3),
    # y up -> z up: (x, y, z) -> (x, -z, y); x up -> z up: (x, y, z) -> (-z, y, x).
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "x": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
}


class MeshLoadError(ValueError):
    """A mesh file that cannot be used; the message names the file and the reason."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class MeshFileNotFoundError(MeshLoadError, FileNotFoundError):
    """The mesh file does not exist (both a :class:`MeshLoadError` and a ``FileNotFoundError``)."""


def _read(path: Path) -> trimesh.Trimesh:
    if not path.exists():
        raise MeshFileNotFoundError(path, "no such file")
    if not path.is_file():
        raise MeshLoadError(path, "not a regular file")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshLoadError(
            path,
            f"unsupported file type {suffix or '(none)'!r}; allowed: {', '.join(MESH_SUFFIXES)}",
        )
    if path.stat().st_size == 0:
        raise MeshLoadError(path, "file is empty")
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for corrupt files
        raise MeshLoadError(
            path, f"could not be read as {suffix[1:]} ({type(exc).__name__}: {exc})"
        ) from exc
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshLoadError(path, "contains no triangles")
    vertices = np.asarray(loaded.vertices, dtype=np.float64)
    if not np.all(np.isfinite(vertices)):
        raise MeshLoadError(path, "has non-finite vertex coordinates")
    faces = np.asarray(loaded.faces, dtype=np.int64)
    used = vertices[np.unique(faces)]
    extent = float(np.max(used.max(axis=0) - used.min(axis=0)))
    magnitude = float(np.max(np.abs(used)))
    if extent <= 0.0:
        raise MeshLoadError(path, "has zero extent (all vertices at one point)")
    lo_ok, hi_ok = _EXTENT_RANGE
    if not lo_ok <= extent <= hi_ok:
        raise MeshLoadError(
            path,
            f"is {extent:.3g} file units across; allowed: {lo_ok:g} to {hi_ok:g} (the mesh is "
            "rescaled to `size` anyway, so rescale the file if it really is this size)",
        )
    if extent < _MIN_RELATIVE_EXTENT * magnitude:
        raise MeshLoadError(
            path,
            f"is {extent:.3g} file units across at coordinates of magnitude {magnitude:.3g}: "
            f"too small for float64 to resolve (it must be at least {_MIN_RELATIVE_EXTENT:g} of "
            "its distance from the origin)",
        )
    # Cleaning works on a copy normalised to unit size, so its tolerances do not depend on the
    # file's units; the result is scaled back.
    centre = 0.5 * (used.max(axis=0) + used.min(axis=0))
    unit = (vertices - centre) / extent
    mesh = trimesh.Trimesh(unit, faces, process=False)
    mesh.merge_vertices()  # OBJ files split vertices at UV seams
    v, f = collapse_degenerate_faces(np.asarray(mesh.vertices), np.asarray(mesh.faces))
    if len(f) == 0:
        raise MeshLoadError(path, f"contains only degenerate (zero-area) triangles ({len(faces)})")
    mesh = trimesh.Trimesh(v * extent + centre, f, process=False)
    mesh.remove_unreferenced_vertices()
    return mesh


_EXTENT_RANGE = (1e-12, 1e12)
"""Largest extent, in file units, of the meshes :func:`load_mesh_object` accepts."""
_MIN_RELATIVE_EXTENT = 1e-9
_DEGENERATE_HEIGHT = 1e-9  # of the largest extent: a triangle this thin has zero area
_MAX_COLLAPSE_ROUNDS = 20


def _face_heights(v: FloatArray, f: NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
    """Per face: the smallest altitude and the edge lengths (k, 3) (edge i: vertex i -> i+1)."""
    t = v[f]
    edges = np.linalg.norm(np.roll(t, -1, axis=1) - t, axis=2)
    area2 = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    return area2 / np.maximum(edges.max(axis=1), 1e-300), edges


def _drop_collapsed(f: NDArray[np.int64]) -> NDArray[np.int64]:
    """Drop faces with a repeated vertex, coincident opposite pairs (fins) and duplicates.

    Two faces on the same three vertices with opposite windings are the two sides of a
    zero-volume fin: both go (keeping one would leave three open edges). Same-winding duplicates
    keep one copy.
    """
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    if len(f) == 0:
        return f
    key = np.sort(f, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    if np.all(counts == 1):
        return f
    # A face's winding parity: an even or odd permutation of its sorted vertices.
    parity = np.zeros(len(f), dtype=np.int64)
    for i in range(len(f)):
        if counts[inverse[i]] > 1:
            a = list(f[i])
            k = a.index(min(a))
            parity[i] = int(a[(k + 1) % 3] > a[(k + 2) % 3])
    keep = np.ones(len(f), dtype=bool)
    for g in np.flatnonzero(counts > 1):
        members = np.flatnonzero(inverse == g)
        ups = [m for m in members if parity[m] == 0]
        downs = [m for m in members if parity[m] == 1]
        pairs = min(len(ups), len(downs))
        # Opposite pairs cancel; of what is left (all one winding), one copy stays.
        rest = ups[pairs:] + downs[pairs:]
        keep[members] = False
        if rest:
            keep[rest[0]] = True
    return f[keep]


def collapse_degenerate_faces(
    vertices: FloatArray, faces: NDArray[np.int64], *, height_tol: float = _DEGENERATE_HEIGHT
) -> tuple[FloatArray, NDArray[np.int64]]:
    """Remove zero-area triangles without opening holes; returns ``(vertices, faces)``.

    Scanned and marching-cubes meshes are full of slivers. Deleting one opens the mesh, so a
    triangle thinner than ``height_tol`` x the mesh's largest extent is collapsed instead:

    * a *needle* (one edge under a tenth of the longest) by merging the two ends of that edge;
    * a *cap* (its third vertex on the longest edge) by splitting the triangle across that edge
      at the vertex, which is the edge flip that makes both triangles vanish into the surface.

    Faces left with a repeated vertex, fins (two faces on the same vertices with opposite
    windings) and duplicate faces are then dropped; the surface keeps its topology, so a closed
    mesh stays closed. Vertices are not renumbered (unreferenced ones may remain).
    """
    v = np.asarray(vertices, dtype=np.float64).copy()
    f = _drop_collapsed(np.asarray(faces, dtype=np.int64))
    if len(f) == 0:
        return v, f
    scale = float(np.max(v[np.unique(f)].max(axis=0) - v[np.unique(f)].min(axis=0)))
    tol = height_tol * max(scale, 1e-300)
    for _ in range(_MAX_COLLAPSE_ROUNDS):
        heights, edges = _face_heights(v, f)
        bad = np.flatnonzero(heights <= tol)
        if len(bad) == 0:
            break
        shortest = edges[bad].min(axis=1)
        longest = edges[bad].max(axis=1)
        # A needle's short edge moves a vertex by at most a tenth of the triangle when merged.
        needles = bad[shortest <= 0.1 * longest]
        caps = bad[shortest > 0.1 * longest]
        if len(needles):
            e = np.argmin(edges[needles], axis=1)
            a = f[needles, e]
            b = f[needles, (e + 1) % 3]
            graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(len(v), len(v)))
            _, label = connected_components(graph, directed=False)
            # Each merged group keeps its lowest-numbered vertex (and that vertex's position).
            first = np.full(label.max() + 1, len(v))
            np.minimum.at(first, label, np.arange(len(v)))
            roots = first[label]
            f = _drop_collapsed(roots[f])
        else:
            split = _split_caps(f, caps, edges)
            if split is None:
                break  # nothing could be split: the watertight check reports the mesh
            f = split
        if len(f) == 0:
            break
    return v, f


def _split_caps(
    f: NDArray[np.int64], caps: NDArray[np.int64], edges: FloatArray
) -> NDArray[np.int64] | None:
    """Split the neighbour across each cap's longest edge at the cap's middle vertex."""
    edge_faces: dict[tuple[int, int], list[int]] = {}
    for fi, (a, b, c) in enumerate(f.tolist()):
        for x, y in ((a, b), (b, c), (c, a)):
            edge_faces.setdefault((min(x, y), max(x, y)), []).append(fi)
    f = f.copy()
    drop = np.zeros(len(f), dtype=bool)
    add: list[list[int]] = []
    touched: set[int] = set()
    for fi in caps.tolist():
        if fi in touched:
            continue
        e = int(np.argmax(edges[fi]))
        a, c, b = int(f[fi, e]), int(f[fi, (e + 1) % 3]), int(f[fi, (e + 2) % 3])
        others = [g for g in edge_faces.get((min(a, c), max(a, c)), []) if g != fi]
        if len(others) != 1 or others[0] in touched:
            continue  # a boundary or non-manifold edge: leave it to the watertight check
        g = others[0]
        row = f[g].tolist()
        k = row.index(c)  # the neighbour runs c -> a (opposite to the cap's a -> c)
        if row[(k + 1) % 3] != a:
            continue
        d = row[(k + 2) % 3]
        # The quad a -> d -> c -> b (cap a -> c -> b plus neighbour c -> a -> d) is re-split
        # along b-d with the same winding: d -> c -> b and a -> d -> b.
        add.extend([[d, c, b], [a, d, b]])
        drop[[fi, g]] = True
        touched.update((fi, g))
    if not add:
        return None
    return _drop_collapsed(np.vstack([f[~drop], np.asarray(add, dtype=np.int64)]))


def _to_resting_frame(mesh: trimesh.Trimesh, size: float) -> trimesh.Trimesh:
    v = np.asarray(mesh.vertices, dtype=np.float64)
    v = v * (size / float(np.max(v.max(axis=0) - v.min(axis=0))))
    lo, hi = v.min(axis=0), v.max(axis=0)
    v = v - np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]])
    return trimesh.Trimesh(v, np.asarray(mesh.faces), process=False)


def _grid_for(
    vertices: FloatArray, resolution: int, margin: float = 0.3
) -> tuple[FloatArray, float, tuple[int, int, int]]:
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    big = float(np.max(hi - lo))
    h = big * (1.0 + 2.0 * margin) / int(resolution)
    start = lo - margin * big - _GRID_JITTER * h
    shape = tuple(int(n) for n in np.ceil((hi + margin * big - start) / h).astype(int) + 1)
    return start, h, shape  # type: ignore[return-value]


class _NoVolume(ValueError):
    """The volumetric remesh found nothing inside the mesh."""


def _drop_specks(mask: NDArray[np.bool_], min_voxels: int) -> NDArray[np.bool_]:
    """Remove connected components of ``mask`` smaller than ``min_voxels`` (stray parity votes)."""
    labels, n = ndimage.label(mask)
    if n <= 1:
        return mask
    sizes = np.bincount(labels.ravel())
    keep = sizes >= min_voxels
    keep[0] = False
    return keep[labels]


def _volumetric_remesh(mesh: trimesh.Trimesh, resolution: int) -> trimesh.Trimesh:
    """Close an open mesh: parity-vote inside mask, despeckled, slightly smoothed, marching cubes.

    The smoothing (Gaussian, half a cell) removes the grid-scale tangencies between sheets that
    make marching cubes emit non-manifold edges; the grid is re-jittered if one still appears.
    """
    from skimage import measure

    v = np.asarray(mesh.vertices, dtype=np.float64)
    for attempt in range(4):
        lo, h, shape = _grid_for(v, resolution + attempt, margin=0.05)
        values, inside = mesh_sdf_grid(v, np.asarray(mesh.faces), lo, h, shape)
        inside = _drop_specks(inside, 64)
        inside = ~_drop_specks(~inside, 64)
        if not inside.any():
            ext = np.ptp(v, axis=0)
            raise _NoVolume(
                "repair failed: the mesh encloses no volume (extents "
                f"{', '.join(f'{e:.3g}' for e in ext)} m after scaling; a flat or "
                "everywhere-open surface cannot be closed); only a closed or nearly closed "
                "surface can be loaded"
            )
        values = np.where(inside, -np.abs(values), np.abs(values))
        values = away_from_zero(ndimage.gaussian_filter(values, sigma=0.5), h)
        try:
            verts, faces, _, _ = measure.marching_cubes(
                values, 0.0, spacing=(h, h, h), allow_degenerate=False
            )
        except (ValueError, RuntimeError) as exc:
            raise _NoVolume(
                f"repair failed: the volumetric remesh found no surface ({exc})"
            ) from None
        out = trimesh.Trimesh(verts + lo, faces, process=True)
        if out.is_watertight:
            break
    if out.volume < 0:
        out.invert()
    return out


def _make_watertight(
    mesh: trimesh.Trimesh, path: Path, repair: bool, resolution: int
) -> tuple[trimesh.Trimesh, str]:
    if mesh.is_watertight:
        note = "watertight as loaded"
    else:
        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        if not repair:
            raise MeshLoadError(
                path,
                f"mesh is not watertight ({open_edges} open edges, "
                f"{len(mesh.split(only_watertight=False))} connected parts), so inside/outside and "
                "signed distance are undefined; pass repair=True to close it (hole filling, then a "
                "volumetric remesh)",
            )
        filled = mesh.copy()
        filled.fill_holes()
        if filled.is_watertight:
            mesh, note = filled, f"repaired: fill_holes closed {open_edges} open edges"
        else:
            try:
                mesh = _volumetric_remesh(mesh, resolution)
            except _NoVolume as exc:
                raise MeshLoadError(path, str(exc)) from None
            if not mesh.is_watertight:  # pragma: no cover - marching cubes output is closed
                raise MeshLoadError(path, "repair failed: the volumetric remesh is not watertight")
            note = f"repaired: volumetric remesh of {open_edges} open edges (parity vote)"
    if not mesh.is_winding_consistent:
        trimesh.repair.fix_winding(mesh)
    if mesh.volume < 0:
        mesh.invert()
    if not (mesh.is_winding_consistent and mesh.volume > 0):
        raise MeshLoadError(path, "cannot orient the faces consistently outward")
    return mesh, note


class UpAxisWarning(UserWarning):
    """A mesh file read as z-up looks as if it were y-up (see :func:`looks_y_up`)."""


#: Share of the footprint across y that a base at min y covers in a file that looks y-up.
MIN_BASE_SHARE = 0.1


def base_share(vertices: np.ndarray, axis: int = 1, max_tilt_deg: float = 5.0) -> float:
    """How much of a base a mesh has at the low end of ``axis``: the area of its convex hull's
    faces that face ``-axis`` (normals within ``max_tilt_deg``) over its bounding box's footprint
    across ``axis``.

    1 for a box; what an object stands on, the hull of its feet included (along y in their y-up
    files: the Stanford bunny 0.30, Spot 0.20, the armadillo 0.16); near 0 for a round end (two
    overlapping spheres along y, a capsule: below 0.01), whose tessellated pole faces tilt by
    more than ``max_tilt_deg`` or cover little.
    """
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    across = np.delete(np.ptp(v, axis=0), axis)
    footprint = float(across[0] * across[1])
    if footprint <= 0:
        return 0.0
    hull = trimesh.convex.convex_hull(v)
    facing = hull.face_normals @ -np.eye(3)[axis] >= np.cos(np.radians(max_tilt_deg))
    return float(hull.area_faces[facing].sum()) / footprint


def looks_y_up(extent: np.ndarray, vertices: np.ndarray | None = None) -> bool:
    """The rule for a y-up file: an object stored standing up along y, so that read as z-up it
    lies on its side.

    Its extents: y is (within 5%) the largest and z the smallest, between 30% and 85% of y. An
    upright object stored y-up (the Stanford bunny: x 0.156, y 0.154, z 0.121; the armadillo)
    has its height along y; a slab lying flat (2 x 1 x 0.5) or a thin plate (1 x 1 x 0.1), stored
    z-up, does not match. With ``vertices``, it must also stand on a base at min y
    (:func:`base_share` along y at least :data:`MIN_BASE_SHARE`): extents alone cannot tell up
    from down for a shape merely long along y with round ends (two overlapping spheres, a
    capsule), which lies on the table as it is read.
    """
    x, y, z = (float(v) for v in np.asarray(extent, dtype=np.float64).reshape(3))
    if not (y >= 0.95 * max(x, z) and z <= min(x, y) and 0.3 * y <= z < 0.85 * y):
        return False
    return vertices is None or base_share(vertices, axis=1) >= MIN_BASE_SHARE


def load_mesh_object(
    path: str | Path,
    size: float = 0.15,
    name: str | None = None,
    *,
    repair: bool = False,
    up_axis: str | None = None,
    n_points: int = 4000,
    seed: int = 0,
    max_faces: int | None = 20000,
    sdf_resolution: int = 128,
) -> ShapeObject:
    """Load a mesh file as a :class:`ShapeObject` in the resting frame, largest extent ``size`` (m).

    Parameters
    ----------
    path: an OBJ/STL/PLY/OFF/GLB file.
    size: largest bounding-box side after scaling, metres.
    name: object name (default: the file's stem).
    repair: close a non-watertight mesh (see the module docstring) instead of refusing it.
    up_axis: the file's up axis, ``"z"``, ``"y"`` (the Stanford bunny, Spot, the Utah teapot)
        or ``"x"``. ``None`` (default) reads the file as z-up and warns (:class:`UpAxisWarning`)
        when it looks y-up (see :func:`looks_y_up`); ``"z"`` says it is z-up, without the check.
    n_points: number of reference surface points.
    seed: seed of the reference-point sampling.
    max_faces: decimate meshes with more faces (quadric decimation, kept only if still watertight).
    sdf_resolution: grid cells of the signed-distance grid along the largest padded side.

    Raises
    ------
    MeshFileNotFoundError: the file does not exist.
    MeshLoadError: empty, unreadable, unsupported, degenerate or (without ``repair``) open mesh.
    ValueError: a bad ``size``, ``up_axis``, ``n_points`` or ``sdf_resolution``.
    """
    size = float(size)
    if not np.isfinite(size) or size <= 0:
        raise ValueError(f"size must be a positive number of metres, got {size!r}")
    if up_axis is not None and up_axis not in _UP_ROTATIONS:
        raise ValueError(f"up_axis must be one of 'x', 'y', 'z' or None, got {up_axis!r}")
    if int(n_points) < 6:
        raise ValueError(f"n_points must be at least 6, got {n_points!r}")
    if int(sdf_resolution) < 16:
        raise ValueError(f"sdf_resolution must be at least 16, got {sdf_resolution!r}")
    p = Path(path).expanduser()
    mesh = _read(p)
    if up_axis is None:
        up_axis = "z"
        vertices = np.asarray(mesh.vertices)
        extent = np.ptp(vertices, axis=0)
        if looks_y_up(extent, vertices):
            warnings.warn(
                f"mesh {str(p)!r} looks y-up (extent x {extent[0]:.3g}, y {extent[1]:.3g}, "
                f"z {extent[2]:.3g}: y is the largest, z the smallest, and it has a base at min "
                "y), so read as z-up it lies on its side; load it with up_axis='y' (--up-axis y), "
                "or up_axis='z' to keep it",
                UpAxisWarning,
                stacklevel=2,
            )
    mesh.vertices = np.asarray(mesh.vertices) @ _UP_ROTATIONS[up_axis].T
    mesh = _to_resting_frame(mesh, size)
    mesh, note = _make_watertight(mesh, p, repair, int(1.5 * sdf_resolution))
    v, f, dec_note = decimate(np.asarray(mesh.vertices), np.asarray(mesh.faces), max_faces)
    # Repair and decimation move the bounds by a fraction of a cell: frame the final mesh again.
    mesh = _to_resting_frame(trimesh.Trimesh(v, f, process=False), size)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    lo, h, shape = _grid_for(v, sdf_resolution)
    values, _ = mesh_sdf_grid(v, f, lo, h, shape)
    field = GridSDF(values, lo, h)
    pts, face_idx = sample_surface_even(v, f, int(n_points), seed)
    tri = v[f[face_idx]]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    info: dict[str, Any] = {
        "source": str(p.resolve()),
        "repair": note,
        "decimation": dec_note,
        "up_axis": up_axis,
        "sdf_grid_spacing": h,
        "sdf_grid_shape": shape,
    }
    return ShapeObject(name or p.stem, v, f, pts, normals, field, info=info)
