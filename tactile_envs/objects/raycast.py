"""Ray casting against an object's triangle mesh, without a simulator.

A ray touch (the exploration env's default touch model) only asks where a line first meets the
object's surface and with which face normal. Building a MuJoCo scene of the whole robot for that
(model compile, pad sensors, collision octree: hundreds of milliseconds per object) is what made
every reset on a new object slow. :class:`MeshRayCaster` answers the same question from the mesh
alone, with the Moller-Trumbore test vectorised over the triangles of the leaf boxes the ray
crosses (the triangles grouped into boxes of 64 by median splits once per object; a few
milliseconds to build):

* ``distance`` is the smallest ``t >= 0`` with ``origin + t u`` on a triangle (``-1`` when the
  line meets none), in units of ``|u|``;
* ``normal`` is that triangle's unit geometric normal ``(v1 - v0) x (v2 - v0)``, outward for an
  outward-wound mesh; so ``dot(normal, u) > 0`` means the ray left the solid through that face,
  i.e. its origin lies inside (the "standoff inside the object" check).

Both faces of a triangle count (no back-face culling), as in :func:`mujoco.mj_rayMesh`, and the
results agree with it on the same mesh to float32 rounding of MuJoCo's vertices (``tests/``
compares them on random rays). Rays are given in the mesh's own frame; a caller with a placed
object maps the ray by the inverse pose (:meth:`cast_world`), so one caster serves every pose.

:meth:`MeshRayCaster.sphere_cast` sweeps a sphere instead of a point along the line: a fingertip
of radius ``r`` first touches the mesh where the line's distance to the surface first falls to
``r``. Per triangle that is the earliest of three exact contacts, each a root of a linear or
quadratic equation in ``t``: the sphere on the face's plane with its foot inside the triangle,
the sphere on one of the three edges (a ray against a capsule's cylinder, the foot inside the
segment) and the sphere on a vertex (a ray against a sphere). The same leaf boxes, grown by
``r``, cull the triangles first.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MeshRayCaster"]

# Triangles whose |det| is below this (relative to the edge lengths) are parallel to the ray.
_PARALLEL = 1e-12
# Triangles per leaf box of the two-level cull in :meth:`MeshRayCaster.cast`.
_LEAF_SIZE = 64


class MeshRayCaster:
    """First hit of a ray on a triangle mesh (see the module docstring).

    Parameters
    ----------
    vertices:
        (V, 3) mesh vertices.
    faces:
        (F, 3) vertex indices, wound outward.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        v = np.asarray(vertices, dtype=np.float64)
        f = np.asarray(faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
            raise ValueError(
                "a ray caster needs (V, 3) vertices and a non-empty (F, 3) face array, got "
                f"shapes {v.shape} and {f.shape}"
            )
        if f.min() < 0 or f.max() >= len(v):
            raise ValueError(f"face indices must lie in [0, {len(v)}), got {f.min()}..{f.max()}")
        tri = v[f]
        self.v0 = np.ascontiguousarray(tri[:, 0])
        self.e1 = np.ascontiguousarray(tri[:, 1] - tri[:, 0])
        self.e2 = np.ascontiguousarray(tri[:, 2] - tri[:, 0])
        n = np.cross(self.e1, self.e2)
        self.face_normals = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        self._eps = _PARALLEL * float(np.mean(np.linalg.norm(self.e1, axis=1))) ** 2
        self._build_leaves(tri)

    def _build_leaves(self, tri: np.ndarray) -> None:
        """Group the triangles into spatially compact leaves of at most :data:`_LEAF_SIZE`
        (median splits of the centroids along their widest axis), each with its bounding box:
        a ray is tested against the boxes first and only the triangles of the boxes it crosses
        go through Moller-Trumbore (the same per-triangle arithmetic, so the same hits)."""
        centroids = tri.mean(axis=1)
        leaves = [np.arange(len(tri))]
        done: list[np.ndarray] = []
        while leaves:
            idx = leaves.pop()
            if len(idx) <= _LEAF_SIZE:
                done.append(idx)
                continue
            c = centroids[idx]
            axis = int(np.argmax(np.ptp(c, axis=0)))
            half = len(idx) // 2
            part = np.argpartition(c[:, axis], half)
            leaves += [idx[part[:half]], idx[part[half:]]]
        self._order = np.concatenate(done)
        self._sizes = np.array([len(d) for d in done])
        lo = np.array([tri[d].reshape(-1, 3).min(axis=0) for d in done])
        hi = np.array([tri[d].reshape(-1, 3).max(axis=0) for d in done])
        pad = 1e-9 * (1.0 + float(np.max(np.abs(tri))))  # boxes never cut off a hit by rounding
        self._box_lo, self._box_hi = lo - pad, hi + pad
        self._leaf_v0 = self.v0[self._order]
        self._leaf_e1 = self.e1[self._order]
        self._leaf_e2 = self.e2[self._order]

    @property
    def n_faces(self) -> int:
        """Number of triangles."""
        return len(self.v0)

    def distances(self, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Ray parameter ``t >= 0`` of every triangle the ray meets (``inf`` where it misses):
        the Moller-Trumbore test, vectorised over the triangles."""
        o = np.asarray(origin, dtype=np.float64)
        d = np.asarray(direction, dtype=np.float64)
        return self._moller_trumbore(o, d, self.v0, self.e1, self.e2)

    def _moller_trumbore(
        self, o: np.ndarray, d: np.ndarray, v0: np.ndarray, e1: np.ndarray, e2: np.ndarray
    ) -> np.ndarray:
        # pvec = d x e2 and qvec = tvec x e1, written out per component (no (F, 3) temporaries
        # from np.cross's moveaxis): about 2x faster on 5,000 triangles.
        px = d[1] * e2[:, 2] - d[2] * e2[:, 1]
        py = d[2] * e2[:, 0] - d[0] * e2[:, 2]
        pz = d[0] * e2[:, 1] - d[1] * e2[:, 0]
        det = e1[:, 0] * px + e1[:, 1] * py + e1[:, 2] * pz
        tx = o[0] - v0[:, 0]
        ty = o[1] - v0[:, 1]
        tz = o[2] - v0[:, 2]
        ok = np.abs(det) > self._eps
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(ok, 1.0 / det, 0.0)
            u = (tx * px + ty * py + tz * pz) * inv
            ok &= (u >= 0.0) & (u <= 1.0)
            qx = ty * e1[:, 2] - tz * e1[:, 1]
            qy = tz * e1[:, 0] - tx * e1[:, 2]
            qz = tx * e1[:, 1] - ty * e1[:, 0]
            v = (d[0] * qx + d[1] * qy + d[2] * qz) * inv
            ok &= (v >= 0.0) & (u + v <= 1.0)
            t = (e2[:, 0] * qx + e2[:, 1] * qy + e2[:, 2] * qz) * inv
        ok &= t >= 0.0
        return np.where(ok, t, np.inf)

    def cast(self, origin: np.ndarray, direction: np.ndarray) -> tuple[float, np.ndarray | None]:
        """``(distance, normal)`` of the first hit of the ray ``origin + t direction``, ``t >= 0``.

        ``distance`` is in units of ``|direction|`` (``-1.0`` and ``None`` for no hit); ``normal``
        is the hit triangle's unit normal (a fresh array), in the mesh's frame.
        """
        o = np.asarray(origin, dtype=np.float64)
        d = np.asarray(direction, dtype=np.float64)
        # Slab test of the leaf boxes; a leaf the ray's line misses (or passes behind the
        # origin) holds no hit with t >= 0.
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t0 = (self._box_lo - o) * inv
            t1 = (self._box_hi - o) * inv
        near = np.nanmax(np.minimum(t0, t1), axis=1)
        far = np.nanmin(np.maximum(t0, t1), axis=1)
        crossed = (far >= np.maximum(near, 0.0)) | np.isnan(far)
        if not crossed.any():
            return -1.0, None
        take = np.repeat(crossed, self._sizes)
        t = self._moller_trumbore(
            o, d, self._leaf_v0[take], self._leaf_e1[take], self._leaf_e2[take]
        )
        j = int(np.argmin(t))
        if not np.isfinite(t[j]):
            return -1.0, None
        i = int(self._order[take][j])
        return float(t[j]), self.face_normals[i].copy()

    def _candidates(self, o: np.ndarray, d: np.ndarray, pad: float) -> np.ndarray:
        """Indices (into the leaf order) of the triangles in leaf boxes, grown by ``pad``, that
        the ray ``o + t d`` (``t >= 0``) crosses."""
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t0 = (self._box_lo - pad - o) * inv
            t1 = (self._box_hi + pad - o) * inv
        near = np.nanmax(np.minimum(t0, t1), axis=1)
        far = np.nanmin(np.maximum(t0, t1), axis=1)
        crossed = (far >= np.maximum(near, 0.0)) | np.isnan(far)
        return np.flatnonzero(np.repeat(crossed, self._sizes))

    def sphere_cast(
        self, origin: np.ndarray, direction: np.ndarray, radius: float
    ) -> tuple[float, np.ndarray | None, np.ndarray | None]:
        """First contact of a sphere of ``radius`` whose centre moves along ``origin + t
        direction``, ``t >= 0`` (module docstring).

        Returns ``(distance, point, normal)``: ``distance`` the centre's travel at first contact
        (units of ``|direction|``; ``-1.0`` when it touches nothing, ``0.0`` when the sphere
        already overlaps the mesh at ``origin``), ``point`` the touched point of the mesh and
        ``normal`` the unit contact normal, from that point to the sphere's centre (the
        outward surface normal for a sphere outside the solid), both in the mesh's frame.
        """
        r = float(radius)
        if not (np.isfinite(r) and r > 0):
            raise ValueError(f"radius must be a finite number > 0 (m), got {radius!r}")
        o = np.asarray(origin, dtype=np.float64)
        d = np.asarray(direction, dtype=np.float64)
        scale = float(np.linalg.norm(d))
        if not scale > 0:
            raise ValueError(f"direction must be non-zero, got {direction!r}")
        d = d / scale
        idx = self._candidates(o, d, r)
        if len(idx) == 0:
            return -1.0, None, None
        v0 = self._leaf_v0[idx]
        e1, e2 = self._leaf_e1[idx], self._leaf_e2[idx]
        n = self.face_normals[self._order[idx]]
        verts = np.stack([v0, v0 + e1, v0 + e2], axis=1)  # (m, 3, 3)
        best_t = np.full(len(idx), np.inf)
        best_q = np.zeros((len(idx), 3))
        overlap = False

        def keep(t: np.ndarray, q: np.ndarray, ok: np.ndarray) -> None:
            better = ok & (t < best_t)
            best_t[better] = t[better]
            best_q[better] = q[better]

        # the face: the centre at distance r from the plane, the foot inside the triangle
        s0 = np.einsum("ij,ij->i", o - v0, n)
        sd = n @ d
        side = np.where(s0 >= 0.0, 1.0, -1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_face = (s0 - side * r) / -sd
        t_face = np.where(np.isfinite(t_face), t_face, -1.0)  # moving parallel to the plane
        d11, d12, d22 = (np.einsum("ij,ij->i", a, b) for a, b in ((e1, e1), (e1, e2), (e2, e2)))
        den = d11 * d22 - d12 * d12

        def foot_inside(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """The centre's foot on each face's plane at ``t`` and whether it is in the face."""
            foot = o + t[:, None] * d - (s0 + sd * t)[:, None] * n
            w1, w2 = np.einsum("ij,ij->i", foot - v0, e1), np.einsum("ij,ij->i", foot - v0, e2)
            with np.errstate(divide="ignore", invalid="ignore"):
                bu = (d22 * w1 - d12 * w2) / den
                bv = (d11 * w2 - d12 * w1) / den
            return foot, (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (den > 0)

        foot, inside = foot_inside(t_face)
        keep(t_face, foot, inside & (np.abs(s0) >= r) & (side * sd < 0) & (t_face >= 0))
        overlap |= bool(np.any(foot_inside(np.zeros(len(idx)))[1] & (np.abs(s0) < r)))

        # the edges (ray against the segment's cylinder) and the vertices (against spheres)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            pa, e = verts[:, a], verts[:, b] - verts[:, a]
            length = np.linalg.norm(e, axis=1)
            eh = e / np.maximum(length, 1e-300)[:, None]
            w = o - pa
            dp = d - (eh @ d)[:, None] * eh
            wp = w - np.einsum("ij,ij->i", w, eh)[:, None] * eh
            qa, qb = np.einsum("ij,ij->i", dp, dp), np.einsum("ij,ij->i", wp, dp)
            qc = np.einsum("ij,ij->i", wp, wp) - r * r
            with np.errstate(invalid="ignore", divide="ignore"):
                t = (-qb - np.sqrt(qb * qb - qa * qc)) / qa
            along = np.einsum("ij,ij->i", w + t[:, None] * d, eh)
            keep(t, pa + along[:, None] * eh, (t >= 0) & (along >= 0) & (along <= length))
            along0 = np.einsum("ij,ij->i", w, eh)
            overlap |= bool(np.any((qc < 0) & (along0 >= 0) & (along0 <= length)))
        for a in range(3):
            w = o - verts[:, a]
            qb, qc = w @ d, np.einsum("ij,ij->i", w, w) - r * r
            with np.errstate(invalid="ignore"):
                t = -qb - np.sqrt(qb * qb - qc)
            keep(t, verts[:, a], t >= 0)
            overlap |= bool(np.any(qc < 0))
        if overlap:
            return 0.0, None, None
        j = int(np.argmin(best_t))
        if not np.isfinite(best_t[j]):
            return -1.0, None, None
        t = float(best_t[j])
        point = best_q[j].copy()
        normal = o + t * d - point
        return t / scale, point, normal / np.linalg.norm(normal)

    def cast_world(
        self, origin: np.ndarray, direction: np.ndarray, pose: np.ndarray
    ) -> tuple[float, np.ndarray | None]:
        """:meth:`cast` for a ray in world coordinates on the mesh placed at ``pose`` (4, 4,
        rigid); the normal is returned in world coordinates."""
        rot, pos = pose[:3, :3], pose[:3, 3]
        o = (np.asarray(origin, dtype=np.float64) - pos) @ rot
        d = np.asarray(direction, dtype=np.float64) @ rot
        dist, normal = self.cast(o, d)
        return dist, (None if normal is None else rot @ normal)
