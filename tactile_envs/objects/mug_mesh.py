"""Users' own mugs: a mug mesh file read as a :class:`~tactile_envs.objects.mugs.MugObject`.

The file is in metres, z up, the mug standing on z = 0 (any yaw, the handle anywhere around). It
is loaded with the repo's mesh loading (:func:`~tactile_envs.objects.mesh_io.load_mesh_object`,
watertight check, signed-distance grid; its true size is kept) and the grasp tasks' attributes
are found from the shape:

1. **Body axis**: the surface is sampled densely (area-weighted) and cut into height bands
   (5-97% of the height); in each band a circle is fitted to the horizontal points (algebraic
   fit, refitted without the points more than 2.5 robust deviations off it, so the handle and the
   inner wall do not pull it); the axis is the median of the band centres.
2. **Outer profile**: per band, the largest radius in each of 72 angular sectors (the outer
   surface, or the handle where it is) is fitted by a Fourier series of the angle up to the 4th
   harmonic (an ellipse, a rounded square and a small offset are all such series), robustly: the
   sectors more than 2.5 mm above the fit are dropped and it is fitted again.
3. **Handle**: the (band, sector) cells whose largest radius stands more than 5 mm out of the
   body's fit. Their excess-weighted mean direction is the handle direction; the points beyond
   the fit give the handle's height span and reach.
4. **Dims**: ``L`` = the body's widest extent along the handle direction, ``W`` across it (both
   from the fitted profile, so without the handle), ``H`` = the mesh height; the wall thickness
   and the bottom from rays cast from inside the cup.
5. **Collision**: the repo's convex decomposition
   (:func:`~tactile_envs.objects.decompose.convex_decomposition`); a piece whose centroid lies
   beyond the body's fit is labelled ``handle``, one near the axis and low ``bottom``, the others
   ``wall`` (the grasp scoring's handle and lip contacts read these labels).

Not a mug: :class:`NotAMugError` (a ``ValueError``) when there is no near-axisymmetric body (the
profile fit leaves more than 3 mm RMS, or fewer than 75% of a band's sectors within 2.5 mm of
it), no cavity (the axis at 60% height is inside the solid),
no handle (no cell stands out), or an ambiguous one (the standing-out cells are spread around).
A file that cannot be read, or is not watertight, raises the loader's
:class:`~tactile_envs.objects.mesh_io.MeshLoadError`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from tactile_envs.objects.decompose import convex_decomposition
from tactile_envs.objects.mesh_io import _read, load_mesh_object
from tactile_envs.objects.mugs import MugObject

FloatArray = NDArray[np.float64]

__all__ = ["MeshMugObject", "NotAMugError", "load_mug_mesh"]

_N_SAMPLES = 60000
_N_BANDS = 14
_N_SECTORS = 72
_HARMONICS = 4
_HANDLE_EXCESS = 0.005
_INLIER = 0.0025
_MAX_RMS = 0.003


class NotAMugError(ValueError):
    """The mesh does not look like a mug (body, cavity, handle): the message says what failed."""

    def __init__(self, path: Any, reason: str) -> None:
        super().__init__(f"{path}: not a mug mesh: {reason}")


class MeshMugObject(MugObject):
    """A mug read from a mesh file (module docstring).

    Extra attributes: ``collision_pieces`` (list of ``(trimesh, part)``, part ``"wall"``,
    ``"bottom"`` or ``"handle"``), ``profile_bands`` (z of the fitted bands) and
    ``profile_coefficients`` ((bands, 9) Fourier coefficients of the outer radius, angle measured
    from the resting frame's +x about the body axis).
    """

    def __init__(self, *args: Any, mug: dict[str, Any], **kwargs: Any) -> None:
        super().__init__(*args, mug=mug, **kwargs)
        self.collision_pieces: list[tuple[trimesh.Trimesh, str]] = list(mug["collision_pieces"])
        self.profile_bands = np.asarray(mug["profile_bands"], dtype=np.float64)
        self.profile_coefficients = np.asarray(mug["profile_coefficients"], dtype=np.float64)

    def outer_radius(self, angle: ArrayLike, z: ArrayLike) -> FloatArray:
        """Fitted outer radius of the body at ``angle`` (rad, from +x) and height ``z``."""
        ang = np.asarray(angle, dtype=np.float64)
        k = np.clip(
            np.searchsorted(self.profile_bands, np.asarray(z)), 0, len(self.profile_bands) - 1
        )
        return np.sum(self.profile_coefficients[k] * _basis(ang), axis=-1)

    def body_contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True inside the body's fitted outer envelope (the handle is excluded)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.body_center
        r = np.hypot(p[:, 0], p[:, 1])
        inside = r <= self.outer_radius(np.arctan2(p[:, 1], p[:, 0]), p[:, 2])
        return inside & (p[:, 2] >= 0) & (p[:, 2] <= self.dims[2])


def _basis(angle: FloatArray) -> FloatArray:
    a = np.asarray(angle, dtype=np.float64)[..., None]
    k = np.arange(1, _HARMONICS + 1)
    return np.concatenate([np.ones_like(a), np.cos(k * a), np.sin(k * a)], axis=-1)


def _circle_fit(xy: FloatArray) -> tuple[FloatArray, float]:
    """Algebraic (Kasa) circle fit, refitted twice without the points off it by > 2.5 MAD."""
    keep = np.ones(len(xy), dtype=bool)
    centre, radius = xy.mean(axis=0), 0.0
    for _ in range(4):
        q = xy[keep]
        a = np.column_stack([2 * q, np.ones(len(q))])
        sol, *_ = np.linalg.lstsq(a, (q**2).sum(axis=1), rcond=None)
        centre = sol[:2]
        radius = float(np.sqrt(max(sol[2] + centre @ centre, 0.0)))
        res = np.linalg.norm(xy - centre, axis=1) - radius
        mad = float(np.median(np.abs(res[keep]))) + 1e-4
        keep = np.abs(res) < 2.5 * mad
        if keep.sum() < 10:
            break
    return centre, radius


def _sample(mesh: trimesh.Trimesh, n: int, seed: int) -> FloatArray:
    rng = np.random.default_rng(seed)
    tri = np.asarray(mesh.triangles)
    area = np.asarray(mesh.area_faces)
    idx = rng.choice(len(tri), size=n, p=area / area.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[idx]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def _analyse(obj: Any, path: Any, max_parts: int, spacing: float | None) -> dict[str, Any]:
    height = float(obj.extent[2])
    pts = _sample(obj.mesh, _N_SAMPLES, 0)
    edges = np.linspace(0.05 * height, 0.97 * height, _N_BANDS + 1)
    band = np.searchsorted(edges, pts[:, 2]) - 1
    centres = []
    for b in range(_N_BANDS):
        xy = pts[band == b, :2]
        if len(xy) >= 30:
            centres.append(_circle_fit(xy)[0])
    if len(centres) < _N_BANDS // 2:
        raise NotAMugError(path, "too few surface points around the height to find a body")
    axis = np.median(np.asarray(centres), axis=0)
    rel = pts[:, :2] - axis
    r = np.hypot(rel[:, 0], rel[:, 1])
    ang = np.arctan2(rel[:, 1], rel[:, 0])
    sector = np.clip(((ang + np.pi) / (2 * np.pi) * _N_SECTORS).astype(int), 0, _N_SECTORS - 1)
    mid = -np.pi + (np.arange(_N_SECTORS) + 0.5) * 2 * np.pi / _N_SECTORS
    rmax = np.full((_N_BANDS, _N_SECTORS), np.nan)
    ok = (band >= 0) & (band < _N_BANDS)
    np.fmax.at(rmax, (band[ok], sector[ok]), r[ok])
    coef = np.zeros((_N_BANDS, 2 * _HARMONICS + 1))
    excess = np.zeros_like(rmax)
    rms = []
    basis = _basis(mid)
    for b in range(_N_BANDS):
        have = np.isfinite(rmax[b])
        if have.sum() < 3 * (2 * _HARMONICS + 1):
            raise NotAMugError(path, f"the body is not closed around its axis at z={edges[b]:.3f}")
        med = float(np.nanmedian(rmax[b]))
        keep = have & (rmax[b] <= 1.12 * med)
        for _ in range(4):
            c, *_ = np.linalg.lstsq(basis[keep], rmax[b, keep], rcond=None)
            fit = basis @ c
            keep = have & (rmax[b] - fit < _INLIER) & (rmax[b] - fit > -3 * _INLIER)
        coef[b] = c
        excess[b] = np.where(have, rmax[b] - basis @ c, 0.0)
        rms.append(float(np.sqrt(np.mean((rmax[b, keep] - fit[keep]) ** 2))))
        if keep.sum() < 0.75 * have.sum():
            raise NotAMugError(
                path,
                f"no near-axisymmetric body: at z={edges[b]:.3f} only {keep.sum()} of "
                f"{have.sum()} angular sectors follow a smooth closed profile",
            )
    if max(rms) > _MAX_RMS:
        raise NotAMugError(
            path,
            f"no near-axisymmetric body: the outer profile fit leaves {1000 * max(rms):.1f} mm RMS "
            f"(at most {1000 * _MAX_RMS:.0f} mm)",
        )
    centre3 = np.array([axis[0], axis[1], 0.6 * height])
    if float(obj.signed_distance(centre3)) <= 0:
        raise NotAMugError(
            path, "no cavity: the body axis at 60% of the height is inside the solid"
        )
    cells = excess > _HANDLE_EXCESS
    if cells.sum() < 3 or len(np.unique(np.nonzero(cells)[0])) < 2:
        raise NotAMugError(
            path,
            f"no handle found: no part stands out of the body by {1000 * _HANDLE_EXCESS:.0f} mm",
        )
    w = excess[cells]
    dirs = np.column_stack([np.cos(mid), np.sin(mid)])[np.nonzero(cells)[1]]
    resultant = (w[:, None] * dirs).sum(axis=0)
    if np.linalg.norm(resultant) < 0.7 * w.sum():
        raise NotAMugError(path, "the parts standing out of the body are spread around it, "
                           "not one handle")  # fmt: skip
    u = resultant / np.linalg.norm(resultant)
    phi = float(np.arctan2(u[1], u[0]))
    # dims from the fitted profile (the handle excluded): support along u and across it
    th = np.linspace(-np.pi, np.pi, 721)
    prof = _basis(th) @ coef.T  # (721, bands)
    px, py = prof * np.cos(th)[:, None], prof * np.sin(th)[:, None]
    along = px * u[0] + py * u[1]
    across = -px * u[1] + py * u[0]
    length = float(np.max(along.max(axis=0) - along.min(axis=0)))
    width = float(np.max(across.max(axis=0) - across.min(axis=0)))
    k = int(np.argmax(along.max(axis=0) - along.min(axis=0)))
    mid_along = 0.5 * (along[:, k].max() + along[:, k].min())
    k = int(np.argmax(across.max(axis=0) - across.min(axis=0)))
    mid_across = 0.5 * (across[:, k].max() + across[:, k].min())
    body_xy = axis + mid_along * u + mid_across * np.array([-u[1], u[0]])
    # handle points: beyond the fitted body by more than 3 mm
    bk = np.clip(band, 0, _N_BANDS - 1)
    fit_r = np.sum(coef[bk] * _basis(ang), axis=1)
    beyond = ok & (r - fit_r > 0.6 * _HANDLE_EXCESS) & ((rel @ u) > 0)
    hp = pts[beyond]
    span = (float(hp[:, 2].min()), float(hp[:, 2].max()))
    reach = float(((hp[:, :2] - body_xy) @ u).max())
    z_mid = 0.5 * sum(span)
    back = -u
    r_back = float(np.sum(coef[np.searchsorted(edges, z_mid) - 1] * _basis(np.array(phi + np.pi))))
    inner = obj.ray_intersect([axis[0], axis[1], z_mid], [back[0], back[1], 0.0])
    wall = float(np.clip(r_back - np.linalg.norm(inner.point[:2] - axis), 0.001, 0.03))
    down = obj.ray_intersect([axis[0], axis[1], z_mid], [0.0, 0.0, -1.0])
    bottom = float(np.clip(down.point[2], 0.001, 0.5 * height))
    r_u = float(np.sum(coef[np.searchsorted(edges, z_mid) - 1] * _basis(np.array(phi))))
    handle_center = np.array([*(axis + (r_u - 0.5 * wall) * u), z_mid])
    # collision: convex pieces, labelled
    h = float(obj.extent.max()) / 60.0 if spacing is None else float(spacing)
    pieces = convex_decomposition(obj, max_parts=max_parts, spacing=h)
    labelled = []
    for piece in pieces:
        c = np.asarray(piece.centroid)
        d = c[:2] - axis
        rr = float(np.hypot(*d))
        kk = int(np.clip(np.searchsorted(edges, c[2]) - 1, 0, _N_BANDS - 1))
        body_r = float(np.sum(coef[kk] * _basis(np.array(np.arctan2(d[1], d[0])))))
        if rr > body_r + 0.002:
            part = "handle"
        elif c[2] < bottom + 0.004 and rr < 0.6 * body_r:
            part = "bottom"
        else:
            part = "wall"
        labelled.append((piece, part))
    if not any(p == "handle" for _, p in labelled):
        raise NotAMugError(path, "the convex decomposition gave no piece on the handle")
    return {
        "dims": (length, width, height),
        "body_radii": (0.5 * length, 0.5 * width),
        "inner_radii": (0.5 * length - wall, 0.5 * width - wall),
        "wall_thickness": wall,
        "bottom_thickness": bottom,
        "body_center": np.array([body_xy[0], body_xy[1], 0.0]),
        "lip_height": height,
        "handle_direction": (float(np.cos(phi)), float(np.sin(phi)), 0.0),
        "handle_center": handle_center,
        "handle_span": span,
        "handle_reach": reach,
        "collision_pieces": labelled,
        "profile_bands": edges[1:],
        "profile_coefficients": coef,
    }


def load_mug_mesh(
    path: str | Path,
    name: str | None = None,
    *,
    max_parts: int = 32,
    decomposition_spacing: float | None = None,
    repair: bool = False,
    **kwargs: Any,
) -> MeshMugObject:
    """Read a mug mesh file (metres, z up, standing on z = 0) as a mug (module docstring).

    ``max_parts``: convex pieces of the collision model, ``decomposition_spacing`` its voxel
    (m; default 1/60 of the largest extent); ``repair`` and other keywords go to
    :func:`~tactile_envs.objects.mesh_io.load_mesh_object` (the size is the file's own).
    ``info`` adds ``handle_angle_deg`` and ``profile_rms_mm``.
    """
    p = Path(path).expanduser()
    extent = np.ptp(np.asarray(_read(p).vertices), axis=0)
    if not (0.02 <= float(extent.max()) <= 0.5):
        raise NotAMugError(
            p,
            f"its largest extent is {float(extent.max()):.4g}; a mug file is in metres (2-50 cm)",
        )
    shape = load_mesh_object(
        p, size=float(extent.max()), name=name, up_axis="z", repair=repair, **kwargs
    )
    attrs = _analyse(shape, p, int(max_parts), decomposition_spacing)
    info = dict(shape.info)
    h = attrs["handle_direction"]
    info["handle_angle_deg"] = float(np.degrees(np.arctan2(h[1], h[0])))
    return MeshMugObject(
        shape.name,
        shape.vertices,
        shape.faces,
        shape.reference_points,
        shape.reference_normals,
        shape.field,
        info=info,
        mug=attrs,
    )
