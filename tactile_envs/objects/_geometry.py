"""Geometry kernels of the object library: meshing, sampling, ray casting, mesh SDF grids.

All of it is NumPy/SciPy/scikit-image/trimesh; nothing here knows about MuJoCo.
"""

from __future__ import annotations

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage
from skimage import measure

from tactile_envs.objects.sdf import SDF, as_points
from tactile_envs.sampling import farthest_point_sampling

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Nodes of a mesh-SDF grid are offset from the mesh bounds by this irrational fraction of a cell,
# so that scan lines practically never pass exactly through a mesh vertex or edge.
_GRID_JITTER = 0.31830988618


def away_from_zero(volume: FloatArray, spacing: float) -> FloatArray:
    """Push grid values within 1e-3 cells of zero off it (zeros count as outside).

    Marching cubes puts a vertex exactly on a node whose value is 0 for every edge meeting there;
    such coincident vertices merge into a non-manifold pinch. Moving the value by at most 1e-3 of
    a cell keeps the vertices apart and the surface where it was.
    """
    eps = 1e-3 * spacing
    small = np.abs(volume) < eps
    return np.where(small, np.where(volume < 0, -eps, eps), volume)


# ---------------------------------------------------------------------------------------------
# Meshing an analytic field
# ---------------------------------------------------------------------------------------------


def evaluate_on_grid(field: SDF, axes: tuple[FloatArray, FloatArray, FloatArray]) -> FloatArray:
    """Evaluate ``field`` on the tensor grid of ``axes`` (ij indexing), slab by slab."""
    xs, ys, zs = axes
    out = np.empty((len(xs), len(ys), len(zs)))
    yy, zz = np.meshgrid(ys, zs, indexing="ij")
    yz = np.column_stack([yy.ravel(), zz.ravel()])
    slab = max(1, 400_000 // max(len(yz), 1))
    for start in range(0, len(xs), slab):
        x = xs[start : start + slab]
        pts = np.column_stack([np.repeat(x, len(yz)), np.tile(yz, (len(x), 1))])
        out[start : start + len(x)] = field.evaluate(pts).reshape(len(x), len(ys), len(zs))
    return out


def mesh_from_field(
    field: SDF, lo: ArrayLike, hi: ArrayLike, spacing: float
) -> tuple[FloatArray, IntArray]:
    """Zero level set of ``field`` in the box ``[lo, hi]`` by marching cubes (Lewiner).

    The box is padded by two cells so the level set is closed; faces are wound so that their normals
    point outward (towards increasing ``f``; skimage's own convention is the reverse).
    Should marching cubes emit a non-manifold edge (two sheets touching within a cell), the grid is
    shifted by a fraction of a cell and the surface extracted again.
    """
    lo0 = np.asarray(lo, dtype=np.float64)
    hi0 = np.asarray(hi, dtype=np.float64)
    for attempt in range(4):
        # The jitter keeps grid nodes off planar faces (e.g. a flat bottom at z = 0), where exact
        # zeros would make marching cubes emit zero-volume slivers.
        start = lo0 - (2.0 + _GRID_JITTER * (1 + attempt)) * spacing
        n = np.ceil((hi0 + 2.0 * spacing - start) / spacing).astype(int) + 1
        axes = tuple(start[i] + spacing * np.arange(n[i]) for i in range(3))
        volume = away_from_zero(evaluate_on_grid(field, axes), spacing)  # type: ignore[arg-type]
        if not (volume.min() < 0.0 < volume.max()):
            raise ValueError("the field has no zero crossing in the meshing box")
        verts, faces, _, _ = measure.marching_cubes(
            volume, level=0.0, spacing=(spacing,) * 3, allow_degenerate=False
        )
        mesh = trimesh.Trimesh(verts + start, faces, process=True)
        if not mesh.is_watertight:  # drop zero-volume slivers, keep every real piece
            total = abs(mesh.volume)
            parts = mesh.split(only_watertight=False)
            mesh = trimesh.util.concatenate([q for q in parts if abs(q.volume) > 1e-6 * total])
        if mesh.is_watertight:
            break
    if mesh.volume < 0:
        mesh.invert()
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def _decimate_one(mesh: trimesh.Trimesh, target: int) -> trimesh.Trimesh | None:
    # Lower aggression collapses more conservatively; thin parts need it to stay manifold.
    for aggression in (7, 3, 1):
        try:
            simple = mesh.simplify_quadric_decimation(
                face_count=max(int(target), 4), aggression=aggression
            )
        except (ImportError, ModuleNotFoundError, ValueError):
            return None
        simple.merge_vertices()
        simple.remove_unreferenced_vertices()
        if simple.is_watertight and simple.is_winding_consistent and simple.volume > 0:
            return simple
    return None


def decimate(
    vertices: FloatArray, faces: IntArray, max_faces: int | None
) -> tuple[FloatArray, IntArray, str]:
    """Quadric decimation to at most ``max_faces`` faces, kept only if the result stays watertight.

    Uses trimesh's ``simplify_quadric_decimation`` (backend: the optional ``fast_simplification``
    package), one connected part at a time with face budgets proportional to the parts' sizes (so
    that nearby parts are not collapsed into each other). Returns the mesh and a note.
    """
    if max_faces is None or len(faces) <= max_faces:
        return vertices, faces, "not decimated"
    try:
        import fast_simplification  # noqa: F401
    except ImportError:
        return vertices, faces, "not decimated (optional package fast_simplification missing)"
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    parts = mesh.split(only_watertight=False) if mesh.body_count > 1 else [mesh]
    out = []
    for part in parts:
        budget = int(max_faces * len(part.faces) / len(faces))
        if len(part.faces) <= budget or budget < 100:
            out.append(part)
            continue
        simple = _decimate_one(part, budget)
        if simple is None:
            return vertices, faces, "not decimated (decimation broke watertightness)"
        out.append(simple)
    merged = trimesh.util.concatenate(out) if len(out) > 1 else out[0]
    return (
        np.asarray(merged.vertices, dtype=np.float64),
        np.asarray(merged.faces, dtype=np.int64),
        f"decimated {len(faces)} -> {len(merged.faces)} faces",
    )


# ---------------------------------------------------------------------------------------------
# Reference points
# ---------------------------------------------------------------------------------------------


def sample_surface_even(
    vertices: FloatArray, faces: IntArray, n: int, seed: int, oversample: int = 3
) -> tuple[FloatArray, IntArray]:
    """``n`` evenly spread surface points: area-weighted samples thinned by farthest-point picks."""
    rng = np.random.default_rng(seed)
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    m = max(n * oversample, n)
    face_idx = rng.choice(len(faces), size=m, p=area / area.sum())
    r1 = np.sqrt(rng.random(m))
    r2 = rng.random(m)
    t = tri[face_idx]
    pts = (
        (1 - r1)[:, None] * t[:, 0]
        + (r1 * (1 - r2))[:, None] * t[:, 1]
        + (r1 * r2)[:, None] * t[:, 2]
    )
    if n >= m:
        keep = np.arange(m)
    else:  # float32 distances: the reference sets are large, and FPS dominates object loading
        keep = farthest_point_sampling(pts, n, start=rng.integers(m), dtype=np.float32)
    return pts[keep], face_idx[keep]


def project_to_zero_set(field: SDF, points: FloatArray, iterations: int = 4) -> FloatArray:
    """Newton projection ``p <- p - f(p) grad f / |grad f|^2`` onto the zero level set."""
    p = points.copy()
    for _ in range(iterations):
        f = field.evaluate(p)
        g = field.gradient(p)
        g2 = np.maximum(np.sum(g * g, axis=1), 1e-12)
        p -= (f / g2)[:, None] * g
    return p


# ---------------------------------------------------------------------------------------------
# Ray casting
# ---------------------------------------------------------------------------------------------


def ray_box(
    origins: FloatArray, dirs: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Slab test: entry and exit parameters of rays ``o + t d`` through the box (t0 > t1: miss)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
        ta = (lo - origins) * inv
        tb = (hi - origins) * inv
    ta = np.where(np.isnan(ta), -np.inf, ta)
    tb = np.where(np.isnan(tb), np.inf, tb)
    t0 = np.max(np.minimum(ta, tb), axis=1)
    t1 = np.min(np.maximum(ta, tb), axis=1)
    return t0, t1


def sphere_trace(
    field: SDF,
    origins: FloatArray,
    dirs: FloatArray,
    t_start: FloatArray,
    t_end: FloatArray,
    min_step: float,
    max_iter: int = 4000,
    tol: float = 1e-12,
    exit_inside: bool = False,
) -> tuple[NDArray[np.bool_], FloatArray]:
    """First zero crossing of ``f(o + t d)`` for ``t`` in ``[t_start, t_end]``.

    Conservative sphere tracing (step ``max(0.9 |f|, min_step)``) until the sign of ``f`` changes,
    then the bracketing interval is shrunk to ``tol`` by the Illinois variant of regula falsi
    (superlinear, typically 5-8 evaluations where bisection needs ~40). Returns (hit, t). A ray
    whose start is inside (``f <= 0``) hits at ``t_start``, unless ``exit_inside``: then it is
    traced to the point where it leaves the solid.
    """
    n = len(origins)
    t = t_start.copy()
    done = t_start > t_end
    lo_t = t.copy()
    hi_t = t.copy()
    f_lo = np.zeros(n)
    f_hi = np.zeros(n)
    f = np.full(n, np.inf)
    sgn = np.ones(n)
    active = ~done
    if active.any():
        f[active] = field.evaluate(origins[active] + t[active, None] * dirs[active])
        if exit_inside:  # trace g = -f from inside, so "g <= 0" is the exit crossing
            sgn[active] = np.where(f[active] < 0.0, -1.0, 1.0)
            f[active] *= sgn[active]
    crossed = active & (f <= 0.0)
    active &= ~crossed
    for _ in range(max_iter):
        if not active.any():
            break
        idx = np.flatnonzero(active)
        t_new = t[idx] + np.maximum(0.9 * f[idx], min_step)
        beyond = t_new > t_end[idx]
        t_new = np.minimum(t_new, t_end[idx])
        f_new = sgn[idx] * field.evaluate(origins[idx] + t_new[:, None] * dirs[idx])
        inside = f_new <= 0.0
        j = idx[inside]
        lo_t[j], f_lo[j] = t[j], f[j]
        hi_t[j], f_hi[j] = t_new[inside], f_new[inside]
        crossed[j] = True
        t[idx] = t_new
        f[idx] = f_new
        active[idx[inside | beyond]] = False
    # Refine brackets [lo, hi] with f(lo) > 0 >= f(hi); rays that started inside have lo == hi.
    idx = np.flatnonzero(crossed & (hi_t > lo_t))
    a, b = lo_t[idx], hi_t[idx]
    fa, fb = f_lo[idx], f_hi[idx]
    side = np.zeros(len(idx), dtype=np.int8)
    o, d, sg = origins[idx], dirs[idx], sgn[idx]
    for _ in range(100):
        todo = (b - a) > tol
        if not todo.any():
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            m = b - fb * (b - a) / (fb - fa)
        bad = ~np.isfinite(m) | (m <= a) | (m >= b)
        m = np.where(bad, 0.5 * (a + b), m)
        k = np.flatnonzero(todo)
        fm = sg[k] * field.evaluate(o[k] + m[k, None] * d[k])
        pos = fm > 0.0
        # Illinois: halve the function value of an end point kept twice in a row.
        ka, kb = k[pos], k[~pos]
        fb[ka] = np.where(side[ka] == 1, 0.5 * fb[ka], fb[ka])
        fa[kb] = np.where(side[kb] == -1, 0.5 * fa[kb], fa[kb])
        a[ka], fa[ka], side[ka] = m[ka], fm[pos], 1
        b[kb], fb[kb], side[kb] = m[kb], fm[~pos], -1
        exact = kb[fm[~pos] == 0.0]
        a[exact] = b[exact]
    t[idx] = b
    t[crossed & (hi_t <= lo_t)] = lo_t[crossed & (hi_t <= lo_t)]
    return crossed, t


# ---------------------------------------------------------------------------------------------
# Mesh signed distance on a grid
# ---------------------------------------------------------------------------------------------


def closest_point_on_triangles(
    p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray
) -> FloatArray:
    """Closest points on triangles ``(a, b, c)`` to points ``p`` (row-wise; Ericson 2005, 5.1.5)."""

    def dot(x: FloatArray, y: FloatArray) -> FloatArray:
        return np.einsum("ij,ij->i", x, y)

    ab = b - a
    ac = c - a
    ap = p - a
    d1 = dot(ab, ap)
    d2 = dot(ac, ap)
    bp = p - b
    d3 = dot(ab, bp)
    d4 = dot(ac, bp)
    cp = p - c
    d5 = dot(ab, cp)
    d6 = dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_in = np.where(denom != 0, vb / denom, 0.0)
        w_in = np.where(denom != 0, vc / denom, 0.0)
        out = a + ab * v_in[:, None] + ac * w_in[:, None]
        # Edge regions, then vertex regions, so the vertex tests take priority (as in Ericson).
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        m = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
        out = np.where(m[:, None], b + (c - b) * np.nan_to_num(t_bc)[:, None], out)
        t_ac = d2 / (d2 - d6)
        m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        out = np.where(m[:, None], a + ac * np.nan_to_num(t_ac)[:, None], out)
        t_ab = d1 / (d1 - d3)
        m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        out = np.where(m[:, None], a + ab * np.nan_to_num(t_ab)[:, None], out)
    out = np.where(((d6 >= 0) & (d5 <= d6))[:, None], c, out)
    out = np.where(((d3 >= 0) & (d4 <= d3))[:, None], b, out)
    out = np.where(((d1 <= 0) & (d2 <= 0))[:, None], a, out)
    return out


def _enumerate_boxes(lo_idx: IntArray, hi_idx: IntArray) -> tuple[IntArray, IntArray]:
    """All integer points of per-row boxes ``[lo_idx, hi_idx]``: (row of each point, points)."""
    counts = np.maximum(hi_idx - lo_idx + 1, 0)
    per_row = np.prod(counts, axis=1)
    rows = np.repeat(np.arange(len(lo_idx)), per_row)
    starts = np.concatenate([[0], np.cumsum(per_row)[:-1]])
    local = np.arange(per_row.sum()) - np.repeat(starts, per_row)
    c = counts[rows]
    dims = c.shape[1]
    pts = np.empty((len(rows), dims), dtype=np.int64)
    for axis in range(dims - 1, -1, -1):
        pts[:, axis] = local % c[:, axis] + lo_idx[rows, axis]
        local = local // c[:, axis]
    return rows, pts


def _parity_inside(
    tri_idx: FloatArray, shape: tuple[int, int, int], axis: int
) -> NDArray[np.bool_]:
    """Inside test by crossing parity along grid lines parallel to ``axis`` (index coordinates)."""
    u, v = [i for i in range(3) if i != axis]
    pu = tri_idx[:, :, u]
    pv = tri_idx[:, :, v]
    lo = np.column_stack([np.ceil(pu.min(1)), np.ceil(pv.min(1))]).astype(np.int64)
    hi = np.column_stack([np.floor(pu.max(1)), np.floor(pv.max(1))]).astype(np.int64)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [shape[u] - 1, shape[v] - 1])
    events = np.zeros((shape[u], shape[v], shape[axis] + 1), dtype=np.int32)
    chunk = 20000
    for s in range(0, len(tri_idx), chunk):
        rows, pts = _enumerate_boxes(lo[s : s + chunk], hi[s : s + chunk])
        if len(rows) == 0:
            continue
        rows = rows + s
        qx = pts[:, 0].astype(np.float64)
        qy = pts[:, 1].astype(np.float64)
        ax, ay = pu[rows, 0], pv[rows, 0]
        bx, by = pu[rows, 1], pv[rows, 1]
        cx, cy = pu[rows, 2], pv[rows, 2]
        det = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)
        with np.errstate(divide="ignore", invalid="ignore"):
            wb = ((qx - ax) * (cy - ay) - (cx - ax) * (qy - ay)) / det
            wc = ((bx - ax) * (qy - ay) - (qx - ax) * (by - ay)) / det
            wa = 1.0 - wb - wc
        ok = (det != 0) & (wa >= 0) & (wb >= 0) & (wc >= 0)
        w = tri_idx[rows[ok], :, axis]
        t = wa[ok] * w[:, 0] + wb[ok] * w[:, 1] + wc[ok] * w[:, 2]
        k = np.clip(np.floor(t).astype(np.int64) + 1, 0, shape[axis])
        np.add.at(events, (pts[ok, 0], pts[ok, 1], k), 1)
    crossings = np.cumsum(events[:, :, :-1], axis=2)
    inside = (crossings % 2) == 1
    order = np.argsort([u, v, axis])
    return np.transpose(inside, order)


def mesh_sdf_grid(
    vertices: FloatArray,
    faces: IntArray,
    lo: FloatArray,
    spacing: float,
    shape: tuple[int, int, int],
    band: float = 1.5,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Signed distance of a triangle mesh sampled on a regular grid (negative inside).

    Sign: crossing parity along grid lines in x, y and z, combined by majority vote (robust to a
    stray degenerate crossing and, for a mesh with small holes, to lines leaking through them).
    Magnitude: exact point-triangle distances (Ericson) for every node within ``band`` cells of a
    triangle's bounding box; farther nodes get the distance to their nearest band node (Euclidean
    distance transform) plus that node's distance, an upper bound that is tight away from the band.
    Returns (values, inside mask).
    """
    tri = vertices[faces]
    tri_idx = (tri - lo) / spacing
    votes = sum(_parity_inside(tri_idx, shape, axis).astype(np.int8) for axis in range(3))
    inside = votes >= 2

    dist = np.full(shape, np.inf)
    flat = dist.reshape(-1)
    tmin = np.ceil(tri_idx.min(axis=1) - band).astype(np.int64)
    tmax = np.floor(tri_idx.max(axis=1) + band).astype(np.int64)
    tmin = np.maximum(tmin, 0)
    tmax = np.minimum(tmax, np.asarray(shape) - 1)
    per = np.prod(np.maximum(tmax - tmin + 1, 0), axis=1)
    start = 0
    budget = 1_500_000
    while start < len(tri):
        stop = start + max(1, int(np.searchsorted(np.cumsum(per[start:]), budget)))
        rows, pts = _enumerate_boxes(tmin[start:stop], tmax[start:stop])
        rows = rows + start
        p = lo + pts * spacing
        t = tri[rows]
        cp = closest_point_on_triangles(p, t[:, 0], t[:, 1], t[:, 2])
        d = np.linalg.norm(p - cp, axis=1)
        lin = np.ravel_multi_index(pts.T, shape)
        np.minimum.at(flat, lin, d)
        start = stop
    known = np.isfinite(dist)
    if not known.all():
        edt, indices = ndimage.distance_transform_edt(~known, sampling=spacing, return_indices=True)
        far = dist[tuple(indices)] + edt
        dist = np.where(known, dist, far)
    return np.where(inside, -dist, dist), inside


class GridSDF(SDF):
    """A signed distance sampled on a regular grid, evaluated by trilinear interpolation.

    Outside the grid box the value at the nearest box point plus the distance to the box is returned
    (the object lies well inside the box, so such points are correctly outside). Accuracy: exact
    where the distance is linear across a cell (flat faces), second order on smooth parts, up to
    ~0.4 cell within a cell of a sharp edge; raise the grid resolution where that matters.
    """

    def __init__(self, values: FloatArray, lo: ArrayLike, spacing: float) -> None:
        # float32 storage: half the memory and pickle size, ~1e-8 m rounding at object scale.
        self.values = np.asarray(values, dtype=np.float32)
        self.values.setflags(write=False)
        self.lo = np.asarray(lo, dtype=np.float64)
        self.spacing = float(spacing)
        self.shape = np.asarray(self.values.shape)
        self.hi = self.lo + (self.shape - 1) * self.spacing

    def evaluate(self, p: FloatArray) -> FloatArray:
        p = as_points(p)
        clamped = np.clip(p, self.lo, self.hi)
        extra = np.linalg.norm(p - clamped, axis=1)
        g = (clamped - self.lo) / self.spacing
        i0 = np.clip(np.floor(g).astype(np.int64), 0, self.shape - 2)
        f = g - i0
        v = self.values  # float32 gathers, promoted to float64 by the float64 weights
        x, y, z = i0[:, 0], i0[:, 1], i0[:, 2]
        fx, fy, fz = f[:, 0], f[:, 1], f[:, 2]
        c00 = v[x, y, z] * (1 - fx) + v[x + 1, y, z] * fx
        c10 = v[x, y + 1, z] * (1 - fx) + v[x + 1, y + 1, z] * fx
        c01 = v[x, y, z + 1] * (1 - fx) + v[x + 1, y, z + 1] * fx
        c11 = v[x, y + 1, z + 1] * (1 - fx) + v[x + 1, y + 1, z + 1] * fx
        c0 = c00 * (1 - fy) + c10 * fy
        c1 = c01 * (1 - fy) + c11 * fy
        return c0 * (1 - fz) + c1 * fz + extra
