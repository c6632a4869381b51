"""Users' mug meshes: body, dims and handle direction found from the shape; clear errors."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import trimesh
from _family_mugs import first_family_mug

from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.objects import mug_families as F
from tactile_envs.objects.mug_mesh import MeshMugObject, NotAMugError, load_mug_mesh
from tactile_envs.sim.grasp_scene import build_grasp_scene

FAST_LOAD = {"sdf_resolution": 64, "max_faces": 8000, "n_points": 500}
YAW_DEG = 37.0


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A rounded-square mug with a C handle, turned by 37 deg and moved, written as .obj."""
    params = F.family_mug_parameters(first_family_mug("rounded_square", "C"))
    mug = F.make_family_mug(params, spacing=0.002, max_faces=None, n_points=200)
    c, s = np.cos(np.radians(YAW_DEG)), np.sin(np.radians(YAW_DEG))
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    v = (mug.vertices - mug.body_center) @ rot.T + [0.21, -0.05, 0.0]
    path = tmp_path_factory.mktemp("mugs") / "square_mug.obj"
    trimesh.Trimesh(v, mug.faces).export(path)
    return mug, path, load_mug_mesh(path, **FAST_LOAD)


def test_handle_direction_and_dims_found_from_the_shape(exported) -> None:
    mug, _, got = exported
    assert isinstance(got, MeshMugObject)
    angle = np.degrees(np.arctan2(got.handle_direction[1], got.handle_direction[0]))
    assert abs((angle - YAW_DEG + 180.0) % 360.0 - 180.0) < 5.0
    np.testing.assert_allclose(got.dims, mug.dims, atol=3e-3)
    assert got.wall_thickness == pytest.approx(mug.wall_thickness, abs=1.5e-3)
    assert got.bottom_thickness == pytest.approx(mug.bottom_thickness, abs=1e-3)
    np.testing.assert_allclose(got.handle_span, mug.handle_span, atol=3e-3)
    assert got.handle_reach == pytest.approx(mug.handle_reach, abs=3e-3)
    # the body test excludes the handle: the handle's far end is outside, the axis inside
    h = np.asarray(got.handle_direction)
    z = 0.5 * sum(got.handle_span)
    tip = got.body_center + (got.handle_reach - mug.handle_radius) * h + [0, 0, z]
    assert got.signed_distance(tip) < 0 and not got.body_contains(tip)[0]
    assert got.body_contains(got.body_center + [0, 0, z])[0]
    parts = [p for _, p in got.collision_pieces]
    assert "handle" in parts and "wall" in parts
    for piece, part in got.collision_pieces:  # handle pieces lie on the handle's side
        if part == "handle":
            assert (piece.centroid[:2] - got.body_center[:2]) @ h[:2] > max(got.body_radii)


def test_mesh_mug_rests_and_its_handle_pieces_are_labelled(exported) -> None:
    _, _, got = exported
    sc = build_grasp_scene(got)
    m, d = sc.model, sc.data
    assert "handle" in set(sc.part_of_geom.values())
    mujoco.mj_resetData(m, d)
    sc.place_object(0.4)
    mujoco.mj_forward(m, d)
    p0, _ = sc.object_pose()
    for _ in range(500):
        mujoco.mj_step(m, d)
    p1, r1 = sc.object_pose()
    assert np.linalg.norm(p1 - p0) < 1e-3 and r1[2, 2] > np.cos(np.radians(1.0))
    sc.close()


def test_env_takes_a_mug_mesh_path(exported, monkeypatch) -> None:
    _, path, got = exported
    from tactile_envs.objects import grasp_mugs

    monkeypatch.setattr(grasp_mugs, "load_mug_mesh", lambda p: got)  # the loaded one (speed)
    env = TaskGraspEnv(mugs=str(path))
    obs, info = env.reset(seed=0, options={"yaw": 0.5})
    assert info["mug"] == str(path)
    h = np.asarray(got.handle_direction)
    c, s = np.cos(0.5), np.sin(0.5)
    np.testing.assert_allclose(
        obs["handle_direction"], [c * h[0] - s * h[1], s * h[0] + c * h[1], 0.0], atol=1e-6
    )
    np.testing.assert_allclose(obs["object_dims"], got.dims, atol=1e-6)
    env.close()


def test_non_mug_meshes_are_refused_clearly(tmp_path) -> None:
    solid = tmp_path / "solid.stl"
    trimesh.creation.cylinder(radius=0.04, height=0.1).apply_translation([0, 0, 0.05]).export(solid)
    with pytest.raises(NotAMugError, match="no cavity"):
        load_mug_mesh(solid, **FAST_LOAD)
    tube = tmp_path / "tube.stl"
    trimesh.creation.annulus(r_min=0.036, r_max=0.04, height=0.1).apply_translation(
        [0, 0, 0.05]
    ).export(tube)
    with pytest.raises(NotAMugError, match="no handle found"):
        load_mug_mesh(tube, **FAST_LOAD)
    slab = tmp_path / "slab.stl"
    trimesh.creation.box((0.12, 0.03, 0.1)).apply_translation([0, 0, 0.05]).export(slab)
    with pytest.raises(NotAMugError, match="near-axisymmetric"):
        load_mug_mesh(slab, **FAST_LOAD)
    tiny = tmp_path / "millimetres.stl"
    trimesh.creation.box((80.0, 80.0, 100.0)).export(tiny)
    with pytest.raises(NotAMugError, match="metres"):
        load_mug_mesh(tiny)
    with pytest.raises(FileNotFoundError):
        load_mug_mesh(tmp_path / "missing.stl")
