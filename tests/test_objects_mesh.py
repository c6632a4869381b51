"""Mesh-file objects: loading, framing, grid signed distance, ray casting and clear errors."""

from __future__ import annotations

import importlib.util
import pickle
from pathlib import Path

import numpy as np
import pytest
import trimesh
from _oracles import parity_inside

from tactile_envs.objects import (
    MeshFileNotFoundError,
    MeshLoadError,
    ShapeObject,
    load_mesh_object,
    make_object,
)

HAVE_DECIMATION = importlib.util.find_spec("fast_simplification") is not None


@pytest.fixture(scope="module")
def box_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A 2 x 1 x 0.5 box, off-centre, exported in three formats."""
    folder = tmp_path_factory.mktemp("meshes")
    box = trimesh.creation.box(extents=(2.0, 1.0, 0.5))
    box.apply_translation((3.0, -1.0, 7.0))
    out = {}
    for ext in ("stl", "ply", "obj"):
        path = folder / f"box.{ext}"
        box.export(path)
        out[ext] = path
    return out


@pytest.mark.parametrize("ext", ["stl", "ply", "obj"])
def test_box_is_scaled_and_put_in_resting_frame(box_files: dict[str, Path], ext: str) -> None:
    obj = load_mesh_object(box_files[ext], size=0.15, sdf_resolution=48, n_points=500)
    assert obj.name == "box" and not obj.is_analytic
    np.testing.assert_allclose(obj.extent, [0.15, 0.075, 0.0375], atol=1e-12)
    np.testing.assert_allclose(
        obj.bounds, [[-0.075, -0.0375, 0.0], [0.075, 0.0375, 0.0375]], atol=1e-12
    )
    assert obj.mesh.is_watertight and obj.volume == pytest.approx(0.15 * 0.075 * 0.0375)
    # Inside a box the signed distance is piecewise linear, so the grid is exact away from the
    # medial axis: at the centre of the top half it is minus the distance to the top face.
    h = obj.info["sdf_grid_spacing"]
    assert obj.signed_distance([0.03, 0.0, 0.028]) == pytest.approx(0.028 - 0.0375, abs=0.05 * h)
    assert obj.signed_distance([0.075 + 0.01, 0.0, 0.02]) == pytest.approx(0.01, abs=0.05 * h)
    # On the faces the grid is exact; within a cell of an edge the kink of the distance costs up
    # to ~0.4 cell (the documented accuracy of a grid SDF at sharp edges).
    d = np.abs(obj.signed_distance(obj.reference_points))
    assert np.median(d) < 1e-9 and d.max() < 0.4 * h  # float32 grid: ~1e-11 m rounding
    # Ray casting against the triangles is exact.
    hit = obj.ray_intersect([-0.3, 0.01, 0.02], [1.0, 0.0, 0.0])
    assert hit.hit and hit.distance == pytest.approx(0.225, abs=1e-12)
    np.testing.assert_allclose(hit.normal, [-1.0, 0.0, 0.0], atol=1e-12)
    assert not obj.ray_intersect([-0.3, 0.01, 0.02], [-1.0, 0.0, 0.0]).hit
    assert not obj.ray_intersect([-0.3, 0.01, 0.02], [1.0, 0.0, 0.0], max_dist=0.2).hit
    inside = obj.ray_intersect([0.0, 0.0, 0.02], [1.0, 0.0, 0.0])
    assert inside.hit and inside.distance == 0.0
    # The normal line through an inside point meets the nearest face (here the bottom, z = 0).
    line = obj.line_intersect([0.0, 0.0, 0.01], [0.0, 0.0, 1.0])
    assert line.hit and line.distance == pytest.approx(0.01, abs=1e-12)
    np.testing.assert_allclose(line.point, [0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(line.normal, [0.0, 0.0, -1.0], atol=1e-12)


def test_up_axis_turns_y_up_files(box_files: dict[str, Path]) -> None:
    obj = load_mesh_object(
        box_files["stl"], size=0.15, up_axis="y", sdf_resolution=32, n_points=100
    )
    np.testing.assert_allclose(obj.extent, [0.15, 0.0375, 0.075], atol=1e-12)
    with pytest.raises(ValueError, match="up_axis"):
        load_mesh_object(box_files["stl"], up_axis="w")


def test_a_mesh_that_looks_y_up_warns_unless_the_up_axis_is_given(tmp_path: Path) -> None:
    """The rule: y is the largest extent (within 5%) and z the smallest, 30-85% of y."""
    import warnings

    from tactile_envs.objects.mesh_io import UpAxisWarning, looks_y_up

    assert looks_y_up([0.156, 0.154, 0.121])  # the Stanford bunny's file extents (y-up)
    assert not looks_y_up([2.0, 1.0, 0.5])  # a flat slab lying on the table
    assert not looks_y_up([1.0, 1.0, 0.1])  # a thin square plate lying on the table
    assert not looks_y_up([6.4, 3.15, 4.0])  # the Utah teapot (y-up, but flatter than deep)
    upright = trimesh.creation.box(extents=(1.0, 1.5, 0.8))  # 1.5 tall along y
    path = tmp_path / "upright.stl"
    upright.export(path)
    kw = dict(size=0.15, sdf_resolution=24, n_points=50)
    with pytest.warns(UpAxisWarning, match=r"looks y-up .*up_axis='y'") as record:
        obj = load_mesh_object(path, **kw)
    assert len(record) == 1 and str(path) in str(record[0].message)
    assert obj.info["up_axis"] == "z"
    np.testing.assert_allclose(obj.extent, [0.1, 0.15, 0.08], atol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UpAxisWarning)
        np.testing.assert_allclose(
            load_mesh_object(path, up_axis="y", **kw).extent, [0.1, 0.08, 0.15], atol=1e-12
        )
        load_mesh_object(path, up_axis="z", **kw)  # said explicitly: no warning


def _peanut(rings: int) -> trimesh.Trimesh:
    """Two overlapping unit spheres 1 apart along y (z-up, lying along y): 2 x 3 x 2."""
    h = np.linspace(-1.5, 1.5, rings)
    r = np.sqrt(np.clip(np.maximum(1 - (h - 0.5) ** 2, 1 - (h + 0.5) ** 2), 0.0, None))
    mesh = trimesh.creation.revolve(np.column_stack([r, h]), sections=48)  # about z
    return mesh.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))


@pytest.mark.parametrize("suffix", ["obj", "stl"])
def test_a_shape_merely_long_along_y_loads_z_up_without_a_warning(
    tmp_path: Path, suffix: str
) -> None:
    """Its extents match the y-up rule, but it has no base at min y to stand on (round ends);
    the upright box of the test above has one, and the Stanford bunny's y-up file too."""
    import warnings

    from tactile_envs.objects.benchmark import benchmark_mesh
    from tactile_envs.objects.mesh_io import MIN_BASE_SHARE, UpAxisWarning, base_share, looks_y_up

    for rings in (21, 61, 121):  # coarse to fine tessellations of the round ends
        peanut = _peanut(rings)
        assert peanut.is_watertight
        np.testing.assert_allclose(np.ptp(peanut.vertices, axis=0), [2.0, 3.0, 2.0], atol=0.01)
        assert looks_y_up(np.ptp(peanut.vertices, axis=0))  # by its extents alone
        assert base_share(peanut.vertices) < MIN_BASE_SHARE / 5
        path = tmp_path / f"peanut{rings}.{suffix}"
        peanut.export(path)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            obj = load_mesh_object(path, size=0.15, sdf_resolution=24, n_points=50)
        assert not [w for w in caught if issubclass(w.category, UpAxisWarning)]
        assert obj.info["up_axis"] == "z"
        np.testing.assert_allclose(obj.extent, [0.1, 0.15, 0.1], atol=2e-3)  # still along y
    upright = trimesh.creation.box(extents=(1.0, 1.5, 0.8))
    assert base_share(upright.vertices) == pytest.approx(1.0)
    assert base_share(upright.vertices, axis=2) == pytest.approx(1.0)
    bunny = benchmark_mesh("bunny")
    if bunny is not None:  # the real y-up mesh, where the benchmark meshes are installed
        with pytest.warns(UpAxisWarning, match="looks y-up"):
            load_mesh_object(bunny, size=0.15, sdf_resolution=24, n_points=50)


def test_bad_files_get_clear_errors(tmp_path: Path) -> None:
    missing = tmp_path / "nope.obj"
    with pytest.raises(MeshFileNotFoundError, match="nope.obj") as err:
        load_mesh_object(missing)
    assert isinstance(err.value, FileNotFoundError) and isinstance(err.value, ValueError)
    empty = tmp_path / "empty.stl"
    empty.write_bytes(b"")
    with pytest.raises(MeshLoadError, match=r"empty\.stl: file is empty"):
        load_mesh_object(empty)
    garbage = tmp_path / "garbage.stl"
    garbage.write_bytes(bytes(range(256)) * 3)
    with pytest.raises(MeshLoadError, match="garbage.stl") as err:
        load_mesh_object(garbage)
    assert err.value.path == str(garbage)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(MeshLoadError, match="unsupported file type '.txt'"):
        load_mesh_object(text)
    words = tmp_path / "words.obj"
    words.write_text("this is not\nan obj file\n")
    with pytest.raises(MeshLoadError, match="words.obj"):
        load_mesh_object(words)
    with pytest.raises(MeshLoadError, match="not a regular file"):
        load_mesh_object(tmp_path)
    with pytest.raises(ValueError, match="size"):
        load_mesh_object(missing, size=0.0)


def test_open_mesh_is_refused_then_repaired(tmp_path: Path) -> None:
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    box.update_faces(np.arange(len(box.faces)) != 0)  # drop one triangle
    path = tmp_path / "open.ply"
    box.export(path)
    with pytest.raises(MeshLoadError, match=r"open\.ply: mesh is not watertight \(3 open edges"):
        load_mesh_object(path)
    fixed = load_mesh_object(path, repair=True, sdf_resolution=32, n_points=200)
    assert fixed.mesh.is_watertight and "fill_holes" in fixed.info["repair"]
    assert fixed.volume == pytest.approx(0.15**3, rel=1e-9)
    assert fixed.contains([0.0, 0.0, 0.075]) and not fixed.contains([0.0, 0.0, 0.2])


def test_volumetric_fallback_closes_what_hole_filling_cannot(tmp_path: Path) -> None:
    # A cylinder missing its whole top cap: fill_holes cannot close a 32-gon with no interior
    # vertex consistently, so the volumetric remesh is used; the parity vote still finds the
    # inside (lines along x and y cross the wall twice and outvote the z line through the hole).
    cyl = trimesh.creation.cylinder(radius=0.5, height=1.0, sections=32)
    top = cyl.triangles_center[:, 2] > 0.49
    cyl.update_faces(~top)
    cyl.remove_unreferenced_vertices()
    path = tmp_path / "cup.obj"
    cyl.export(path)
    obj = load_mesh_object(path, size=0.1, repair=True, sdf_resolution=48, n_points=300)
    assert obj.mesh.is_watertight
    assert obj.info["repair"].startswith("repaired")
    assert obj.contains([0.0, 0.0, 0.05]) and not obj.contains([0.0, 0.0, 0.12])
    assert obj.extent.max() == pytest.approx(0.1, rel=1e-9)


def test_make_object_with_path_caches_and_pickles(box_files: dict[str, Path]) -> None:
    a = make_object(box_files["ply"], size=0.1, sdf_resolution=32, n_points=100)
    b = make_object(str(box_files["ply"]), size=0.1, sdf_resolution=32, n_points=100)
    assert a is not b and a.field is b.field  # one build, two independent objects
    assert a.extent.max() == pytest.approx(0.1)
    back = pickle.loads(pickle.dumps(a))
    pts = np.random.default_rng(0).uniform(-0.06, 0.06, size=(50, 3))
    np.testing.assert_array_equal(back.signed_distance(pts), a.signed_distance(pts))


# ----------------------------------------------------------------------------------------------
# The real benchmark meshes (TACTILE_ENVS_MESHES; skipped when absent)
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bunny(shared_meshes: Path) -> ShapeObject:
    return load_mesh_object(shared_meshes / "bunny.obj", size=0.15, up_axis="y")


def test_bunny_is_watertight_and_signed_distance_agrees(bunny: ShapeObject) -> None:
    assert bunny.mesh.is_watertight and bunny.info["repair"] == "watertight as loaded"
    assert bunny.extent.max() == pytest.approx(0.15)
    assert bunny.bounds[0, 2] == pytest.approx(0.0, abs=1e-12)
    rng = np.random.default_rng(11)
    lo, hi = bunny.region(0.1)
    pts = rng.uniform(lo, hi, size=(3000, 3))
    agree = bunny.contains(pts) == parity_inside(bunny.vertices, bunny.faces, pts)
    assert agree.mean() >= 0.99
    h = bunny.info["sdf_grid_spacing"]
    d = np.abs(bunny.signed_distance(bunny.reference_points))
    assert np.median(d) < 0.02 * h and d.max() < 0.5 * h
    # Grid evaluation on a 41^3 region grid works and has both signs.
    axes = [np.linspace(lo[i], hi[i], 41) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    values = bunny.signed_distance(grid)
    assert values.shape == (41, 41, 41) and values.min() < 0 < values.max()


def test_bunny_rays_hit_the_triangles(bunny: ShapeObject) -> None:
    ext = bunny.extreme_points()
    # Standing up (y-up file turned z-up), the top extreme point is on an ear.
    assert ext[5, 2] == pytest.approx(bunny.extent[2], abs=1e-3)
    assert ext[5, 2] > 0.8 * bunny.extent.max()
    center = bunny.center_mass
    for p in ext:
        origin = center + 2.0 * (p - center)
        res = bunny.ray_intersect(origin, p - origin)
        assert res.hit and np.linalg.norm(res.point - origin) <= np.linalg.norm(p - origin) + 1e-9
        assert res.normal @ (p - origin) < 0


@pytest.mark.parametrize("name", ["spot", "armadillo"])
def test_other_closed_meshes_load(shared_meshes: Path, name: str) -> None:
    obj = load_mesh_object(
        shared_meshes / f"{name}.obj", size=0.12, up_axis="y", sdf_resolution=40, n_points=200
    )
    assert obj.mesh.is_watertight
    if HAVE_DECIMATION:
        assert len(obj.faces) <= 20000
    assert obj.extent.max() == pytest.approx(0.12)


def test_open_teapot_needs_repair(shared_meshes: Path) -> None:
    path = shared_meshes / "teapot.obj"
    with pytest.raises(MeshLoadError, match="teapot.obj: mesh is not watertight"):
        load_mesh_object(path)
    pot = load_mesh_object(
        path, size=0.15, repair=True, up_axis="y", sdf_resolution=48, n_points=200
    )
    assert pot.mesh.is_watertight and "volumetric" in pot.info["repair"]
    np.testing.assert_allclose(
        pot.extent / pot.extent.max(), [1.0, 4.0 / 6.434, 3.15 / 6.434], atol=0.02
    )
    body = np.array([0.0, 0.0, 0.5 * pot.extent[2]])
    assert pot.contains(body) and not pot.contains(body + [0, 0, pot.extent[2]])


# ---------------------------------------------------------------- slivers, scale, flat meshes
def _marching_cubes_sphere(offset: float, scale: float = 0.004) -> trimesh.Trimesh:
    """A sphere SDF meshed by marching cubes, radius 10 cells, in file units of ``scale``.

    ``offset`` puts the level set just off grid vertices (the SDF is exactly 0 at many of them),
    so marching cubes emits slivers: triangles with two vertices ~``offset`` apart.
    """
    from skimage import measure

    ax = np.arange(41.0) - 20.0
    grid = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1)
    sdf = np.linalg.norm(grid, axis=-1) - 10.0 + offset
    verts, faces, _, _ = measure.marching_cubes(sdf, 0.0)
    return trimesh.Trimesh(verts * scale, faces, process=False)


def _thin_faces(mesh: trimesh.Trimesh, rel: float = 1e-9) -> int:
    """Triangles whose smallest altitude is under ``rel`` x the mesh's largest extent."""
    t = mesh.triangles
    area2 = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    longest = np.linalg.norm(np.roll(t, -1, axis=1) - t, axis=2).max(axis=1)
    return int(np.sum(area2 / np.maximum(longest, 1e-300) < rel * mesh.extents.max()))


@pytest.mark.parametrize("offset", [3e-7, 1e-6, 0.0])
def test_marching_cubes_sphere_with_slivers_loads(tmp_path: Path, offset: float) -> None:
    mesh = _marching_cubes_sphere(offset)
    # Closed, and full of slivers (triangles a millionth of the size thick; with offset 3e-7
    # trimesh calls them degenerate): dropping them would open the mesh.
    assert mesh.is_watertight and _thin_faces(mesh, 1e-6) >= 24
    assert offset != 3e-7 or not mesh.nondegenerate_faces().all()
    path = tmp_path / "mc_sphere.ply"
    mesh.export(path)
    obj = load_mesh_object(path, size=0.1, sdf_resolution=32, n_points=300, max_faces=None)
    assert obj.info["repair"] == "watertight as loaded"
    assert obj.mesh.is_watertight and _thin_faces(obj.mesh) == 0
    assert obj.volume == pytest.approx(4 / 3 * np.pi * 0.05**3, rel=0.03)


def test_a_sliver_cap_is_split_not_dropped(tmp_path: Path) -> None:
    # A closed box whose edge (a, c) got a vertex b at its midpoint on one side only, closed by a
    # zero-area "cap" triangle a -> c -> b: removing the cap would open three edges.
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    v, f = np.asarray(box.vertices), np.asarray(box.faces)
    a, c, x = (int(i) for i in f[0])
    b = len(v)
    v = np.vstack([v, 0.5 * (v[a] + v[c])])
    f = np.vstack([f[1:], [[a, b, x], [b, c, x], [a, c, b]]])
    mesh = trimesh.Trimesh(v, f, process=False)
    assert mesh.is_watertight and _thin_faces(mesh) == 1
    path = tmp_path / "capped_box.ply"
    mesh.export(path)
    obj = load_mesh_object(path, size=0.1, sdf_resolution=32, n_points=200)
    assert obj.mesh.is_watertight and _thin_faces(obj.mesh) == 0
    assert obj.volume == pytest.approx(0.1**3, rel=1e-9)


def test_a_real_hole_is_still_refused(tmp_path: Path) -> None:
    mesh = _marching_cubes_sphere(3e-7)
    areas = mesh.area_faces
    mesh.update_faces(np.arange(len(mesh.faces)) != int(np.argmax(areas)))  # a real triangle
    path = tmp_path / "holed.ply"
    mesh.export(path)
    with pytest.raises(MeshLoadError, match=r"holed\.ply: mesh is not watertight \(3 open edges"):
        load_mesh_object(path, sdf_resolution=32, n_points=200)


def test_tiny_meshes_load_like_their_full_size_version(box_files: dict[str, Path], tmp_path):
    box = trimesh.load(box_files["ply"], process=False)
    small = tmp_path / "small.ply"
    trimesh.Trimesh(np.asarray(box.vertices) * 1e-9, box.faces, process=False).export(small)
    a = load_mesh_object(box_files["ply"], size=0.1, sdf_resolution=32, n_points=100)
    b = load_mesh_object(small, size=0.1, sdf_resolution=32, n_points=100)
    np.testing.assert_allclose(np.sort(b.vertices, axis=0), np.sort(a.vertices, axis=0), atol=1e-8)
    tiny = tmp_path / "tiny.ply"
    trimesh.Trimesh(np.asarray(box.vertices) * 1e-14, box.faces, process=False).export(tiny)
    with pytest.raises(
        MeshLoadError, match=r"tiny\.ply: is 2e-14 file units across; allowed: 1e-12"
    ):
        load_mesh_object(tiny)
    far = tmp_path / "far.obj"  # written by hand: full float64 digits
    v = np.asarray(box.vertices) * 1e-9 + 5.0
    far.write_text(
        "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in v.tolist())
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in np.asarray(box.faces).tolist())
    )
    with pytest.raises(MeshLoadError, match="too small for float64 to resolve"):
        load_mesh_object(far)


def test_a_flat_plane_cannot_be_repaired_and_says_why(tmp_path: Path) -> None:
    plane = trimesh.Trimesh(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False
    )
    path = tmp_path / "plane.obj"
    plane.export(path)
    with pytest.raises(
        MeshLoadError, match=r"plane\.obj: repair failed: the mesh encloses no volume"
    ):
        load_mesh_object(path, repair=True, sdf_resolution=32)
