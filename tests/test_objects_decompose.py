"""Convex decomposition for hull-based collision (MuJoCo): pieces hug the solid and cover it."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from tactile_envs.objects import ShapeObject, make_object


def inside_any(hulls: list[trimesh.Trimesh], pts: np.ndarray) -> np.ndarray:
    inside = np.zeros(len(pts), dtype=bool)
    for h in hulls:
        d = np.einsum("ij,ij->i", h.face_normals, h.triangles[:, 0])
        inside |= np.all(pts @ h.face_normals.T <= d + 1e-12, axis=1)
    return inside


def check(obj: ShapeObject, hulls: list[trimesh.Trimesh], max_out: float, min_cover: float) -> None:
    assert all(h.is_watertight and h.is_convex and h.volume > 0 for h in hulls)
    pts = np.random.default_rng(0).uniform(*obj.region(0.05), size=(15000, 3))
    sd = obj.signed_distance(pts)
    ih = inside_any(hulls, pts)
    assert sd[ih].max() < max_out  # no piece bulges far out of the solid
    assert ih[sd < -1e-3].mean() > min_cover  # and together they fill it
    # The single convex hull, what MuJoCo would use otherwise, is much worse.
    single = inside_any([trimesh.convex.convex_hull(obj.vertices)], pts)
    assert sd[single].max() > 2 * max_out


def test_mug_pieces_keep_cavity_and_handle_hole_open() -> None:
    mug = make_object("mug_stitch", spacing=0.002, max_faces=None, n_points=200)
    hulls = mug.convex_decomposition()
    assert len(hulls) == 24 + 1 + 8
    check(mug, hulls, max_out=1.5e-3, min_cover=0.97)
    c = mug.body_center
    cavity = c + [0.0, 0.0, 0.5 * mug.lip_height]
    # Halfway between the outer wall and the inner edge of the handle, at the handle's height.
    a = mug.body_radii[0]
    hole = c + [0.5 * (a + mug.handle_reach - 2 * 0.0055), 0.0, mug.handle_center[2] - c[2]]
    assert mug.signed_distance(hole) > 0.005
    assert not inside_any(hulls, np.stack([cavity, hole])).any()
    assert len(mug.convex_decomposition(max_parts=12)) <= 12


def test_torus_decomposition_keeps_the_hole() -> None:
    torus = make_object("torus", n_points=200, resolution=64)
    hulls = torus.convex_decomposition(max_parts=24, spacing=torus.extent.max() / 60)
    assert 2 <= len(hulls) <= 24
    check(torus, hulls, max_out=0.01 * torus.diagonal + 2e-3, min_cover=0.95)
    assert not inside_any(hulls, np.array([[0.0, 0.0, 0.02]])).any()
    with pytest.raises(ValueError, match="max_parts"):
        torus.convex_decomposition(max_parts=0)
