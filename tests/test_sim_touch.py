"""Touch execution: physics vs ray agreement, inside/on/outside targets, misses, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from _scenes import scene_fixture

from tactile_envs.sim import TouchExecutor

AGREE_TOL = 5e-3
SURFACE_TOL = 3e-3


sphere_scene = scene_fixture("sphere", "sphere_scene")
box_scene = scene_fixture("rounded_box", "box_scene")
mug_scene = scene_fixture("mug_thermos", "mug_scene")


def _sphere_lines(obj, n=20):
    """Points on the sphere's upper half (the half the fingertip reaches), u along -normal."""
    c = obj.bounds.mean(axis=0)
    r = 0.5 * (obj.bounds[1, 2] - obj.bounds[0, 2])
    golden = np.pi * (3.0 - np.sqrt(5.0))
    out = []
    for k in range(n):
        z = 0.05 + 0.95 * k / (n - 1)
        rho = np.sqrt(1 - z * z)
        v = np.array([rho * np.cos(golden * k), rho * np.sin(golden * k), z])
        out.append((c + r * v, -v))
    return out


def _box_lines(obj):
    """4 points on the top face and 4 on each side face (away from the rounded edges)."""
    lo, hi = obj.bounds
    c = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    out = []
    for fx, fy in ((-0.4, -0.4), (-0.4, 0.4), (0.4, -0.4), (0.4, 0.4)):
        out.append(
            (np.array([c[0] + fx * half[0], c[1] + fy * half[1], hi[2]]), np.array([0, 0, -1.0]))
        )
    for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
        other = 1 - axis
        for f_lat, f_z in ((-0.4, 0.35), (0.4, 0.65), (0.0, 0.5), (0.3, 0.3)):
            p = c.copy()
            p[axis] = c[axis] + sign * half[axis]
            p[other] = c[other] + f_lat * half[other]
            p[2] = lo[2] + f_z * (hi[2] - lo[2])
            n = np.zeros(3)
            n[axis] = sign
            out.append((p, -n))
    return out


def _mug_lines(scene, obj, n=20):
    """Radial lines onto the mug body's outer side, over 220 deg away from the handle."""
    ray = TouchExecutor(scene, "ray")
    hd = np.asarray(obj.handle_direction, dtype=float)
    base = np.arctan2(hd[1], hd[0])
    height = obj.bounds[1, 2]
    out = []
    for k in range(n):
        az = base + np.radians(70 + 220 * k / (n - 1))
        z = height * (0.2 + 0.6 * ((7 * k) % n) / (n - 1))
        v = np.array([np.cos(az), np.sin(az), 0.0])
        probe = ray.touch(scene.object_to_world(np.array([0, 0, z]) + 0.07 * v), -v)
        assert probe.status == "contact"
        out.append((scene.world_to_object(probe.point), -v))
    return out


def _agreement(scene, lines):
    ray = TouchExecutor(scene, "ray")
    phys = TouchExecutor(scene, "physics")
    R = scene.object_pose[:3, :3]
    errs = []
    for p_obj, u_obj in lines:
        p, u = scene.object_to_world(p_obj), R @ u_obj
        a, b = ray.touch(p, u), phys.touch(p, u)
        assert a.status == "contact", a.message
        assert b.status == "contact", b.message
        assert b.pad == "f3" and 0 <= b.cell < 24 and b.force > 0
        assert b.sim_time > 0 and b.path_length >= b.travel > 0
        errs.append(np.linalg.norm(a.point - b.point))
        # the normal points against the approach
        assert np.dot(b.normal, u) < -0.8 and np.dot(a.normal, u) < -0.8
    return np.array(errs)


def test_physics_and_ray_agree_on_sphere(sphere_scene):
    scene, obj = sphere_scene
    errs = _agreement(scene, _sphere_lines(obj))
    assert len(errs) >= 20 and errs.max() < AGREE_TOL, errs


def test_physics_and_ray_agree_on_box(box_scene):
    scene, obj = box_scene
    errs = _agreement(scene, _box_lines(obj))
    assert len(errs) >= 20 and errs.max() < AGREE_TOL, errs


def test_physics_and_ray_agree_on_mug(mug_scene):
    scene, obj = mug_scene
    assert scene.collision == "sdf"  # the mug is concave: non-convex SDF collision
    errs = _agreement(scene, _mug_lines(scene, obj))
    assert len(errs) >= 20 and errs.max() < AGREE_TOL, errs


@pytest.mark.parametrize("mode", ["ray", "physics"])
def test_inside_on_outside_targets_touch_the_surface(sphere_scene, mode):
    scene, obj = sphere_scene
    ex = TouchExecutor(scene, mode)
    c = obj.bounds.mean(axis=0)
    r = 0.5 * (obj.bounds[1, 2] - obj.bounds[0, 2])
    v = np.array([0.3, -0.5, 0.8])
    v /= np.linalg.norm(v)
    travels = []
    for offset in (-0.02, 0.0, 0.03):  # p inside, on, outside
        p = scene.object_to_world(c + (r + offset) * v)
        res = ex.touch(p, -v)
        assert res.status == "contact", res.message
        sd = obj.signed_distance(scene.world_to_object(res.point)[None])[0]
        assert abs(sd) < SURFACE_TOL, (offset, sd)
        # before p when p is inside, beyond it when outside
        along = float(np.dot(res.point - p, -v))
        assert along == pytest.approx(offset, abs=SURFACE_TOL)
        travels.append(res.travel)
    # travel from the standoff: d - 0.02, d, d + 0.03
    np.testing.assert_allclose(
        travels, ex.standoff + np.array([-0.02, 0.0, 0.03]), atol=SURFACE_TOL
    )


@pytest.mark.parametrize("mode", ["ray", "physics"])
def test_a_line_that_misses_reports_a_miss(sphere_scene, mode):
    scene, obj = sphere_scene
    ex = TouchExecutor(scene, mode)
    c = scene.object_to_world(obj.bounds.mean(axis=0))
    r = 0.5 * (obj.bounds[1, 2] - obj.bounds[0, 2])
    p = c + np.array([0.0, 0.0, r + 0.04])  # 4 cm above the top, moving sideways
    res = ex.touch(p, np.array([0.0, 1.0, 0.0]))
    assert res.status == "miss" and res.point is None and res.travel == pytest.approx(0.15)


@pytest.mark.determinism
def test_same_inputs_same_result(sphere_scene):
    scene, obj = sphere_scene
    c = scene.object_to_world(obj.bounds.mean(axis=0))
    p, u = c + [0.0, 0.06, 0.0], np.array([0.0, -1.0, 0.0])
    phys = TouchExecutor(scene, "physics")
    out = []
    for _ in range(2):
        scene.reset()
        out.append(phys.touch(p, u))
    np.testing.assert_array_equal(out[0].point, out[1].point)
    assert out[0].force == out[1].force and out[0].sim_time == out[1].sim_time
    noisy = TouchExecutor(scene, "ray", noise_std=0.002)
    a = noisy.touch(p, u, rng=np.random.default_rng(5))
    b = noisy.touch(p, u, rng=np.random.default_rng(5))
    clean = TouchExecutor(scene, "ray").touch(p, u)
    np.testing.assert_array_equal(a.point, b.point)
    assert 0 < np.linalg.norm(a.point - clean.point) < 0.02


def test_unreachable_and_bad_input(sphere_scene):
    scene, _ = sphere_scene
    phys = TouchExecutor(scene, "physics")
    res = phys.touch(np.array([1.6, 0.0, 0.8]), np.array([1.0, 0.0, 0.0]))
    assert res.status == "unreachable" and "unreachable" in res.message
    with pytest.raises(ValueError, match="mode"):
        TouchExecutor(scene, "laser")
    with pytest.raises(ValueError, match="rng"):
        TouchExecutor(scene, "ray", noise_std=0.001).touch([0.5, 0, 0.8], [0, 0, -1])
    with pytest.raises(ValueError, match="u must be non-zero"):
        TouchExecutor(scene, "ray").touch([0.5, 0, 0.8], [0, 0, 0])
    with pytest.raises(ValueError, match="max_travel"):
        TouchExecutor(scene, "ray", standoff=0.2, max_travel=0.1)
