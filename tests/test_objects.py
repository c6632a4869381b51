"""Built-in objects: meshes, reference points, signed distance, rays, registry, pickling."""

from __future__ import annotations

import importlib.util
import pickle

import numpy as np
import pytest
from _oracles import parity_inside
from scipy.spatial import cKDTree

from tactile_envs.objects import (
    BUILTIN_NAMES,
    DEFAULT_OBJECT,
    NOVEL_MUGS,
    TRAINING_MUGS,
    RayHit,
    ShapeObject,
    list_objects,
    make_object,
)
from tactile_envs.objects import sdf as S
from tactile_envs.objects._geometry import closest_point_on_triangles
from tactile_envs.objects.builtin import build_builtin

HAVE_DECIMATION = importlib.util.find_spec("fast_simplification") is not None


@pytest.fixture(scope="module", params=BUILTIN_NAMES)
def builtin(request: pytest.FixtureRequest) -> ShapeObject:
    return make_object(request.param)


# ----------------------------------------------------------------------------------------------
# Meshes and the resting frame
# ----------------------------------------------------------------------------------------------


def test_mesh_is_watertight_outward_and_moderate(builtin: ShapeObject) -> None:
    mesh = builtin.mesh
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward winding
    if HAVE_DECIMATION:  # the optional fast_simplification package decimates meshes
        assert len(builtin.faces) <= 20000
    # Outward: the face normals point away from the solid (f grows along them).
    centers = mesh.triangles_center[::50]
    normals = mesh.face_normals[::50]
    step = 1e-3 * builtin.diagonal
    grows = builtin.signed_distance(centers + step * normals) > builtin.signed_distance(
        centers - step * normals
    )
    assert grows.mean() > 0.99


def test_resting_frame_and_default_sizes(builtin: ShapeObject) -> None:
    lo, hi = builtin.bounds
    assert abs(lo[2]) < 2e-4  # bottom on the table z = 0 (to within the marching-cubes cell)
    np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-12)
    assert 0.12 - 1e-3 <= builtin.extent.max() <= 0.20 + 1e-3
    assert builtin.diagonal == pytest.approx(np.linalg.norm(hi - lo))
    rlo, rhi = builtin.region(0.25)
    np.testing.assert_allclose(rlo, lo - 0.25 * builtin.extent)
    np.testing.assert_allclose(rhi, hi + 0.25 * builtin.extent)


def test_size_rescales_uniformly() -> None:
    small = make_object("duck", size=0.10, resolution=64, n_points=200)
    big = make_object("duck")
    assert small.extent.max() == pytest.approx(0.10, rel=2e-3)
    np.testing.assert_allclose(small.extent / big.extent, 0.10 / 0.15, rtol=5e-3)
    assert small.volume == pytest.approx(big.volume * (0.10 / 0.15) ** 3, rel=2e-2)


# ----------------------------------------------------------------------------------------------
# Reference points
# ----------------------------------------------------------------------------------------------


def test_reference_points_lie_on_surface_with_outward_normals(builtin: ShapeObject) -> None:
    pts, nrm = builtin.reference_points, builtin.reference_normals
    assert pts.shape == (4000, 3) and nrm.shape == (4000, 3)
    assert np.abs(builtin.signed_distance(pts)).max() < 1e-9
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-9)
    # Close to the mesh as well: exact point-to-triangle distance to the nearest faces.
    mesh = builtin.mesh
    _, idx = cKDTree(mesh.triangles_center).query(pts, k=64)
    tri = mesh.triangles[idx.ravel()]
    cp = closest_point_on_triangles(np.repeat(pts, 64, axis=0), tri[:, 0], tri[:, 1], tri[:, 2])
    d = np.linalg.norm(np.repeat(pts, 64, axis=0) - cp, axis=1).reshape(-1, 64).min(axis=1)
    assert d.max() < 1e-3 and np.median(d) < 1e-4  # chord sagitta of the decimated mesh
    # Outward: stepping along the normal leaves the solid, against it enters.
    step = 5e-4
    assert np.all(builtin.signed_distance(pts + step * nrm) > 0)
    assert np.mean(builtin.signed_distance(pts - step * nrm) < 0) > 0.99


def test_reference_points_are_evenly_spread() -> None:
    duck = make_object("duck")
    d, _ = cKDTree(duck.reference_points).query(duck.reference_points, k=2)
    nn = d[:, 1]
    # Uniform random samples would have a minimum spacing near 0.05 of the mean; these do not.
    assert nn.min() > 0.4 * nn.mean()
    assert nn.max() < 2.0 * nn.mean()


def test_extreme_points_are_the_argmin_argmax() -> None:
    duck = make_object(DEFAULT_OBJECT)
    ext = duck.extreme_points()
    p = duck.reference_points
    assert ext.shape == (6, 3)
    for axis in range(3):
        assert ext[2 * axis, axis] == p[:, axis].min()
        assert ext[2 * axis + 1, axis] == p[:, axis].max()
    # The beak (+x) and the tail (-x) of the duck; the head is the top.
    assert ext[1, 0] > 0.06 and ext[0, 0] < -0.06 and ext[5, 2] > 0.11


# ----------------------------------------------------------------------------------------------
# Signed distance
# ----------------------------------------------------------------------------------------------


def test_signed_distance_agrees_with_mesh_inside_test(builtin: ShapeObject) -> None:
    rng = np.random.default_rng(3)
    lo, hi = builtin.region(0.1)
    pts = rng.uniform(lo, hi, size=(700, 3))
    inside_f = builtin.contains(pts)
    inside_w = parity_inside(builtin.vertices, builtin.faces, pts)
    assert 0.05 < inside_f.mean() < 0.95  # the test sees both sides
    assert np.mean(inside_f == inside_w) >= 0.99


def test_sphere_signed_distance_and_mass_match_formulas() -> None:
    sphere = make_object("sphere", radius=0.05, resolution=80, n_points=500)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.1, 0.15, size=(500, 3))
    center = np.array([0.0, 0.0, 0.05])
    expected = np.linalg.norm(pts - sphere.field.offset - center, axis=1) - 0.05
    np.testing.assert_allclose(sphere.signed_distance(pts), expected, atol=1e-12)
    # The resting frame puts the centre at (0, 0, r) up to the mesh's centring (a few um).
    assert np.linalg.norm(sphere.field.offset) < 1e-5
    assert sphere.volume == pytest.approx(4 / 3 * np.pi * 0.05**3, rel=3e-3)
    np.testing.assert_allclose(sphere.center_mass, center, atol=2e-5)
    assert sphere.mass(1000.0) == pytest.approx(1000.0 * sphere.volume)


def test_primitives_are_exact_distances() -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.2, 0.2, size=(400, 3))
    torus = S.Torus((0, 0, 0), 0.06, 0.02)
    q = np.hypot(np.hypot(pts[:, 0], pts[:, 1]) - 0.06, pts[:, 2]) - 0.02
    np.testing.assert_allclose(torus(pts), q, atol=1e-12)
    box = S.RoundedBox((0, 0, 0), (0.05, 0.04, 0.03), 0.0)
    outside = pts[np.all(np.abs(pts) > [0.05, 0.04, 0.03], axis=1)]
    corner = np.sign(outside) * [0.05, 0.04, 0.03]
    np.testing.assert_allclose(box(outside), np.linalg.norm(outside - corner, axis=1), atol=1e-12)
    cone = S.RoundCone((0, 0, 0), (0.1, 0, 0), 0.03, 0.03)  # equal radii: a capsule
    cap = S.Capsule((0, 0, 0), (0.1, 0, 0), 0.03)
    np.testing.assert_allclose(cone(pts), cap(pts), atol=1e-12)


def test_field_is_a_distance_near_the_surface(builtin: ShapeObject) -> None:
    """f(p + d n) ~= d for small offsets along the normal (the Eikonal property, |grad f| = 1)."""
    p, n = builtin.reference_points[::4], builtin.reference_normals[::4]
    for d in (1e-3, -1e-3):
        err = np.abs(builtin.signed_distance(p + d * n) - d)
        assert np.quantile(err, 0.95) < 4e-4


def test_signed_distance_shapes_and_errors() -> None:
    duck = make_object("duck")
    assert np.shape(duck.signed_distance([0.0, 0.0, 0.05])) == ()
    assert duck.signed_distance(np.zeros((4, 5, 3))).shape == (4, 5)
    assert duck.contains([0.0, 0.0, 0.04]) and not duck.contains([0.0, 0.0, 0.5])
    with pytest.raises(ValueError, match="last dimension of 3"):
        duck.signed_distance(np.zeros((4, 2)))


# ----------------------------------------------------------------------------------------------
# Ray casting
# ----------------------------------------------------------------------------------------------


def _sphere_ray(o: np.ndarray, d: np.ndarray, c: np.ndarray, r: float) -> float:
    oc = o - c
    b = oc @ d
    disc = b * b - (oc @ oc - r * r)
    return -b - np.sqrt(disc) if disc >= 0 else np.inf


def test_ray_hits_sphere_where_the_formula_says() -> None:
    sphere = make_object("sphere", radius=0.05, resolution=80, n_points=500)
    center = sphere.field.offset + [0.0, 0.0, 0.05]
    rng = np.random.default_rng(7)
    for _ in range(30):
        o = center + rng.normal(size=3) * 0.1
        o *= 0.3 / np.linalg.norm(o - center) if np.linalg.norm(o - center) < 0.06 else 1.0
        target = center + rng.uniform(-0.04, 0.04, size=3)
        d = (target - o) / np.linalg.norm(target - o)
        t = _sphere_ray(o, d, center, 0.05)
        res = sphere.ray_intersect(o, d)
        assert isinstance(res, RayHit) and res.hit
        assert res.distance == pytest.approx(t, abs=1e-10)
        np.testing.assert_allclose(res.point, o + t * d, atol=1e-10)
        np.testing.assert_allclose(res.normal, (res.point - center) / 0.05, atol=1e-6)
        # Pointing away misses; a max_dist short of the surface misses too.
        away = sphere.ray_intersect(o, -d)
        assert not away.hit and np.isnan(away.point).all() and away.distance == np.inf
        assert not sphere.ray_intersect(o, d, max_dist=t - 1e-4).hit


def test_ray_from_inside_is_in_contact_and_batch_matches_single() -> None:
    duck = make_object("duck")
    inside = duck.ray_intersect([0.0, 0.0, 0.04], [1.0, 0.0, 0.0])
    assert inside.hit and inside.distance == 0.0
    rng = np.random.default_rng(5)
    origins = rng.normal(size=(40, 3)) * 0.3
    directions = -origins + rng.normal(size=(40, 3)) * 0.02 + [0, 0, 0.06]
    hit, pts, nrm, dist = duck.ray_intersect_batch(origins, directions, max_dist=1.0)
    assert hit.sum() > 20
    assert np.abs(duck.signed_distance(pts[hit])).max() < 1e-10
    for i in np.flatnonzero(hit)[:8]:
        single = duck.ray_intersect(origins[i], directions[i], max_dist=1.0)
        assert single.distance == pytest.approx(dist[i], abs=1e-12)
        # First crossing: the segment before the hit is entirely outside.
        u = directions[i] / np.linalg.norm(directions[i])
        seg = origins[i] + np.linspace(0, dist[i] - 1e-6, 400)[:, None] * u
        assert np.all(duck.signed_distance(seg) > 0)
    assert np.all(np.sum(nrm[hit] * directions[hit], axis=1) < 0)  # normals face the rays
    with pytest.raises(ValueError, match="non-zero"):
        duck.ray_intersect([0, 0, 1], [0, 0, 0])


# ----------------------------------------------------------------------------------------------
# Registry, caching, immutability, pickling
# ----------------------------------------------------------------------------------------------


def test_list_objects_and_unknown_name() -> None:
    names = list_objects()
    assert names[: len(BUILTIN_NAMES)] == list(BUILTIN_NAMES)
    assert "mug" in names and set(TRAINING_MUGS) | set(NOVEL_MUGS) <= set(names)
    assert DEFAULT_OBJECT == "duck"
    with pytest.raises(ValueError) as err:
        make_object("rubber_chicken")
    msg = str(err.value)
    assert "rubber_chicken" in msg and "duck" in msg and "mug_stormtrooper" in msg
    with pytest.raises(TypeError, match="spec"):
        make_object(42)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="size"):
        make_object("duck", size=-1.0)
    with pytest.raises(TypeError, match="sphere"):
        make_object("sphere", wobble=3)


def test_cached_objects_are_independent_and_read_only() -> None:
    a = make_object("teapot")
    b = make_object("teapot")
    assert a is not b and a.mesh is not b.mesh
    a.mesh.vertices += 1.0
    np.testing.assert_array_equal(b.mesh.vertices, b.vertices)
    np.testing.assert_array_equal(make_object("teapot").mesh.vertices, b.vertices)
    with pytest.raises(ValueError):
        a.vertices[0, 0] = 5.0
    with pytest.raises(ValueError):
        a.reference_points[0, 0] = 5.0
    a.info["note"] = "mine"
    assert "note" not in b.info


def test_pickle_round_trip() -> None:
    duck = make_object("duck")
    _ = duck.mesh  # a cached mesh must not break pickling
    back = pickle.loads(pickle.dumps(duck))
    np.testing.assert_array_equal(back.vertices, duck.vertices)
    np.testing.assert_array_equal(back.reference_normals, duck.reference_normals)
    rng = np.random.default_rng(2)
    pts = rng.uniform(-0.1, 0.1, size=(100, 3))
    np.testing.assert_array_equal(back.signed_distance(pts), duck.signed_distance(pts))
    r1 = back.ray_intersect([0.3, 0, 0.05], [-1, 0, 0])
    r2 = duck.ray_intersect([0.3, 0, 0.05], [-1, 0, 0])
    assert r1.hit and r1.distance == r2.distance
    np.testing.assert_array_equal(r1.normal, r2.normal)
    with pytest.raises(ValueError):
        back.vertices[0, 0] = 1.0


def test_reference_sampling_is_seeded() -> None:
    # Built twice from scratch (not through the cache): the same seed gives the same points.
    a = build_builtin("ellipsoid", n_points=500, seed=4, resolution=48)
    b = build_builtin("ellipsoid", n_points=500, seed=4, resolution=48)
    c = build_builtin("ellipsoid", n_points=500, seed=5, resolution=48)
    np.testing.assert_array_equal(a.reference_points, b.reference_points)
    assert not np.array_equal(a.reference_points, c.reference_points)
    assert len(a.reference_points) == 500


def test_line_intersect_finds_nearest_crossing_either_way() -> None:
    sphere = make_object("sphere", radius=0.05, resolution=80, n_points=500)
    center = sphere.field.offset + [0.0, 0.0, 0.05]
    rng = np.random.default_rng(8)
    for _ in range(10):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        # From inside: the line leaves the sphere at distance r - (p - c).d ... the nearer side.
        p = center + rng.uniform(-0.02, 0.02, size=3)
        hit = sphere.line_intersect(p, d)
        b = (p - center) @ d
        c = (p - center) @ (p - center) - 0.05**2
        roots = np.array([-b + np.sqrt(b * b - c), -b - np.sqrt(b * b - c)])
        assert hit.hit and hit.distance == pytest.approx(np.abs(roots).min(), abs=1e-10)
        np.testing.assert_allclose(hit.normal, (hit.point - center) / 0.05, atol=1e-6)
        # From outside, the line pointing away still meets the sphere behind the point.
        q = center + 0.08 * d
        back = sphere.line_intersect(q, d)
        assert back.hit and back.distance == pytest.approx(0.03, abs=1e-10)
        assert not sphere.ray_intersect(q, d).hit
    assert not sphere.line_intersect(center + [0.2, 0, 0], [0, 0, 1]).hit


def test_sample_surface_is_seeded_and_on_the_surface() -> None:
    duck = make_object("duck")
    p1, n1 = duck.sample_surface(300, seed=1)
    p2, _ = duck.sample_surface(300, seed=np.random.default_rng(1))
    np.testing.assert_array_equal(p1, p2)
    assert np.abs(duck.signed_distance(p1)).max() < 1e-9
    np.testing.assert_allclose(np.linalg.norm(n1, axis=1), 1.0, atol=1e-9)
    with pytest.raises(ValueError, match="n must be"):
        duck.sample_surface(0)
