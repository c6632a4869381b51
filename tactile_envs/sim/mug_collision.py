"""Collision model of a mug for the grasp workcell: primitives that follow the mug's shape.

A mug is concave; MuJoCo collides a mesh through its convex hull (closing the cup mouth and the
handle opening) and SDF collision is too slow for a 5 s grasp trial with a dozen contacts. So the
collision model is rebuilt from the mug's own description:

* **wall**: for each height band, ``n_wall`` thin boxes around the outer cross-section (an
  ellipse, or the superellipse of a rounded-square body), spaced evenly by arc length, the outer
  face tangent to the wall and tilted along the profile's generator (a tapered body needs one
  band; a barrel as many as keep the chord error of the profile under 0.5 mm, at most 6). The
  boxes are thicker inwards only (twice the wall), so the outer faces stay on the true surface;
  they start 1 mm above the foot's sole.
* **bottom** (the foot): a box inscribed in the bottom cross-section, as thick as the bottom. At
  rest only the foot touches the table: 4 contacts.
* **handle**: capsules (radius = the handle's tube radius) along the handle's centre curve, for
  every handle shape (C, D, square, ring).

Every part collides with the hand *and* the table (``contype = conaffinity = 3``): a mug that
tips over rests on its wall or its handle, not through the table.

A mug loaded from a mesh file (:mod:`tactile_envs.objects.mug_mesh`) carries its convex pieces
(the repo's convex decomposition), each labelled ``wall``, ``bottom`` or ``handle``; they become
mesh geoms (MuJoCo collides each through its hull, which is the piece itself).

:func:`add_mug_collision` returns the geom names by part, the labels the grasp scoring uses
(handle contact, lip contact on the wall's top band).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

__all__ = ["MUG_CONTYPE", "add_mug_collision", "mug_profile"]

#: Contact bits of every mug collision geom (touches the hand, conaffinity 2, and the table, 1).
MUG_CONTYPE = 3
_WALL_LIFT = 0.001  # m: the wall boxes start this far above the sole
_MAX_BANDS = 6
_PROFILE_TOLERANCE = 5e-4


def mug_profile(obj: Any) -> dict[str, Any]:
    """The mug's shape in its resting frame, as the collision model needs it.

    Keys: ``offset`` (body axis foot), ``a``, ``b`` (widest outer semi-axes), ``scale(z)`` (outer
    radius at height z over the widest), ``exponent`` (cross-section), ``height``, ``wall``,
    ``bottom``, ``curve`` ((n, 3) handle centre curve, resting frame), ``radius`` (tube).
    """
    f, sc = obj.field, 1.0
    while hasattr(f, "child"):  # objects.sdf.Transformed: uniform scale + offset (= body_center)
        sc *= float(f.scale)
        f = f.child
    off = np.asarray(obj.body_center, dtype=float)
    if hasattr(obj, "handle_curve") and hasattr(f, "profile_scale"):  # a family mug
        height = sc * f.height

        def scale(z: Any, f: Any = f, sc: float = sc) -> np.ndarray:
            return np.asarray(f.profile_scale(np.asarray(z) / sc), dtype=float)

        curve = np.asarray(obj.handle_curve, dtype=float)
        exponent = float(f.exponent)
    else:  # the mugs of Tables 4.5 / 4.7: elliptic cylinder, C-shaped (half-ellipse) handle
        height = sc * f.height

        def scale(z: Any) -> np.ndarray:
            return np.ones_like(np.asarray(z, dtype=float))

        hx, hr, hh, hz = (
            sc * v for v in (f.handle_x, f.handle_reach, f.handle_half_height, f.handle_z)
        )
        ts = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 9)
        curve = np.stack([hx + hr * np.cos(ts), np.zeros_like(ts), hz + hh * np.sin(ts)], axis=1)
        curve = curve + off
        exponent = 2.0
    return {
        "offset": off,
        "a": sc * f.a,
        "b": sc * f.b,
        "scale": scale,
        "exponent": exponent,
        "height": height,
        "wall": sc * f.wall,
        "bottom": sc * f.bottom,
        "curve": curve,
        "radius": sc * f.handle_radius,
    }


def _section_points(a: float, b: float, n: float, count: int) -> tuple[np.ndarray, np.ndarray]:
    """``count`` points evenly spaced by arc length on the superellipse |x/a|^n + |y/b|^n = 1
    (from +x, counter-clockwise) and their outward unit normals."""
    th = np.linspace(0.0, 2.0 * np.pi, 2049)
    c, s = np.cos(th), np.sin(th)
    x = a * np.sign(c) * np.abs(c) ** (2.0 / n)
    y = b * np.sign(s) * np.abs(s) ** (2.0 / n)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    want = np.arange(count) * arc[-1] / count
    px, py = np.interp(want, arc, x), np.interp(want, arc, y)
    gx = np.sign(px) * np.abs(px / a) ** (n - 1.0) / a
    gy = np.sign(py) * np.abs(py / b) ** (n - 1.0) / b
    nrm = np.column_stack([gx, gy])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    return np.column_stack([px, py]), nrm


def _bands(scale: Any, z0: float, z1: float, radius: float) -> np.ndarray:
    """Band edges in [z0, z1]: the fewest equal bands whose chords follow the profile (outer
    radius ``radius x scale(z)``) within 0.5 mm, at most 6."""
    zs = np.linspace(z0, z1, 201)
    s = scale(zs)
    for k in range(1, _MAX_BANDS + 1):
        edges = np.linspace(z0, z1, k + 1)
        chord = np.interp(zs, edges, scale(edges))
        if float(np.max(np.abs(chord - s))) * radius <= _PROFILE_TOLERANCE:
            return edges
    return np.linspace(z0, z1, _MAX_BANDS + 1)


def _quat(columns: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(columns, dtype=float).ravel())
    return q


def _primitive_geoms(body: Any, obj: Any, n_wall: int, common: dict[str, Any]) -> dict:
    prof = mug_profile(obj)
    off, a, b, n = prof["offset"], prof["a"], prof["b"], prof["exponent"]
    t, tb, h, scale = prof["wall"], prof["bottom"], prof["height"], prof["scale"]
    parts: dict[str, list[str]] = {"wall": [], "bottom": [], "handle": []}
    q, nh = _section_points(a, b, n, n_wall)
    gaps = np.linalg.norm(q - np.roll(q, 1, axis=0), axis=1)
    half_len = 0.55 * 0.5 * (gaps + np.roll(gaps, -1))
    ez = np.array([0.0, 0.0, 1.0])
    edges = _bands(scale, _WALL_LIFT, h, max(a, b))
    for j, (z0, z1) in enumerate(zip(edges[:-1], edges[1:])):
        s0, s1 = float(scale(z0)), float(scale(z1))
        thick = min(2.0 * t, 0.4 * min(a, b) * min(s0, s1))
        for k in range(n_wall):
            p0 = np.array([s0 * q[k, 0], s0 * q[k, 1], z0])
            p1 = np.array([s1 * q[k, 0], s1 * q[k, 1], z1])
            gen = (p1 - p0) / np.linalg.norm(p1 - p0)
            tang = np.cross(ez, np.array([nh[k, 0], nh[k, 1], 0.0]))
            tang /= np.linalg.norm(tang)
            face = np.cross(gen, tang)  # outward face normal, perpendicular to the generator
            if face[:2] @ nh[k] < 0:
                face = -face
            axes = np.column_stack([tang, face, gen])
            if np.linalg.det(axes) < 0:
                axes[:, 0] = -axes[:, 0]
            centre = 0.5 * (p0 + p1) - 0.5 * thick * face + off
            size = np.array([half_len[k] * max(s0, s1), 0.5 * thick, 0.5 * np.linalg.norm(p1 - p0)])
            # a tilted box's inner lower edge dips below p0: lift it clear of the sole
            low = centre[2] - float(np.abs(axes[2]) @ size)
            centre[2] += max(0.0, off[2] + _WALL_LIFT - low)
            name = f"wall_{j}_{k:02d}" if len(edges) > 2 else f"wall_{k:02d}"
            body.add(
                "geom",
                name=name,
                type="box",
                size=size,
                pos=centre,
                quat=_quat(axes),
                **common,
            )
            parts["wall"].append(name)
    s_foot = float(scale(0.0)) * 2.0 ** (-1.0 / n)  # the square inscribed in the bottom section
    body.add(
        "geom",
        name="bottom",
        type="box",
        size=(a * s_foot, b * s_foot, 0.5 * tb),
        pos=(off[0], off[1], 0.5 * tb + off[2]),
        **common,
    )
    parts["bottom"].append("bottom")
    curve = prof["curve"]
    if len(curve) <= 13:  # already coarse (the thesis mugs' 8 segments): kept as it is
        pts = curve
    else:  # 12 segments evenly spaced along the curve
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
        want = np.linspace(0.0, arc[-1], 13)
        pts = np.column_stack([np.interp(want, arc, curve[:, i]) for i in range(3)])
    n_seg = len(pts) - 1
    for k in range(n_seg):
        name = f"handle_{k}"
        body.add(
            "geom",
            name=name,
            type="capsule",
            size=(prof["radius"],),
            fromto=np.concatenate([pts[k], pts[k + 1]]),
            **common,
        )
        parts["handle"].append(name)
    return parts


def _mesh_piece_geoms(root: Any, body: Any, obj: Any, common: dict[str, Any]) -> dict:
    parts: dict[str, list[str]] = {"wall": [], "bottom": [], "handle": []}
    for k, (piece, part) in enumerate(obj.collision_pieces):
        mesh_name = f"mug_piece_{k:02d}"
        root.asset.add(
            "mesh",
            name=mesh_name,
            vertex=np.asarray(piece.vertices, dtype=float).ravel(),
            face=np.asarray(piece.faces, dtype=int).ravel(),
        )
        name = f"{part}_{k:02d}"
        body.add("geom", name=name, type="mesh", mesh=mesh_name, **common)
        parts.setdefault(part, []).append(name)
    return parts


def add_mug_collision(root: Any, body: Any, obj: Any, n_wall: int = 24) -> dict[str, list[str]]:
    """Add the collision geoms of mug ``obj`` to ``body`` (an MJCF body in the mug's resting
    frame; ``root`` gets mesh assets when needed); returns the geom names by part (module doc)."""
    if not (isinstance(n_wall, int | np.integer) and n_wall >= 8):
        raise ValueError(f"n_wall must be an integer >= 8, got {n_wall!r}")
    common = {
        "contype": MUG_CONTYPE,
        "conaffinity": MUG_CONTYPE,
        "condim": 4,
        "friction": (1.0, 0.01, 0.0001),
        "group": 3,
        "rgba": (0.4, 0.6, 0.9, 0.3),
        "mass": 0.0,
    }
    if hasattr(obj, "collision_pieces"):
        return _mesh_piece_geoms(root, body, obj, common)
    return _primitive_geoms(body, obj, int(n_wall), common)
