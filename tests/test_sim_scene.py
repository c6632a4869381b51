"""Scene assembly: object pose and adapters, collision choice, sensors, headless rendering."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from tactile_envs.sim import DEFAULT_OBJECT_POSITION, build_scene


@pytest.fixture(scope="module")
def scene():
    s = build_scene()
    yield s
    s.close()


@pytest.mark.render
def test_render_is_not_blank_and_markers_show(scene):
    img = scene.render(160, 120)
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert img.std() > 10 and len(np.unique(img.reshape(-1, 3), axis=0)) > 50
    spot = scene.object_centre + [0.0, -0.25, 0.3]  # in free space, in view
    scene.set_markers([spot], radius=0.05, rgba=(1.0, 0.0, 1.0, 1.0))
    marked = scene.render(160, 120)
    scene.set_markers(None)
    diff = np.abs(marked.astype(int) - img.astype(int)).sum(axis=2)
    assert (diff > 60).sum() > 20  # a magenta blob appeared
    with pytest.raises(ValueError, match="camera"):
        scene.render(64, 48, camera="nope")
    with pytest.raises(ValueError, match="width"):
        scene.render(0, 48)


def test_object_pose_and_trimesh_adapter():
    box = trimesh.creation.box(extents=(0.06, 0.04, 0.1))
    box.apply_translation([0, 0, 0.05])
    pose = np.eye(4)
    pose[:3, :3] = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])[:3, :3]
    pose[:3, 3] = DEFAULT_OBJECT_POSITION + [0.02, -0.03, 0.0]

    class Shape:  # anything with a .mesh works (the ShapeObject contract)
        mesh = box
        name = "slab"

    s = build_scene(Shape(), pose)
    try:
        assert s.collision == "convex" and s.object_name == "slab"
        np.testing.assert_allclose(s.data.xpos[s.object_body_id], pose[:3, 3], atol=1e-9)
        # the rotated box is 0.06 along world y: a ray along -y hits its face at y0 + 0.03
        import mujoco

        n = np.zeros(3)
        start = pose[:3, 3] + [0, 0.2, 0.05]
        d = mujoco.mj_rayMesh(s.model, s.data, s.object_geom_id, start, np.array([0, -1.0, 0]), n)
        assert d == pytest.approx(0.2 - 0.03, abs=1e-6)
        np.testing.assert_allclose(n, [0, 1, 0], atol=1e-6)
    finally:
        s.close()


def test_concave_object_uses_sdf_collision():
    ring = trimesh.creation.annulus(r_min=0.03, r_max=0.05, height=0.04)
    ring.apply_translation([0, 0, 0.02])
    s = build_scene(ring)
    try:
        assert s.collision == "sdf"
    finally:
        s.close()


def test_bad_arguments():
    with pytest.raises(TypeError, match="trimesh"):
        build_scene(42)
    with pytest.raises(ValueError, match="object_pose"):
        build_scene(None, np.zeros(2))
    with pytest.raises(ValueError, match="collision"):
        build_scene(None, collision="hull")


def test_touch_sensors_read_a_pressed_cell(scene):
    from tactile_envs.sim import TouchExecutor

    scene.reset()
    c = scene.object_centre
    res = TouchExecutor(scene, "physics").touch(c + [0, 0, 0.04], np.array([0, 0, -1.0]))
    assert res.status == "contact" and res.pad == "f3"
    pads = scene.pad_readings()
    assert pads["f3"].max() > 0 and pads["palm"].max() == 0 and pads["f1"].max() == 0
    assert int(np.argmax(pads["f3"])) == res.cell
    # pressing the tip loads the distal joint: the strain gauge of F3 reads a torque
    sg = scene.strain_gauges()
    assert abs(sg[2]) > 1e-4 and abs(sg[2]) > abs(sg[0])


def test_set_object_pose_moves_object_for_rays_without_recompiling():
    from tactile_envs.sim import TouchExecutor

    sc = build_scene(
        trimesh.creation.box(extents=(0.06, 0.06, 0.06)).apply_translation([0, 0, 0.03])
    )
    touch = TouchExecutor(sc, mode="ray")
    top = DEFAULT_OBJECT_POSITION + np.array([0.0, 0.0, 0.06])
    hit = touch.touch(top + [0.0, 0.0, 0.01], np.array([0.0, 0.0, -1.0]))
    assert hit.status == "contact" and abs(hit.point[2] - top[2]) < 1e-6
    # Move the box 10 cm along +y and yaw it by 45 deg: the old line now misses, the new one hits.
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    pose = np.eye(4)
    pose[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    pose[:3, 3] = DEFAULT_OBJECT_POSITION + [0.0, 0.10, 0.0]
    model_before = sc.model
    sc.set_object_pose(pose)
    assert sc.model is model_before
    assert touch.touch(top + [0.0, 0.0, 0.01], np.array([0.0, 0.0, -1.0])).status == "miss"
    # A side ray at the yawed box's corner direction meets it at half the diagonal, 0.03 * sqrt(2).
    centre = pose[:3, 3] + [0.0, 0.0, 0.03]
    side = touch.touch(
        centre + [0.2, 0.0, 0.0], np.array([-1.0, 0.0, 0.0]), standoff=0.01, max_travel=0.5
    )
    assert side.status == "contact"
    assert side.point[0] - centre[0] == pytest.approx(0.03 * np.sqrt(2), abs=1e-6)
    np.testing.assert_allclose(sc.object_to_world([0.0, 0.0, 0.03]), centre, atol=1e-12)


def test_non_finite_pose_names_the_values_not_the_shape():
    pose = np.eye(4)
    pose[0, 0] = np.nan
    with pytest.raises(ValueError, match="object_pose must hold finite numbers"):
        build_scene(None, pose)
