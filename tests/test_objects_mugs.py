"""The mug generator and the eleven mugs of Tables 4.5 and 4.7."""

from __future__ import annotations

import importlib.util
import pickle

import numpy as np
import pytest

from tactile_envs.objects import (
    MUG_DIMENSIONS_CM,
    NOVEL_MUGS,
    TRAINING_MUGS,
    MugObject,
    make_mug,
    make_object,
    mug_name,
)

HAVE_DECIMATION = importlib.util.find_spec("fast_simplification") is not None


TABLE_4_5 = {
    "Thermos": (8.0, 7.9, 11.6),
    "Blue": (8.6, 8.7, 10.1),
    "Black": (8.2, 8.2, 9.6),
    "Maxwell": (9.0, 8.9, 9.4),
    "Stitch": (9.8, 9.0, 11.9),
    "Doraemon": (8.9, 8.9, 15.3),
    "Donald duck": (9.1, 9.1, 12.2),
    "Pluto": (11.4, 11.3, 9.4),
}
TABLE_4_7 = {"Sushi": (8.0, 8.0, 8.9), "Piglet": (9.1, 9.1, 15.1), "Stormtrooper": (10.1, 9.2, 9.4)}


def test_names_lists_and_table_dimensions() -> None:
    assert TRAINING_MUGS == (
        "mug_thermos",
        "mug_blue",
        "mug_black",
        "mug_maxwell",
        "mug_stitch",
        "mug_doraemon",
        "mug_donald_duck",
        "mug_pluto",
    )
    assert NOVEL_MUGS == ("mug_sushi", "mug_piglet", "mug_stormtrooper")
    for label, dims in {**TABLE_4_5, **TABLE_4_7}.items():
        assert MUG_DIMENSIONS_CM[mug_name(label)] == dims
    assert mug_name("Donald duck") == mug_name("donald-duck") == "mug_donald_duck"


@pytest.fixture(scope="module")
def coarse_mugs() -> dict[str, MugObject]:
    """All eleven mugs on a 2 mm marching-cubes grid (dims are exact at any resolution)."""
    opts = {"spacing": 0.002, "max_faces": None, "n_points": 300}
    return {name: make_object(name, **opts) for name in TRAINING_MUGS + NOVEL_MUGS}  # type: ignore[misc]


@pytest.mark.parametrize("name", TRAINING_MUGS + NOVEL_MUGS)
def test_mug_has_table_dims_and_handle_on_recorded_side(
    coarse_mugs: dict[str, MugObject], name: str
) -> None:
    mug = coarse_mugs[name]
    length, width, height = (d / 100 for d in MUG_DIMENSIONS_CM[name])
    assert isinstance(mug, MugObject) and mug.mesh.is_watertight
    np.testing.assert_allclose(mug.dims, (length, width, height), atol=1e-12)
    assert mug.dims_cm == MUG_DIMENSIONS_CM[name]
    v = mug.vertices - mug.body_center
    # Height and width of the main body from the mesh itself, within 0.5 mm.
    assert mug.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
    assert mug.extent[2] == pytest.approx(height, abs=5e-4)
    assert mug.extent[1] == pytest.approx(width, abs=5e-4)
    assert v[:, 0].min() == pytest.approx(-length / 2, abs=5e-4)
    assert mug.lip_height == pytest.approx(height)
    # The handle: on the recorded (+x) side, outside the body, 2-4 cm beyond the wall.
    np.testing.assert_array_equal(mug.handle_direction, [1.0, 0.0, 0.0])
    beyond = v[:, 0] - length / 2
    assert 0.02 < beyond.max() < 0.045
    assert mug.handle_reach == pytest.approx(v[:, 0].max(), abs=1e-3)
    far = v[beyond > 0.003]
    assert np.abs(far[:, 1]).max() < 0.0065  # only the handle sticks out, and it is narrow
    z_lo, z_hi = mug.handle_span
    assert 0.0 < z_lo < z_hi < height
    assert far[:, 2].min() >= z_lo - 2e-3 and far[:, 2].max() <= z_hi + 2e-3
    # The handle loop is solid and lies outside the main body envelope.
    tip = mug.body_center + [
        mug.handle_reach - 0.0055,
        0.0,
        mug.handle_center[2] - mug.body_center[2],
    ]
    assert mug.signed_distance(tip) < 0 and not mug.body_contains(tip)[0]


@pytest.mark.parametrize("name", ["mug_thermos", "mug_stitch"])
def test_default_mug_mesh_and_ground_truth(name: str) -> None:
    mug = make_object(name)
    assert mug.mesh.is_watertight and mug.mesh.is_winding_consistent and mug.volume > 0
    if HAVE_DECIMATION:
        assert len(mug.faces) <= 20000
    assert np.abs(mug.signed_distance(mug.reference_points)).max() < 1e-9
    # The mesh stays the true size after decimation.
    length, width, height = mug.dims
    assert mug.extent[1] == pytest.approx(width, abs=3e-4)
    assert mug.extent[2] == pytest.approx(height, abs=3e-4)


def test_mug_is_hollow_with_a_bottom_and_open_top() -> None:
    mug = make_object("mug_stitch")
    c = mug.body_center
    a, b = mug.body_radii
    t, tb, h = mug.wall_thickness, mug.bottom_thickness, mug.lip_height
    assert mug.inner_radii == pytest.approx((a - t, b - t))
    assert mug.signed_distance(c + [0, 0, h / 2]) > 0  # the cavity is empty
    assert mug.signed_distance(c + [0, 0, tb / 2]) < 0  # the bottom is solid
    assert mug.signed_distance(c + [0, b - t / 2, h / 2]) < 0  # inside the wall (y side)
    assert mug.signed_distance(c + [-(a - t / 2), 0, h / 2]) < 0  # inside the wall (-x side)
    assert mug.signed_distance(c + [-(a + 1e-3), 0, h / 2]) > 0  # just outside: elliptic L x W
    assert mug.signed_distance(c + [0, b + 1e-3, h / 2]) > 0
    # Looking down the axis the ray passes the open top and lands on the inner bottom.
    hit = mug.ray_intersect(c + [0, 0, h + 0.05], [0, 0, -1])
    assert hit.hit and hit.point[2] == pytest.approx(tb, abs=1e-9)
    np.testing.assert_allclose(hit.normal, [0, 0, 1], atol=1e-6)
    # From the side (-x), the ray meets the outer wall at x = -L/2 exactly.
    side = mug.ray_intersect(c + [-0.2, 0, h / 2], [1, 0, 0])
    assert side.point[0] - c[0] == pytest.approx(-a, abs=1e-9)


def test_mug_from_dims_and_bad_input() -> None:
    mug = make_object("mug", dims=(8.0, 7.0, 10.0), spacing=0.002, max_faces=None, n_points=200)
    assert mug.dims == pytest.approx((0.08, 0.07, 0.10))
    assert mug.extent[1] == pytest.approx(0.07, abs=5e-4)
    metres = make_mug((0.08, 0.07, 0.10), units="m", spacing=0.002, max_faces=None, n_points=200)
    np.testing.assert_allclose(metres.vertices, mug.vertices)
    with pytest.raises(ValueError, match="dims"):
        make_object("mug")
    with pytest.raises(ValueError, match=r"-8"):
        make_mug((-8, 8, 10))
    with pytest.raises(ValueError, match="units"):
        make_mug((8, 8, 10), units="inch")
    with pytest.raises(ValueError, match="2-50 cm"):
        make_mug((0.08, 0.08, 0.1))  # metres given as cm
    with pytest.raises(ValueError, match="true dimensions"):
        make_object("mug_thermos", size=0.2)


def test_mug_pickles_with_attributes() -> None:
    mug = make_object("mug_sushi", spacing=0.002, max_faces=None, n_points=200)
    back = pickle.loads(pickle.dumps(mug))
    assert isinstance(back, MugObject)
    assert back.dims == mug.dims and back.handle_span == mug.handle_span
    np.testing.assert_array_equal(back.body_center, mug.body_center)
    with pytest.raises(ValueError):
        back.handle_direction[0] = -1.0
