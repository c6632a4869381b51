"""Mug families: profiles x handles x sizes from an integer id, splits, cache, attributes."""

from __future__ import annotations

import math
import pickle
import time

import numpy as np
import pytest
from _family_mugs import first_family_mug

from tactile_envs.objects import make_object
from tactile_envs.objects import mug_families as F

COARSE = {"spacing": 0.002, "max_faces": None, "n_points": 300}


#: The thesis mugs as the generator made them before the families were added (same options;
#: then pinned by the SHA-256 digests 691e61f62d20778d and c8d2004936af2bf9 of the vertices
#: rounded to 1e-9 m, which the numbers below reproduce): vertex and face counts, and per-axis
#: sums, L1 and L2 norms and extremes of the vertices (m).
THESIS_MUGS = {
    "mug_thermos": {
        "counts": (20400, 40800),
        "sum": (-224.26276055456037, -1.165186178433911, 1107.9490385280255),
        "l1": 2091.6703504612774,
        "l2": 10.861724957264975,
        "min": (-0.053748003439977765, -0.03949499549344182, -2.6021518795527036e-18),
        "max": (0.053748003439977765, 0.03949499549344182, 0.11599994770105156),
    },
    "mug_stormtrooper": {
        "counts": (21496, 42992),
        "sum": (-289.36289817784177, 2.964203859701831, 909.6011783562603),
        "l1": 2161.6322144597043,
        "l2": 10.32869284623973,
        "min": (-0.06737741269171238, -0.04599327593683755, -2.6021518795527036e-18),
        "max": (0.06737741269171238, 0.04599327593683755, 0.09399999252374443),
    },
}
#: Allowed move of one vertex on another machine (m): the rounding the recorded digests had. The
#: vertices are marching-cubes interpolations of a field built with NumPy's vectorised sin, cos
#: and sqrt, whose last bits may differ between CPUs (float64, so ~1e-17 m for a 0.1 m mug;
#: measured identical without NumPy's AVX-512 and AVX2 loops and with OpenBLAS's Sandybridge and
#: Prescott kernels); a sum or L1 norm of n vertices may move by n times the bound, the L2 norm
#: by sqrt(n) times. A real change of a mug moves thousands of vertices by 0.1 mm or more, its
#: L1 norm by ~0.1 m or more, far beyond n * 1e-9 (2e-5 m).
VERTEX_ATOL = 1e-9


@pytest.mark.determinism
def test_thesis_mugs_are_unchanged() -> None:
    for name, want in THESIS_MUGS.items():
        mug = make_object(name, spacing=0.002, max_faces=None, n_points=200)
        v = np.asarray(mug.vertices, dtype=np.float64)
        assert (len(v), len(mug.faces)) == want["counts"], name
        n = len(v)
        np.testing.assert_allclose(
            [math.fsum(v[:, k]) for k in range(3)], want["sum"], rtol=0, atol=n * VERTEX_ATOL
        )
        assert math.fsum(np.abs(v).ravel()) == pytest.approx(want["l1"], rel=0, abs=n * VERTEX_ATOL)
        l2 = math.sqrt(math.fsum((v * v).ravel()))
        assert l2 == pytest.approx(want["l2"], rel=0, abs=math.sqrt(n) * VERTEX_ATOL)
        np.testing.assert_allclose(v.min(axis=0), want["min"], rtol=0, atol=VERTEX_ATOL)
        np.testing.assert_allclose(v.max(axis=0), want["max"], rtol=0, atol=VERTEX_ATOL)


def test_split_rule_holds_on_every_sampled_id() -> None:
    tr = F.TRAIN_SIZE_RANGE

    def in_range(p: dict) -> bool:
        return (
            tr["across"][0] <= p["length"] <= tr["across"][1]
            and tr["height"][0] <= p["height"] <= tr["height"][1]
        )

    seen = {"train": set(), "test": set()}
    out_of_range = 0
    for split, ids in (("train", range(0, 8000, 23)), ("test", range(9000, 10000, 3))):
        for i in ids:
            p = F.family_mug_parameters(i)
            assert p == F.family_mug_parameters(i)  # deterministic
            assert p["split"] == split
            combo = (p["profile"], p["handle"])
            seen[split].add(combo)
            assert 0.06 - 1e-9 <= p["length"] <= 0.12 + 1e-9
            assert 0.08 - 1e-9 <= p["height"] <= 0.17 + 1e-9
            assert 0.9 * p["length"] - 1e-3 <= p["width"] <= p["length"] + 1e-9
            if split == "train":
                assert combo not in F.HELD_OUT_COMBINATIONS and in_range(p)
            else:  # a held-out combination, or a size no training mug has
                assert combo in F.HELD_OUT_COMBINATIONS or not in_range(p)
                out_of_range += not in_range(p)
    assert seen["train"] == set(F._TRAIN_COMBINATIONS)  # every train combination is drawn
    assert F.HELD_OUT_COMBINATIONS <= seen["test"]
    assert out_of_range > 100
    profiles = {c[0] for c in seen["train"]}
    handles = {c[1] for c in seen["train"]}
    assert profiles == set(F.PROFILES) and handles == set(F.HANDLE_SHAPES)


@pytest.fixture(scope="module")
def mugs() -> dict[str, F.FamilyMugObject]:
    picks = {
        "cylinder": first_family_mug("cylinder", "ring"),
        "tapered_wide_top": first_family_mug("tapered_wide_top", "square"),
        "tapered_wide_bottom": first_family_mug("tapered_wide_bottom", "C"),
        "barrel": first_family_mug("barrel", "D"),
        "rounded_square": first_family_mug("rounded_square", "C"),
    }
    return {k: F.make_family_mug(F.family_mug_parameters(i), **COARSE) for k, i in picks.items()}


@pytest.mark.parametrize("profile", F.PROFILES)
def test_family_mug_geometry_matches_its_attributes(mugs, profile) -> None:
    mug = mugs[profile]
    length, width, height = mug.dims
    assert mug.mesh.is_watertight and mug.profile == profile
    v = mug.vertices - mug.body_center
    assert mug.extent[2] == pytest.approx(height, abs=6e-4)
    assert mug.extent[1] == pytest.approx(width, abs=1e-3)  # the widest section, no handle
    assert v[:, 0].min() == pytest.approx(-length / 2, abs=1e-3)
    assert v[:, 0].max() == pytest.approx(mug.handle_reach, abs=1e-3)
    assert mug.handle_reach > length / 2 + 0.015  # the handle stands out of the body
    np.testing.assert_array_equal(mug.handle_direction, [1.0, 0.0, 0.0])
    # the handle's centre curve is inside the solid and outside the body envelope
    mid = mug.handle_curve[len(mug.handle_curve) // 2]
    assert mug.signed_distance(mid) < -0.5 * mug.handle_radius
    far = mug.handle_curve[np.argmax(mug.handle_curve[:, 0])]
    assert not mug.body_contains(far)[0] and mug.signed_distance(far) < 0
    z_lo, z_hi = mug.handle_span
    assert 0 < z_lo < z_hi < height
    # hollow, open top, solid bottom
    c = mug.body_center
    assert mug.signed_distance(c + [0, 0, 0.6 * height]) > 0
    assert mug.signed_distance(c + [0, 0, 0.5 * mug.bottom_thickness]) < 0
    # the wall at mid height is where the profile says
    a_mid, _ = mug.outer_radii(0.5 * height)
    hit = mug.ray_intersect(c + [-0.2, 0, 0.5 * height], [1, 0, 0])
    assert hit.point[0] - c[0] == pytest.approx(-float(a_mid), abs=1e-3)
    lip = mug.lip_radii
    if profile in ("tapered_wide_bottom", "barrel"):
        assert lip[0] < length / 2 - 0.003
    else:
        assert lip[0] == pytest.approx(length / 2)


def test_rounded_square_is_square_and_barrel_bulges(mugs) -> None:
    sq = mugs["rounded_square"]
    c, h = sq.body_center, sq.dims[2]
    diag = sq.ray_intersect(c + [-0.2, -0.2, 0.5 * h], [1, 1, 0])
    r45 = float(np.hypot(*(diag.point[:2] - c[:2])))
    a, b = sq.body_radii
    ellipse_r45 = 1.0 / np.sqrt(0.5 / a**2 + 0.5 / b**2)
    assert r45 > 1.12 * ellipse_r45  # superellipse n = 4 reaches further on the diagonal
    bar = mugs["barrel"]
    z = np.array([0.1, 0.5, 0.9]) * bar.dims[2]
    r = bar.outer_radii(z)[0]
    assert r[1] > r[0] + 0.002 and r[1] > r[2] + 0.002


def test_family_mug_cache_and_bad_ids(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("TACTILE_ENVS_CACHE", str(tmp_path))
    i = first_family_mug("cylinder", "C")
    built = F.family_mug(i)
    assert built.info["source"] == "built" and built.mesh.is_watertight
    assert (F.mug_suite_cache_dir() / f"mug_{i:05d}.npz").is_file()
    t0 = time.perf_counter()
    again = F.family_mug(i)
    assert time.perf_counter() - t0 < 0.5
    assert again.info["source"] == "cache" and again.info["digest"] == built.info["digest"]
    np.testing.assert_array_equal(again.vertices, built.vertices)
    np.testing.assert_allclose(again.handle_curve, built.handle_curve)
    assert again.dims == built.dims and again.handle_span == built.handle_span
    assert again.signed_distance(again.reference_points).max() < 1e-6
    back = pickle.loads(pickle.dumps(again))
    assert isinstance(back, F.FamilyMugObject) and back.profile == again.profile
    np.testing.assert_array_equal(back.handle_curve, again.handle_curve)
    with pytest.raises(ValueError):
        back.handle_curve[0, 0] = 1.0
    with pytest.raises(ValueError, match="0-9999"):
        F.family_mug(10000)
    with pytest.raises(TypeError, match="integer"):
        F.family_mug("3")
    assert F.parse_mug_suite_spec("suite:train") == ("train", None)
    assert F.parse_mug_suite_spec("suite:9004") == ("all", 9004)
    with pytest.raises(ValueError, match="not in split 'test'"):
        F.parse_mug_suite_spec("suite:test:5")
    with pytest.raises(ValueError, match="unknown mug suite split"):
        F.parse_mug_suite_spec("suite:holdout")
