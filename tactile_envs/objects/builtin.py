"""Built-in analytic objects: primitives and the rubber-duck and teapot composites.

Each object is an analytic signed distance (:mod:`tactile_envs.objects.sdf`) meshed by marching
cubes on a fine grid, decimated to a moderate face count, with reference points sampled evenly on
the mesh and projected onto the exact zero level set. Composites are smooth unions of primitives,
so each is one smooth watertight solid (thesis Section 3.5.3 uses a rubber duck, Fig. 3.4, and the
real-robot experiment a teapot, Fig. 3.13; neither mesh is published, so both are modelled here).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tactile_envs.objects._geometry import (
    decimate,
    mesh_from_field,
    project_to_zero_set,
    sample_surface_even,
)
from tactile_envs.objects.sdf import (
    SDF,
    Cylinder,
    Ellipsoid,
    HalfSpace,
    Intersection,
    RoundCone,
    RoundedBox,
    SmoothUnion,
    Sphere,
    Torus,
    Transformed,
)
from tactile_envs.objects.shape import ShapeObject

__all__ = ["BUILTIN_DEFAULT_SIZES", "BUILTIN_NAMES", "build_analytic_object", "build_builtin"]

DEFAULT_MAX_FACES = 20000
DEFAULT_N_POINTS = 4000
DEFAULT_RESOLUTION = 128


def build_analytic_object(
    name: str,
    canonical: SDF,
    box: tuple[ArrayLike, ArrayLike],
    *,
    size: float | None,
    spacing: float | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    max_faces: int | None = DEFAULT_MAX_FACES,
    n_points: int = DEFAULT_N_POINTS,
    seed: int = 0,
    cls: type[ShapeObject] = ShapeObject,
    info: dict[str, Any] | None = None,
    post: Callable[[float, np.ndarray], dict[str, Any]] | None = None,
) -> ShapeObject:
    """Mesh an analytic field and wrap it as a :class:`ShapeObject` in the resting frame.

    ``canonical`` must rest on ``z = 0`` (its lowest point at z = 0) and lie inside ``box``. It is
    scaled uniformly so that its largest extent equals ``size`` (``None``: keep its own units, which
    are then metres), then shifted so that x, y are centred on the bounding-box centre. ``spacing``
    is the marching-cubes cell in canonical units (default: largest box side / ``resolution``).
    ``post(scale, offset)`` returns extra constructor keywords (e.g. a mug's attributes).
    """
    lo = np.asarray(box[0], dtype=np.float64)
    hi = np.asarray(box[1], dtype=np.float64)
    h = float(spacing) if spacing is not None else float(np.max(hi - lo)) / int(resolution)
    v, f = mesh_from_field(canonical, lo, hi, h)
    b0, b1 = v.min(axis=0), v.max(axis=0)
    scale = 1.0 if size is None else float(size) / float(np.max(b1 - b0))
    offset = np.array([-0.5 * (b0[0] + b1[0]) * scale, -0.5 * (b0[1] + b1[1]) * scale, 0.0])
    v = v * scale + offset
    raw_faces = len(f)
    b0, b1 = v.min(axis=0), v.max(axis=0)
    v, f, note = decimate(v, f, max_faces)
    # Decimation moves vertices off the surface by up to ~half a cell; two Newton steps put them
    # back on the exact zero set (moves far below the edge length, so no face flips). The clip
    # keeps the bounds within the marching-cubes ones (which never exceed the true surface's).
    first = Transformed(canonical, scale, offset)
    v = np.clip(project_to_zero_set(first, v, iterations=2), b0, b1)
    # Re-centre on the final mesh's bounding box. Bottom at z = 0 holds by construction of each
    # canonical field (exact, not a mesh estimate), so z is not shifted.
    lo_f, hi_f = v.min(axis=0), v.max(axis=0)
    shift = np.array([-0.5 * (lo_f[0] + hi_f[0]), -0.5 * (lo_f[1] + hi_f[1]), 0.0])
    v = v + shift
    offset = offset + shift
    field: SDF = (
        canonical if scale == 1.0 and not offset.any() else Transformed(canonical, scale, offset)
    )
    pts, _ = sample_surface_even(v, f, n_points, seed)
    pts = project_to_zero_set(field, pts)
    normals = field.normal(pts)
    meta = dict(info or {})
    meta.update(
        source="analytic",
        marching_cubes_spacing=h * scale,
        marching_cubes_faces=raw_faces,
        decimation=note,
        scale=scale,
    )
    extra = post(scale, offset) if post is not None else {}
    return cls(name, v, f, pts, normals, field, info=meta, **extra)


# ---------------------------------------------------------------------------------------------
# Canonical fields (each resting on z = 0)
# ---------------------------------------------------------------------------------------------


def _sphere(radius: float = 0.06) -> tuple[SDF, tuple[Any, Any]]:
    r = float(radius)
    return Sphere((0, 0, r), r), ((-r, -r, 0), (r, r, 2 * r))


def _ellipsoid(radii: ArrayLike = (0.08, 0.06, 0.048)) -> tuple[SDF, tuple[Any, Any]]:
    a, b, c = (float(x) for x in np.asarray(radii, dtype=np.float64).reshape(3))
    return Ellipsoid((0, 0, c), (a, b, c)), ((-a, -b, 0), (a, b, 2 * c))


def _rounded_box(
    extents: ArrayLike = (0.14, 0.10, 0.08), edge_radius: float = 0.012
) -> tuple[SDF, tuple[Any, Any]]:
    half = 0.5 * np.asarray(extents, dtype=np.float64).reshape(3)
    return RoundedBox((0, 0, half[2]), half, edge_radius), (-half * [1, 1, 0], half * [1, 1, 2])


def _cylinder(
    radius: float = 0.05, height: float = 0.14, edge_radius: float = 0.003
) -> tuple[SDF, tuple[Any, Any]]:
    r, hgt = float(radius), float(height)
    return Cylinder((0, 0, hgt / 2), r, hgt, edge_radius), ((-r, -r, 0), (r, r, hgt))


def _torus(major_radius: float = 0.06, minor_radius: float = 0.022) -> tuple[SDF, tuple[Any, Any]]:
    big, small = float(major_radius), float(minor_radius)
    if small >= big:
        raise ValueError(
            f"torus needs minor_radius < major_radius, got {minor_radius!r} >= {major_radius!r}"
        )
    out = big + small
    return Torus((0, 0, small), big, small), ((-out, -out, 0), (out, out, 2 * small))


def duck_field() -> SDF:
    """A rubber duck facing +x, in units of about 1.4 across (cf. the thesis's duck, Fig. 3.4).

    Body: a flat-bottomed ellipsoid; head: a sphere joined by a smooth neck; beak: a flattened
    ellipsoid; tail: an upturned round cone; cheeks/eyes are left out (the high-curvature features
    the thesis points at are the neck and the mouth).
    """
    body = Ellipsoid((0.0, 0.0, 0.38), (0.58, 0.44, 0.40))
    tail = RoundCone((-0.34, 0.0, 0.46), (-0.66, 0.0, 0.70), 0.18, 0.06)
    head = Sphere((0.30, 0.0, 0.92), 0.27)
    beak = Ellipsoid((0.58, 0.0, 0.86), (0.17, 0.13, 0.055))
    duck = SmoothUnion([body, tail, head, beak], k=[0.12, 0.16, 0.04])
    return Intersection(duck, HalfSpace((0, 0, -1), 0.0))


def teapot_field() -> SDF:
    """A teapot (spout towards +x, handle towards -x), in units of about 1.7 across.

    Body: a squat flat-bottomed ellipsoid; lid: a low dome with a rim and a ball knob; spout: three
    tapering round cones rising from the body; handle: a torus segment in the x-z plane.
    """
    body = Ellipsoid((0.0, 0.0, 0.36), (0.52, 0.52, 0.42))
    lid = Ellipsoid((0.0, 0.0, 0.74), (0.32, 0.32, 0.13))
    rim = Torus((0.0, 0.0, 0.755), 0.31, 0.025)
    knob = Sphere((0.0, 0.0, 0.92), 0.065)
    spout = SmoothUnion(
        [
            RoundCone((0.36, 0.0, 0.28), (0.62, 0.0, 0.46), 0.13, 0.075),
            RoundCone((0.62, 0.0, 0.46), (0.80, 0.0, 0.70), 0.075, 0.052),
            RoundCone((0.80, 0.0, 0.70), (0.88, 0.0, 0.79), 0.052, 0.046),
        ],
        k=0.03,
    )
    ring = Torus((-0.56, 0.0, 0.44), 0.21, 0.045, axis="y")
    handle = Intersection(ring, HalfSpace((1, 0, 0), -0.36))
    pot = SmoothUnion([body, lid, rim, knob, spout, handle], k=[0.04, 0.02, 0.05, 0.06, 0.05])
    return Intersection(pot, HalfSpace((0, 0, -1), 0.0))


def _duck() -> tuple[SDF, tuple[Any, Any]]:
    return duck_field(), ((-0.8, -0.5, 0.0), (0.8, 0.5, 1.25))


def _teapot() -> tuple[SDF, tuple[Any, Any]]:
    return teapot_field(), ((-0.85, -0.56, 0.0), (0.98, 0.56, 1.0))


_BUILDERS: dict[str, tuple[Callable[..., tuple[SDF, tuple[Any, Any]]], float | None]] = {
    "sphere": (_sphere, None),
    "ellipsoid": (_ellipsoid, None),
    "rounded_box": (_rounded_box, None),
    "cylinder": (_cylinder, None),
    "torus": (_torus, None),
    "duck": (_duck, 0.15),
    "teapot": (_teapot, 0.20),
}

BUILTIN_NAMES: tuple[str, ...] = tuple(_BUILDERS)
"""Names of the built-in analytic objects (the mugs are in :mod:`tactile_envs.objects.mugs`)."""

BUILTIN_DEFAULT_SIZES: dict[str, float] = {
    "sphere": 0.12,
    "ellipsoid": 0.16,
    "rounded_box": 0.14,
    "cylinder": 0.14,
    "torus": 0.164,
    "duck": 0.15,
    "teapot": 0.20,
}
"""Largest extent (m) of each built-in at its default parameters."""


def build_builtin(
    name: str,
    size: float | None = None,
    *,
    max_faces: int | None = DEFAULT_MAX_FACES,
    n_points: int = DEFAULT_N_POINTS,
    seed: int = 0,
    resolution: int = DEFAULT_RESOLUTION,
    **params: Any,
) -> ShapeObject:
    """Build the built-in ``name``. ``params`` are the primitive's dimensions in metres
    (``radius``; ``radii``; ``extents``, ``edge_radius``; ``radius``, ``height``, ``edge_radius``;
    ``major_radius``, ``minor_radius``); ``size`` (m) then rescales the shape uniformly so that its
    largest extent equals ``size``. Composites (duck, teapot) take no parameters.
    """
    if name not in _BUILDERS:
        raise ValueError(f"unknown built-in object {name!r}; known: {', '.join(BUILTIN_NAMES)}")
    maker, canonical_size = _BUILDERS[name]
    try:
        field, box = maker(**params)
    except TypeError as exc:
        raise TypeError(f"bad parameters for {name!r}: {params!r} ({exc})") from None
    if size is None and canonical_size is not None:
        size = canonical_size
    info = {"parameters": dict(params)}
    return build_analytic_object(
        name,
        field,
        box,
        size=size,
        resolution=resolution,
        max_faces=max_faces,
        n_points=n_points,
        seed=seed,
        info=info,
    )
