"""The object-only ray caster gives today's ``mj_rayMesh`` hits and normals, and ray touches
need no robot scene."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tactile_envs.exploration import yaw_pose
from tactile_envs.objects import make_object
from tactile_envs.objects.raycast import MeshRayCaster
from tactile_envs.sim.scene import build_scene
from tactile_envs.sim.touch import RayTouch, TouchExecutor


@pytest.fixture(scope="module")
def placed() -> tuple:
    obj = make_object("suite:9001")  # a held-out suite object (a mesh of 5,000 triangles)
    scene = build_scene(obj)
    pose = yaw_pose(0.7, np.array([0.55, 0.1, 0.0]))
    scene.set_object_pose(pose)
    yield obj, scene, pose
    scene.close()


def test_hits_and_normals_equal_mj_raymesh_on_random_rays(placed) -> None:
    obj, scene, pose = placed
    caster = obj.ray_caster
    rng = np.random.default_rng(0)
    centre = scene.object_centre
    normal = np.zeros(3)
    hits = inside = 0
    for _ in range(300):
        origin = centre + rng.normal(size=3) * 0.12
        u = centre + rng.normal(size=3) * 0.03 - origin
        u /= np.linalg.norm(u)
        ref = mujoco.mj_rayMesh(scene.model, scene.data, scene.object_geom_id, origin, u, normal)
        dist, n = caster.cast_world(origin, u, pose)
        assert (ref >= 0) == (dist >= 0)
        if ref >= 0:
            hits += 1
            inside += bool(np.dot(n, u) > 0)
            # MuJoCo stores mesh vertices in float32: its hits are off by ~1e-8 m, its normals
            # by ~1e-5 (measured 4e-8 and 1.2e-5 on this object).
            assert dist == pytest.approx(ref, abs=1e-6)
            np.testing.assert_allclose(n, normal / np.linalg.norm(normal), atol=1e-4)
            assert np.dot(n, u) * np.dot(normal, u) > 0  # the same side: the inside check agrees
    assert hits > 100 and inside > 5  # both outside and inside origins were tested


def test_ray_touch_equals_the_scene_executor_including_the_inside_check(placed) -> None:
    obj, scene, pose = placed
    ours = RayTouch(obj.ray_caster, pose)
    theirs = TouchExecutor(scene, mode="ray")
    rng = np.random.default_rng(1)
    centre = scene.object_centre
    statuses = set()
    for _ in range(100):
        p = centre + rng.normal(size=3) * 0.05
        u = rng.normal(size=3)
        standoff = 0.02 + 0.1 * rng.random()
        a = ours.touch(p, u, standoff=standoff, max_travel=0.25)
        b = theirs.touch(p, u, standoff=standoff, max_travel=0.25)
        statuses.add(a.status)
        assert (a.status, a.message) == (b.status, b.message)
        if a.status == "contact":
            np.testing.assert_allclose(a.point, b.point, atol=1e-6)
            np.testing.assert_allclose(a.normal, b.normal, atol=1e-4)
            assert a.travel == pytest.approx(b.travel, abs=1e-6)
    assert statuses == {"contact", "miss", "unreachable"}


def test_caster_agrees_with_a_direct_hit_on_a_known_triangle() -> None:
    caster = MeshRayCaster(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]))
    dist, n = caster.cast(np.array([0.25, 0.25, 2.0]), np.array([0.0, 0.0, -2.0]))
    assert dist == pytest.approx(1.0)  # in units of |direction|
    np.testing.assert_allclose(n, [0, 0, 1])
    assert caster.cast(np.array([0.8, 0.8, 2.0]), np.array([0.0, 0.0, -1.0])) == (-1.0, None)
    assert caster.cast(np.array([0.25, 0.25, 2.0]), np.array([0.0, 0.0, 1.0]))[0] == -1.0
    with pytest.raises(ValueError, match=r"face indices must lie in \[0, 3\)"):
        MeshRayCaster(np.zeros((3, 3)), np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match="non-empty"):
        MeshRayCaster(np.zeros((3, 3)), np.zeros((0, 3), dtype=int))


def test_a_ray_touch_episode_builds_no_robot_scene() -> None:
    import gymnasium as gym

    import tactile_envs  # noqa: F401

    env = gym.make("TactileExploration-v0", object="sphere", R=16, K=16, touch_budget=2)
    env.reset(seed=0)
    env.step(0)
    assert len(env.unwrapped._scenes) == 0  # rays alone: nothing compiled
    env.close()
