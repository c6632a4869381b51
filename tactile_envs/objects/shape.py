"""The :class:`ShapeObject`: one object of the library with its ground truth.

An object carries

- a watertight, outward-wound triangle mesh in metres (it becomes the MuJoCo mesh geom),
- reference surface points with outward normals (the thesis's "reference data points", e.g. the
  7,994 points of the rubber duck, Fig. 3.4), against which the Hausdorff distance (Eq. 3.35) and
  the other metrics are computed,
- a vectorised signed distance ``f`` with the GPIS sign convention of Eq. 3.1 (``f < 0`` inside),
- exact ray/surface intersection (the fast "ray" touch model, and the thesis's intersection of the
  true surface with a normal line),
- its bounding box, region of interest and the six extreme points used as initial touches.

Resting frame: x and y are centred on the bounding-box centre, the bottom is at ``z = 0`` (the
object stands on a table at ``z = 0``), +z is up. Objects are immutable: their arrays are read-only
and :attr:`ShapeObject.mesh` is a private copy per instance, so a cached object can be handed out
repeatedly without one user's change reaching another.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from tactile_envs.objects._geometry import (
    GridSDF,
    project_to_zero_set,
    ray_box,
    sphere_trace,
)
from tactile_envs.objects.decompose import convex_decomposition as _convex_decomposition
from tactile_envs.objects.raycast import MeshRayCaster
from tactile_envs.objects.sdf import SDF, as_points

FloatArray = NDArray[np.float64]

__all__ = ["RayHit", "ShapeObject", "reference_gamma"]


class RayHit(NamedTuple):
    """Result of :meth:`ShapeObject.ray_intersect`; ``point``/``normal`` are NaN on a miss."""

    hit: bool
    point: FloatArray
    normal: FloatArray
    distance: float


def _readonly(arr: ArrayLike, dtype: Any = np.float64) -> NDArray[Any]:
    out = np.array(arr, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def reference_gamma(points: ArrayLike) -> FloatArray:
    """:attr:`ShapeObject.reference_gamma` of reference points: their surface variation
    (Eq. 3.18) over 16 neighbours (the object suite's disk cache stores it)."""
    from tactile_envs.gpis.surface import surface_variation

    return np.asarray(surface_variation(np.asarray(points, dtype=np.float64), 16))


class ShapeObject:
    """An object of the shape library: mesh, reference points, signed distance, ray casting.

    Parameters
    ----------
    name:
        Registry name (e.g. ``"duck"``, ``"mug_thermos"``, or a mesh file's stem).
    vertices, faces:
        Watertight, outward-wound triangle mesh in metres, in the resting frame.
    reference_points, reference_normals:
        ``(M, 3)`` surface points and unit outward normals.
    field:
        The signed distance (an analytic :class:`~tactile_envs.objects.sdf.SDF`, or a
        :class:`~tactile_envs.objects._geometry.GridSDF` for mesh files).
    info:
        Free-form provenance (source file, decimation note, repair note, parameters).
    """

    def __init__(
        self,
        name: str,
        vertices: ArrayLike,
        faces: ArrayLike,
        reference_points: ArrayLike,
        reference_normals: ArrayLike,
        field: SDF,
        info: dict[str, Any] | None = None,
    ) -> None:
        self.name = str(name)
        self.vertices = _readonly(vertices)
        self.faces = _readonly(faces, np.int64)
        self.reference_points = _readonly(reference_points)
        self.reference_normals = _readonly(reference_normals)
        self.field = field
        self.info = dict(info or {})
        self.bounds = _readonly(np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)]))

    # ----------------------------------------------------------------------------------------
    # Copies, pickling, printing
    # ----------------------------------------------------------------------------------------

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in ("mesh", "_triangles", "ray_caster"):
            state.pop(key, None)  # cached, rebuilt on demand
        # reference_gamma stays (32 kB at 4,000 points; a function of the read-only reference
        # points): a copy (the registry hands out copies) would otherwise recompute it, ~20 ms
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        for key in ("vertices", "faces", "reference_points", "reference_normals", "bounds"):
            getattr(self, key).setflags(write=False)
        if "reference_gamma" in state:
            self.__dict__["reference_gamma"].setflags(write=False)

    def __repr__(self) -> str:
        e = self.extent
        return (
            f"{type(self).__name__}(name={self.name!r}, extent=({e[0]:.4f}, {e[1]:.4f}, "
            f"{e[2]:.4f}) m, faces={len(self.faces)}, points={len(self.reference_points)})"
        )

    @property
    def is_analytic(self) -> bool:
        """True when the signed distance is analytic (built-ins and mugs), not a sampled grid."""
        return not isinstance(self.field, GridSDF)

    # ----------------------------------------------------------------------------------------
    # Mesh and mass properties
    # ----------------------------------------------------------------------------------------

    @cached_property
    def mesh(self) -> trimesh.Trimesh:
        """A private :class:`trimesh.Trimesh` copy of the object's mesh (metres, resting frame)."""
        return trimesh.Trimesh(self.vertices.copy(), self.faces.copy(), process=False)

    @cached_property
    def ray_caster(self) -> MeshRayCaster:
        """The mesh's :class:`~tactile_envs.objects.raycast.MeshRayCaster` (resting frame; built
        once per object, shared by every placement)."""
        return MeshRayCaster(self.vertices, self.faces)

    @cached_property
    def reference_gamma(self) -> FloatArray:
        """Surface variation ``gamma`` (Eq. 3.18, 16 neighbours) of each reference point: what
        the featured-area metric ranks by. It does not depend on the object's pose, so it is
        computed once per object and shared by every episode's metrics
        (:func:`reference_gamma`)."""
        return _readonly(reference_gamma(self.reference_points))

    @cached_property
    def _triangles(self) -> FloatArray:
        return self.vertices[self.faces]

    @property
    def volume(self) -> float:
        """Enclosed volume of the mesh (m^3)."""
        return float(self.mesh.volume)

    @property
    def center_mass(self) -> FloatArray:
        """Centre of mass of the solid of uniform density (m)."""
        return np.asarray(self.mesh.center_mass, dtype=np.float64)

    def mass(self, density: float = 1000.0) -> float:
        """Mass (kg) of the solid at uniform ``density`` (kg/m^3; default water)."""
        if not np.isfinite(density) or density <= 0:
            raise ValueError(f"density must be a positive number of kg/m^3, got {density!r}")
        return float(self.volume * density)

    def inertia(self, density: float = 1000.0) -> FloatArray:
        """Inertia tensor (kg m^2) about the centre of mass, uniform ``density`` (kg/m^3)."""
        mesh = self.mesh.copy()
        mesh.density = float(density)
        return np.asarray(mesh.moment_inertia, dtype=np.float64)

    def convex_decomposition(self, max_parts: int = 48, **kwargs: Any) -> list[trimesh.Trimesh]:
        """Convex pieces whose union approximates the solid, one MuJoCo geom each.

        MuJoCo collides a mesh geom through its convex hull, which fills every concavity (the
        duck's neck, a handle's hole, a mug's cavity). See
        :func:`tactile_envs.objects.decompose.convex_decomposition` for the method and options.
        """
        return _convex_decomposition(self, max_parts=max_parts, **kwargs)

    # ----------------------------------------------------------------------------------------
    # Bounding region
    # ----------------------------------------------------------------------------------------

    @property
    def extent(self) -> FloatArray:
        """Bounding-box side lengths (m)."""
        return self.bounds[1] - self.bounds[0]

    @property
    def diagonal(self) -> float:
        """Bounding-box diagonal (m): the unit of the normalised metrics."""
        return float(np.linalg.norm(self.extent))

    def region(self, margin: float = 0.2) -> tuple[FloatArray, FloatArray]:
        """Box region of interest ``(lo, hi)``: the bounds grown by ``margin`` times the extent.

        This is the scalar field ``Upsilon`` of Section 3.5.3 (e.g. the duck's
        ``-0.6 <= x <= 1, ...``), expressed around the object.
        """
        margin = float(margin)
        if not np.isfinite(margin) or margin < 0:
            raise ValueError(
                f"margin must be a non-negative fraction of the extent, got {margin!r}"
            )
        pad = margin * self.extent
        return self.bounds[0] - pad, self.bounds[1] + pad

    def extreme_points(self) -> FloatArray:
        """The six extreme reference points, rows ordered -x, +x, -y, +y, -z, +z.

        These are the thesis's six initial touches (Section 3.5.3: "the initial six samples are the
        true extreme points").
        """
        p = self.reference_points
        idx = []
        for axis in range(3):
            idx += [int(np.argmin(p[:, axis])), int(np.argmax(p[:, axis]))]
        return p[idx].copy()

    # ----------------------------------------------------------------------------------------
    # Implicit function
    # ----------------------------------------------------------------------------------------

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """Signed distance ``f`` (m): negative inside, zero on, positive outside (Eq. 3.1).

        Accepts ``(3,)`` or ``(..., 3)`` and returns the matching ``()`` or ``(...)`` shape.
        Analytic objects evaluate their exact field (see :mod:`tactile_envs.objects.sdf`), mesh
        files a precomputed grid by trilinear interpolation.
        """
        arr = np.asarray(points, dtype=np.float64)
        if arr.shape[-1:] != (3,):
            raise ValueError(f"points must have a last dimension of 3, got shape {arr.shape}")
        out = self.field.evaluate(arr.reshape(-1, 3))
        return out.reshape(arr.shape[:-1])

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Inside test ``f(x) < 0``."""
        return self.signed_distance(points) < 0.0

    def surface_normal(self, points: ArrayLike) -> FloatArray:
        """Unit outward normals ``grad f / |grad f|`` at ``points`` ``(N, 3)``."""
        p = as_points(points)
        eps = 1e-6 if self.is_analytic else 0.25 * self.field.spacing  # type: ignore[attr-defined]
        return self.field.normal(p, eps=eps)

    def sample_surface(
        self, n: int, seed: int | np.random.Generator = 0
    ) -> tuple[FloatArray, FloatArray]:
        """``n`` uniformly random surface points and their outward normals (area-weighted).

        For analytic objects the mesh samples are projected onto the exact surface (Newton steps),
        the normals being the field's gradient; for mesh files they are the face normals.
        """
        n = int(n)
        if n < 1:
            raise ValueError(f"n must be a positive number of points, got {n!r}")
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        tri = self._triangles
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        face = rng.choice(len(tri), size=n, p=area / area.sum())
        r1 = np.sqrt(rng.random(n))
        r2 = rng.random(n)
        t = tri[face]
        w = np.column_stack([1 - r1, r1 * (1 - r2), r1 * r2])
        pts = np.einsum("ij,ijk->ik", w, t)
        if self.is_analytic:
            pts = project_to_zero_set(self.field, pts)
            return pts, self.field.normal(pts)
        return pts, self.ray_caster.face_normals[face].copy()

    # ----------------------------------------------------------------------------------------
    # Ray casting
    # ----------------------------------------------------------------------------------------

    def ray_intersect(
        self, origin: ArrayLike, direction: ArrayLike, max_dist: float = np.inf
    ) -> RayHit:
        """First point where the ray ``origin + t direction``, ``0 <= t <= max_dist``, meets f = 0.

        Returns ``RayHit(hit, point, normal, distance)``; ``distance`` is along the unit direction.
        A ray that starts inside the object (``f(origin) <= 0``) is already in contact: it hits at
        distance 0 with the normal at the origin. Analytic objects are traced on their exact field
        (sphere tracing, then bisection: the hit is on the analytic surface to ~1e-12 m); mesh files
        are intersected with the triangles (Möller-Trumbore), the normal being the face normal.
        """
        o = np.asarray(origin, dtype=np.float64).reshape(-1)
        if o.shape != (3,):
            raise ValueError(f"origin must be 3 numbers, got {origin!r}")
        hit, pts, nrm, dist = self.ray_intersect_batch(
            o[None], np.asarray(direction)[None], max_dist
        )
        return RayHit(bool(hit[0]), pts[0], nrm[0], float(dist[0]))

    def ray_intersect_batch(
        self, origins: ArrayLike, directions: ArrayLike, max_dist: float | ArrayLike = np.inf
    ) -> tuple[NDArray[np.bool_], FloatArray, FloatArray, FloatArray]:
        """Vectorised :meth:`ray_intersect` for ``(N, 3)`` rays: (hit, point, normal, distance)."""
        o = as_points(origins, "origins")
        d = as_points(directions, "directions")
        if len(d) != len(o):
            raise ValueError(f"got {len(o)} origins but {len(d)} directions")
        norm = np.linalg.norm(d, axis=1)
        if np.any(~np.isfinite(norm)) or np.any(norm == 0):
            raise ValueError("directions must be finite and non-zero")
        d = d / norm[:, None]
        tmax = np.broadcast_to(np.asarray(max_dist, dtype=np.float64), (len(o),)).copy()
        if np.any(np.isnan(tmax)) or np.any(tmax < 0):
            raise ValueError(f"max_dist must be >= 0, got {max_dist!r}")
        if self.is_analytic:
            hit, t = self._trace_field(o, d, tmax)
            nrm = np.full((len(o), 3), np.nan)
        else:
            hit, t, nrm = self._trace_mesh(o, d, tmax)
        pts = np.full((len(o), 3), np.nan)
        dist = np.full(len(o), np.inf)
        if hit.any():
            pts[hit] = o[hit] + t[hit, None] * d[hit]
            dist[hit] = t[hit]
            if self.is_analytic:
                nrm[hit] = self.field.normal(pts[hit])
        return hit, pts, nrm, dist

    def line_intersect(
        self, point: ArrayLike, direction: ArrayLike, max_dist: float = np.inf
    ) -> RayHit:
        """Nearest point where the line ``point + t direction``, ``|t| <= max_dist``, meets f = 0.

        This is how the thesis's simulations turn a point chosen on the *estimated* surface into a
        touch: "the intersection point between the actual object surface and the normal vector"
        at that point (Section 3.5.3). ``point`` may be inside or outside the object, and the
        crossing nearest to it in either direction is returned, with ``distance = |t|``
        (``direction`` normalised). Unlike :meth:`ray_intersect`, a point inside the solid finds
        the surface where the line leaves it.
        """
        p = np.asarray(point, dtype=np.float64).reshape(-1)
        d = np.asarray(direction, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or d.shape != (3,):
            raise ValueError(f"point and direction must be 3 numbers, got {point!r}, {direction!r}")
        norm = np.linalg.norm(d)
        if not np.isfinite(norm) or norm == 0:
            raise ValueError(f"direction must be finite and non-zero, got {direction!r}")
        d = d / norm
        o = np.stack([p, p])
        dirs = np.stack([d, -d])
        tmax = np.full(2, float(max_dist))
        if np.isnan(tmax).any() or (tmax < 0).any():
            raise ValueError(f"max_dist must be >= 0, got {max_dist!r}")
        if self.is_analytic:
            hit, t = self._trace_field(o, dirs, tmax, exit_inside=True)
            nrm = np.full((2, 3), np.nan)
            if hit.any():
                nrm[hit] = self.field.normal(o[hit] + t[hit, None] * dirs[hit])
        else:
            hit, t, nrm = self._trace_mesh(o, dirs, tmax, exit_inside=True)
        if not hit.any():
            return RayHit(False, np.full(3, np.nan), np.full(3, np.nan), np.inf)
        k = int(np.argmin(np.where(hit, t, np.inf)))
        return RayHit(True, o[k] + t[k] * dirs[k], nrm[k], float(t[k]))

    def _trace_field(
        self, o: FloatArray, d: FloatArray, tmax: FloatArray, exit_inside: bool = False
    ) -> tuple[NDArray[np.bool_], FloatArray]:
        pad = 1e-3 * self.diagonal + 1e-9
        t0, t1 = ray_box(o, d, self.bounds[0] - pad, self.bounds[1] + pad)
        start = np.maximum(t0, 0.0)
        end = np.minimum(t1, tmax)
        inside = self.field.evaluate(o) <= 0.0
        start[inside] = 0.0
        if not exit_inside:
            end[inside] = 0.0
        return sphere_trace(
            self.field, o, d, start, end, min_step=1e-5 * self.diagonal, exit_inside=exit_inside
        )

    def _trace_mesh(
        self, o: FloatArray, d: FloatArray, tmax: FloatArray, exit_inside: bool = False
    ) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
        caster = self.ray_caster
        hit = np.zeros(len(o), dtype=bool)
        t = np.full(len(o), np.inf)
        normals = np.full((len(o), 3), np.nan)
        pad = 1e-6 * self.diagonal
        b0, b1 = ray_box(o, d, self.bounds[0] - pad, self.bounds[1] + pad)
        for i in range(len(o)):
            if b0[i] > b1[i] or b1[i] < 0 or b0[i] > tmax[i]:
                continue
            ts = caster.distances(o[i], d[i])
            j = int(np.argmin(ts))
            if not np.isfinite(ts[j]):
                continue
            n = caster.face_normals[j]
            if n @ d[i] > 0 and not exit_inside:  # the first crossing leaves: origin is inside
                hit[i], t[i], normals[i] = True, 0.0, self.surface_normal(o[i])[0]
            elif ts[j] <= tmax[i]:
                hit[i], t[i], normals[i] = True, ts[j], n
        return hit, t, normals
