"""The fingertip as a swept sphere: the exact first contact of a sphere moving along a line on a
triangle mesh, and ray touches and mug perception that model the BarrettHand's 9 mm fingertip."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from trimesh.triangles import closest_point

from tactile_envs.objects import grasp_mug
from tactile_envs.objects.raycast import MeshRayCaster
from tactile_envs.perception import MugPerception
from tactile_envs.sim.model_gen import FINGERTIP_RADIUS
from tactile_envs.sim.touch import RayTouch

R = FINGERTIP_RADIUS


def _mesh_distance(mesh: trimesh.Trimesh, q: np.ndarray) -> float:
    """Distance of ``q`` to the mesh by brute force over every triangle (trimesh)."""
    tri = mesh.triangles
    return float(
        np.min(np.linalg.norm(closest_point(tri, np.repeat(q[None], len(tri), 0)) - q, axis=1))
    )


@pytest.mark.parametrize("shape", ["box", "cylinder", "icosphere"])
def test_the_sphere_stops_at_the_radius_and_never_earlier(shape: str) -> None:
    mesh = {
        "box": trimesh.creation.box((0.08, 0.06, 0.1)),
        "cylinder": trimesh.creation.cylinder(0.04, 0.1, sections=48),
        "icosphere": trimesh.creation.icosphere(subdivisions=2, radius=0.05),
    }[shape]
    caster = MeshRayCaster(mesh.vertices, mesh.faces)
    rng = np.random.default_rng(0)
    hits = misses = 0
    for _ in range(60):
        o = rng.normal(size=3)
        o *= 0.2 / np.linalg.norm(o)
        d = rng.uniform(-0.07, 0.07, 3) - o  # lines through the object, grazing it, missing it
        t, point, normal = caster.sphere_cast(o, d, R)
        du = d / np.linalg.norm(d)
        ts = np.linspace(0.0, 0.4, 161)
        dist = np.array([_mesh_distance(mesh, o + s * du) for s in ts])
        if t < 0:
            misses += 1
            assert dist.min() > R - 1e-6, "a sphere that passes within its radius is a contact"
            continue
        hits += 1
        centre = o + t * d
        # touching: the centre at exactly the radius from the mesh, from the reported point
        assert _mesh_distance(mesh, centre) == pytest.approx(R, abs=1e-9)
        assert np.linalg.norm(centre - point) == pytest.approx(R, abs=1e-12)
        np.testing.assert_allclose(normal, (centre - point) / R, atol=1e-9)
        # and nowhere earlier on the line
        travel = t * np.linalg.norm(d)
        assert np.all(dist[ts < travel - 1e-4] > R - 1e-6)
    assert hits > 20 and misses > 10


def test_known_contacts_on_a_triangle_face_edge_and_vertex() -> None:
    caster = MeshRayCaster(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]))
    # the face: straight down onto the interior, stopping one radius above it
    t, p, n = caster.sphere_cast(np.array([0.25, 0.25, 2.0]), np.array([0.0, 0.0, -2.0]), 0.1)
    assert t == pytest.approx(0.95)  # (2 - 0.1) / |direction|
    np.testing.assert_allclose(p, [0.25, 0.25, 0.0], atol=1e-12)
    np.testing.assert_allclose(n, [0, 0, 1], atol=1e-12)
    # an edge: a line parallel to the triangle's x edge, 0.05 below its plane and outside it in y
    t, p, n = caster.sphere_cast(np.array([0.5, -0.5, -0.05]), np.array([0.0, 1.0, 0.0]), 0.1)
    assert t == pytest.approx(0.5 - np.sqrt(0.1**2 - 0.05**2))
    np.testing.assert_allclose(p, [0.5, 0.0, 0.0], atol=1e-12)
    # a vertex: along the diagonal beyond the corner (1, 0, 0)
    t, p, n = caster.sphere_cast(np.array([2.0, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), 0.1)
    assert t == pytest.approx(0.9)
    np.testing.assert_allclose(p, [1.0, 0.0, 0.0], atol=1e-12)
    # a line passing 0.15 above the face misses a sphere of 0.1
    assert caster.sphere_cast(np.array([-1, 0.2, 0.15]), np.array([1.0, 0, 0]), 0.1)[0] == -1.0
    # overlapping at the start
    assert caster.sphere_cast(np.array([0.2, 0.2, 0.05]), np.array([0, 0, 1.0]), 0.1)[0] == 0.0
    with pytest.raises(ValueError, match="radius must be a finite number > 0"):
        caster.sphere_cast(np.zeros(3), np.array([0, 0, 1.0]), -0.01)


def test_a_fingertip_touches_a_surface_that_a_zero_radius_line_passes() -> None:
    obj = grasp_mug("mug_black")
    pose = np.eye(4)
    line = RayTouch(obj.ray_caster, pose)
    tip = RayTouch(obj.ray_caster, pose, tip_radius=R)
    top = float(obj.vertices[:, 2].max())
    x = float(obj.vertices[:, 0].mean())
    y = float(obj.vertices[:, 1].max())
    # a horizontal line 5 mm above the mug's highest point: the line misses, the fingertip lands
    p = np.array([x, y + 0.05, top + 0.005])
    u = np.array([0.0, -1.0, 0.0])
    assert line.touch(p, u, standoff=0.06, max_travel=0.3).status == "miss"
    res = tip.touch(p, u, standoff=0.06, max_travel=0.3)
    assert res.status == "contact"
    assert res.point[2] <= top + 1e-9 and res.point[2] > top - R  # a point of the mug's top
    with pytest.raises(ValueError, match="tip_radius must be a finite number >= 0"):
        RayTouch(obj.ray_caster, pose, tip_radius=float("nan"))


def test_mug_perception_with_the_fingertip_still_finds_the_handle() -> None:
    obj = grasp_mug("suite:9001")
    errs = []
    for yaw in (0.3, 2.1):
        per = MugPerception(obj, yaw, fingertip_radius=R)
        per.run(0)
        errs.append(per.errors())
    for e in errs:
        # measured: handle within 1 deg, dims within 0.6 mm, with the fingertip modelled
        assert e["handle_angle_error_deg"] < 5.0
        assert np.max(np.abs(e["dims_error_mm"])) < 3.0
    with pytest.raises(ValueError, match="fingertip_radius applies to ray touches"):
        MugPerception(obj, 0.0, touch_model="physics", fingertip_radius=R)


def test_task_grasp_perceives_with_the_fingertip() -> None:
    from tactile_envs.envs.task_grasp import TaskGraspEnv

    env = TaskGraspEnv(mugs="suite:test", perception="tactile", touch_budget=0, fingertip_radius=R)
    _, info = env.reset(seed=0)
    assert env.fingertip_radius == R
    assert info["handle_angle_error_deg"] < 5.0 and np.max(np.abs(info["dims_error_mm"])) < 3.0
    env.close()
    with pytest.raises(ValueError, match="fingertip_radius must be a finite number >= 0"):
        TaskGraspEnv(perception="tactile", fingertip_radius=-0.009)
    from tactile_envs.envs.touch_then_grasp import TouchThenGraspEnv

    with pytest.raises(ValueError, match="fingertip_radius applies to ray touches"):
        TouchThenGraspEnv(touch_model="physics", fingertip_radius=R)
