"""Mug generator and the eleven mugs of the thesis (Tables 4.5 and 4.7).

A mug is built from its main-body outer dimensions L x W x H (Table 4.5: length, width, height):
a hollow, open-top body of elliptic cross-section (semi-axes L/2 along x and W/2 along y; a
circle when L = W) with a wall and a bottom, a rounded lip, and a C-shaped handle on the +x side.
The whole is one analytic signed distance (wall profile in the (rho, z) half-plane, where rho is the
signed distance to the outer ellipse, smoothly united with the handle tube, minus the cavity),
meshed like the other built-ins.

Handle direction, lip height and body radii are kept as attributes: the grasp tasks of Section
4.7.3 need them (delivery: side grasp of the body leaving the handle free; transportation: top
grasp avoiding the lip, thumb opposite the handle).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from tactile_envs.objects.builtin import (
    DEFAULT_MAX_FACES,
    DEFAULT_N_POINTS,
    build_analytic_object,
)
from tactile_envs.objects.sdf import SDF, ellipse_distance_2d, smooth_min
from tactile_envs.objects.shape import ShapeObject

FloatArray = NDArray[np.float64]

__all__ = [
    "MUG_DIMENSIONS_CM",
    "NOVEL_MUGS",
    "TRAINING_MUGS",
    "MugField",
    "MugObject",
    "make_mug",
    "mug_name",
]

_TRAINING_CM = {
    "Thermos": (8.0, 7.9, 11.6),
    "Blue": (8.6, 8.7, 10.1),
    "Black": (8.2, 8.2, 9.6),
    "Maxwell": (9.0, 8.9, 9.4),
    "Stitch": (9.8, 9.0, 11.9),
    "Doraemon": (8.9, 8.9, 15.3),
    "Donald duck": (9.1, 9.1, 12.2),
    "Pluto": (11.4, 11.3, 9.4),
}
_NOVEL_CM = {
    "Sushi": (8.0, 8.0, 8.9),
    "Piglet": (9.1, 9.1, 15.1),
    "Stormtrooper": (10.1, 9.2, 9.4),
}


def mug_name(label: str) -> str:
    """Registry name of a mug label: ``"Donald duck"`` -> ``"mug_donald_duck"``."""
    key = "_".join(str(label).strip().lower().replace("-", " ").split())
    return key if key.startswith("mug_") else f"mug_{key}"


MUG_DIMENSIONS_CM: dict[str, tuple[float, float, float]] = {
    mug_name(k): v for k, v in {**_TRAINING_CM, **_NOVEL_CM}.items()
}
"""Main-body outer dimensions (L, W, H) in cm, Table 4.5 (training) and Table 4.7 (novel)."""

TRAINING_MUGS: tuple[str, ...] = tuple(mug_name(k) for k in _TRAINING_CM)
"""The eight training mugs of Table 4.5."""

NOVEL_MUGS: tuple[str, ...] = tuple(mug_name(k) for k in _NOVEL_CM)
"""The three novel (test) mugs of Table 4.7."""


def _box2d(
    u: FloatArray, v: FloatArray, cu: float, cv: float, hu: float, hv: float, r: float
) -> FloatArray:
    """Exact 2-D rounded box centred (cu, cv) with half sides (hu, hv) and corner radius r."""
    qu = np.abs(u - cu) - (hu - r)
    qv = np.abs(v - cv) - (hv - r)
    outside = np.hypot(np.maximum(qu, 0.0), np.maximum(qv, 0.0))
    return outside + np.minimum(np.maximum(qu, qv), 0.0) - r


def mug_cavity(rho: FloatArray, z: FloatArray, wall: float, bottom: float) -> FloatArray:
    """Signed distance of a mug's cavity: inside the wall (``rho`` = signed distance to the outer
    cross-section, so the inner wall is at ``rho = -wall``) and above the bottom, with a rounded
    inner corner (fillet radius ``min(wall, bottom) / 2 + wall / 2``)."""
    rf = min(0.5 * wall, 0.5 * bottom) + 0.5 * wall
    qu = rho + wall + rf
    qv = bottom + rf - z
    return (
        np.hypot(np.maximum(qu, 0.0), np.maximum(qv, 0.0))
        + np.minimum(np.maximum(qu, qv), 0.0)
        - rf
    )


class MugBodyField(SDF):
    """Base of the mug fields: a subclass gives ``rho`` (signed distance to its outer
    cross-section) and its handle's distance, and sets ``wall``, ``bottom``, ``height``, ``blend``.
    """

    wall: float
    bottom: float
    height: float
    blend: float

    def solid(self, rho: FloatArray, z: FloatArray, handle: FloatArray, span: float) -> FloatArray:
        """The wall strip ``-t <= rho <= 0, 0 <= z <= H`` with a fully rounded lip (radius t/2) and
        the bottom plate ``-span <= rho <= span, 0 <= z <= t_b`` with a rounded foot, smoothly
        united with the handle (blend ``k``); the cavity is cut after the blend, so that no blend
        material enters it."""
        t, tb, hgt = self.wall, self.bottom, self.height
        lip = 0.5 * t
        wall = _box2d(rho, z, -0.5 * t, 0.5 * hgt, 0.5 * t, 0.5 * hgt, lip)
        plate = _box2d(rho, z, -span, 0.5 * tb, span, 0.5 * tb, min(lip, 0.5 * tb))
        body = np.minimum(wall, plate)
        solid = smooth_min(body, handle, self.blend)
        return np.maximum(solid, -mug_cavity(rho, z, t, tb))


class MugField(MugBodyField):
    """Signed distance of a mug in its body frame (body axis at x = y = 0, bottom at z = 0).

    With ``rho`` the signed distance to the outer ellipse (exact for a circle, Quilez bound
    otherwise), the body is the union of the wall strip ``-t <= rho <= 0, 0 <= z <= H`` with a fully
    rounded lip (radius t/2) and the bottom plate ``rho <= 0, 0 <= z <= t_b`` with a rounded foot;
    the handle is a tube of radius ``r_h`` around a half ellipse in the x-z plane (semi-axes
    ``h_x``, ``h_z``, centre on the wall's mid-surface at height ``z_h``), smoothly united with the
    body (blend ``k``); the cavity ``rho <= -t, z >= t_b`` (inner corner radius ``r_f``) is then cut
    so that no blend material enters it.
    """

    def __init__(
        self,
        length: float,
        width: float,
        height: float,
        wall: float,
        bottom: float,
        handle_radius: float,
        handle_reach: float,
        handle_half_height: float,
        handle_z: float,
        blend: float,
    ) -> None:
        self.a = 0.5 * float(length)
        self.b = 0.5 * float(width)
        self.height = float(height)
        self.wall = float(wall)
        self.bottom = float(bottom)
        self.handle_radius = float(handle_radius)
        self.handle_reach = float(handle_reach)
        self.handle_half_height = float(handle_half_height)
        self.handle_z = float(handle_z)
        self.blend = float(blend)
        self.handle_x = self.a - 0.5 * self.wall

    def evaluate(self, p: FloatArray) -> FloatArray:
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        rho = ellipse_distance_2d(x, y, self.a, self.b)
        # Handle: tube around the ellipse ((x - x_h)/h_x)^2 + ((z - z_h)/h_z)^2 = 1, outer half.
        ring = ellipse_distance_2d(
            x - self.handle_x, z - self.handle_z, self.handle_reach, self.handle_half_height
        )
        tube = np.hypot(ring, y) - self.handle_radius
        handle = np.maximum(tube, self.handle_x - x)
        # the plate extends past the axis, so rho >= -min(a, b) never reaches it
        return self.solid(rho, z, handle, span=2.0 * self.a)


class MugObject(ShapeObject):
    """A mug: a :class:`ShapeObject` with the attributes the grasp tasks need (Section 4.7.3).

    Attributes (metres, resting frame)
    ----------------------------------
    dims: (L, W, H) main-body outer dimensions as in Table 4.5.
    body_radii: outer semi-axes (L/2, W/2) of the body's elliptic cross-section.
    inner_radii: semi-axes of the cavity at the inner wall.
    wall_thickness, bottom_thickness: of the body.
    body_center: (x, y, 0), the foot of the body axis (the handle makes it differ from the origin).
    lip_height: z of the top of the lip (= H).
    handle_direction: unit vector from the body axis towards the handle (+x in the mug's frame).
    handle_center: centre of the handle's elliptic centreline (on the wall's mid-surface);
    handle_span: (z_low, z_high) of the handle;
    handle_reach: largest x-distance of the handle's outer surface from the body axis.
    """

    def __init__(self, *args: Any, mug: dict[str, Any], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.dims: tuple[float, float, float] = mug["dims"]
        self.body_radii: tuple[float, float] = mug["body_radii"]
        self.inner_radii: tuple[float, float] = mug["inner_radii"]
        self.wall_thickness: float = mug["wall_thickness"]
        self.bottom_thickness: float = mug["bottom_thickness"]
        self.body_center = np.asarray(mug["body_center"], dtype=np.float64)
        self.lip_height: float = mug["lip_height"]
        self.handle_direction = np.asarray(mug["handle_direction"], dtype=np.float64)
        self.handle_center = np.asarray(mug["handle_center"], dtype=np.float64)
        self.handle_span: tuple[float, float] = mug["handle_span"]
        self.handle_reach: float = mug["handle_reach"]
        for arr in (self.body_center, self.handle_direction, self.handle_center):
            arr.setflags(write=False)

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        for key in ("body_center", "handle_direction", "handle_center"):
            getattr(self, key).setflags(write=False)

    def convex_decomposition(
        self,
        max_parts: int = 48,
        n_sectors: int | None = None,
        n_handle: int | None = None,
        **kwargs: Any,
    ) -> list[trimesh.Trimesh]:
        """Convex pieces built from the mug's own structure (for MuJoCo's hull-based collision).

        ``n_sectors`` wall sectors (curved slabs between the outer and inner ellipse, from the
        foot to the lip; default 24), one bottom plate, and ``n_handle`` tube segments along the
        handle's centreline (default 8), fewer when ``max_parts`` is below 33. Each piece departs
        from the solid by the chord sagitta of its curved faces, under a millimetre at the
        defaults; lip/foot roundings and blends are ignored. ``kwargs`` are accepted for
        signature compatibility with :meth:`ShapeObject.convex_decomposition` and ignored.
        """
        if n_sectors is None:
            n_sectors = min(24, max(3, (int(max_parts) - 1) * 3 // 4))
        if n_handle is None:
            n_handle = max(1, min(8, int(max_parts) - 1 - n_sectors))
        if int(n_sectors) < 3 or int(n_handle) < 1:
            raise ValueError(f"need n_sectors >= 3 and n_handle >= 1, got {n_sectors}, {n_handle}")
        a, b = self.body_radii
        ai, bi = self.inner_radii
        height, tb = self.dims[2], self.bottom_thickness
        c = self.body_center
        pieces = []
        edges = np.linspace(0.0, 2.0 * np.pi, int(n_sectors) + 1)
        for k in range(int(n_sectors)):
            th = np.linspace(edges[k], edges[k + 1], 4)
            ring = np.concatenate(
                [
                    np.column_stack([a * np.cos(th), b * np.sin(th)]),
                    np.column_stack([ai * np.cos(th), bi * np.sin(th)]),
                ]
            )
            pts = np.concatenate(
                [
                    np.column_stack([ring, np.zeros(len(ring))]),
                    np.column_stack([ring, np.full(len(ring), height)]),
                ]
            )
            pieces.append(trimesh.convex.convex_hull(pts + c))
        th = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
        disc = np.column_stack([(ai + a) / 2 * np.cos(th), (bi + b) / 2 * np.sin(th)])
        plate = np.concatenate(
            [np.column_stack([disc, np.zeros(48)]), np.column_stack([disc, np.full(48, tb)])]
        )
        pieces.append(trimesh.convex.convex_hull(plate + c))
        field = self.field.child if hasattr(self.field, "child") else self.field
        hx, hz = field.handle_reach, field.handle_half_height
        x0, z0, r = field.handle_x, field.handle_z, field.handle_radius
        phi = np.linspace(-np.pi / 2, np.pi / 2, int(n_handle) + 1)
        psi = np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False)

        def section(angle: float) -> np.ndarray:
            centre = np.array([x0 + hx * np.cos(angle), 0.0, z0 + hz * np.sin(angle)])
            normal = np.array([np.cos(angle) / hx, 0.0, np.sin(angle) / hz])  # in-plane normal
            normal /= np.linalg.norm(normal)
            return centre + r * (np.cos(psi)[:, None] * normal + np.sin(psi)[:, None] * [0, 1, 0])

        for k in range(int(n_handle)):
            pts = np.concatenate([section(phi[k]), section(phi[k + 1])])
            pieces.append(trimesh.convex.convex_hull(pts + c))
        return pieces

    @property
    def dims_cm(self) -> tuple[float, float, float]:
        """(L, W, H) in centimetres, the unit of Tables 4.5 and 4.7."""
        return tuple(round(100.0 * d, 6) for d in self.dims)  # type: ignore[return-value]

    def body_contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True inside the main body's outer envelope (ellipse x [0, H]); the handle is excluded."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.body_center
        a, b = self.body_radii
        return (
            ((p[:, 0] / a) ** 2 + (p[:, 1] / b) ** 2 <= 1.0)
            & (p[:, 2] >= 0)
            & (p[:, 2] <= self.dims[2])
        )


def mug_field(
    length: float,
    width: float,
    height: float,
    wall: float = 0.004,
    bottom: float = 0.006,
    handle_radius: float = 0.0055,
) -> MugField:
    """The signed distance of a mug with main-body outer dimensions ``length x width x height``
    (m): a C-shaped handle on the +x side over the middle ~55% of the height, reaching 0.3 L
    (clipped to 2.2-3.4 cm) beyond the body (the handles of the mugs of Fig. 4.14)."""
    return MugField(
        length,
        width,
        height,
        wall,
        bottom,
        handle_radius=handle_radius,
        handle_reach=float(np.clip(0.3 * length, 0.022, 0.034)),
        handle_half_height=0.27 * height,
        handle_z=0.55 * height,
        blend=0.006,
    )


def make_mug(
    dims: ArrayLike,
    *,
    name: str = "mug",
    units: str = "cm",
    wall: float = 0.004,
    bottom: float = 0.006,
    handle_radius: float = 0.0055,
    max_faces: int | None = DEFAULT_MAX_FACES,
    n_points: int = DEFAULT_N_POINTS,
    seed: int = 0,
    spacing: float = 0.001,
) -> MugObject:
    """Generate a mug from its main-body outer dimensions ``dims = (L, W, H)``.

    ``units`` says how ``dims`` is given (``"cm"`` as in Table 4.5, or ``"m"``); the wall, bottom
    and handle sizes are in metres. The handle is a C-shaped loop on the +x side over the middle
    ~55% of the height, reaching about 0.3 L (2.5-3.5 cm) beyond the body, which is how the
    handles of the mugs of Fig. 4.14 look. ``spacing`` is the marching-cubes cell (m).
    """
    arr = np.asarray(dims, dtype=np.float64).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"mug dims must be three positive numbers (L, W, H), got {dims!r}")
    if units not in ("cm", "m"):
        raise ValueError(f"units must be 'cm' or 'm', got {units!r}")
    length, width, height = (arr / 100.0 if units == "cm" else arr).tolist()
    if not (0.02 <= min(length, width, height) and max(length, width, height) <= 0.5):
        raise ValueError(
            f"mug dims {tuple(arr)} {units} are outside 2-50 cm; pass units='m' for metres"
        )
    if not 0 < wall < 0.25 * min(length, width) or not 0 < bottom < 0.5 * height:
        raise ValueError(f"wall {wall!r} m / bottom {bottom!r} m do not fit dims {tuple(arr)}")
    field = mug_field(length, width, height, wall, bottom, handle_radius)
    reach, half_h, handle_z = field.handle_reach, field.handle_half_height, field.handle_z
    a, b = 0.5 * length, 0.5 * width
    x_far = field.handle_x + reach + handle_radius + 0.004
    box = ((-a - 0.002, -b - 0.002, 0.0), (x_far, b + 0.002, height + 0.002))

    def attributes(scale: float, offset: np.ndarray) -> dict[str, Any]:
        center = offset.copy()
        return {
            "mug": {
                "dims": (length, width, height),
                "body_radii": (a, b),
                "inner_radii": (a - wall, b - wall),
                "wall_thickness": wall,
                "bottom_thickness": bottom,
                "body_center": center,
                "lip_height": height,
                "handle_direction": (1.0, 0.0, 0.0),
                "handle_center": center + (field.handle_x, 0.0, handle_z),
                "handle_span": (
                    handle_z - half_h - handle_radius,
                    handle_z + half_h + handle_radius,
                ),
                "handle_reach": field.handle_x + reach + handle_radius,
            }
        }

    info = {"dims_cm": tuple(round(100 * d, 6) for d in (length, width, height))}
    obj = build_analytic_object(
        name,
        field,
        box,
        size=None,
        spacing=spacing,
        max_faces=max_faces,
        n_points=n_points,
        seed=seed,
        cls=MugObject,
        info=info,
        post=attributes,
    )
    assert isinstance(obj, MugObject)
    return obj
