"""Loading OBJ/STL/PLY (any trimesh format) meshes as :class:`ShapeObject` instances.

A loaded mesh is cleaned (UV-seam duplicates merged, degenerate and duplicate faces dropped),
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

The Utah teapot of ``shared/data/meshes`` is the case in point: four open patches (body with an
open rim, lid, spout open at both ends, handle open at both ends: 160 open edges in six loops), so
it loads only with ``repair=True`` and is closed by the volumetric fallback (hole filling fails).
The bunny, spot and armadillo there are closed once the UV-seam duplicates are merged. All four
files are y-up: load them with ``up_axis="y"`` to stand them on the table.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy import ndimage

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
    "UpAxisWarning",
    "looks_y_up",
    "MESH_SUFFIXES",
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
    mesh = trimesh.Trimesh(vertices, np.asarray(loaded.faces, dtype=np.int64), process=False)
    mesh.merge_vertices()  # OBJ files split vertices at UV seams
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise MeshLoadError(path, "contains only degenerate triangles")
    if float(np.max(mesh.extents)) <= 0.0:
        raise MeshLoadError(path, "has zero extent")
    return mesh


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
        values = np.where(inside, -np.abs(values), np.abs(values))
        values = away_from_zero(ndimage.gaussian_filter(values, sigma=0.5), h)
        verts, faces, _, _ = measure.marching_cubes(
            values, 0.0, spacing=(h, h, h), allow_degenerate=False
        )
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
            mesh = _volumetric_remesh(mesh, resolution)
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


def looks_y_up(extent: np.ndarray) -> bool:
    """The rule for a y-up file: y is (within 5%) its largest extent and z its smallest, below
    85% of y. An upright object stored y-up (the Stanford bunny: x 0.156, y 0.154, z 0.121)
    has its height along y; a flat object stored z-up (a 2 x 1 x 0.5 slab) does not match.
    """
    x, y, z = (float(v) for v in np.asarray(extent, dtype=np.float64).reshape(3))
    return y >= 0.95 * max(x, z) and z <= min(x, y) and z < 0.85 * y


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
        extent = np.ptp(np.asarray(mesh.vertices), axis=0)
        if looks_y_up(extent):
            warnings.warn(
                f"mesh {str(p)!r} looks y-up (extent x {extent[0]:.3g}, y {extent[1]:.3g}, "
                f"z {extent[2]:.3g}: y is the largest, z the smallest), so read as z-up it lies "
                "on its side; load it with up_axis='y' (--up-axis y), or up_axis='z' to keep it",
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
