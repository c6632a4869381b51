"""Shape metrics: Hausdorff (Eq. 3.35/3.36), Chamfer, featured Hausdorff, IoU, F-score."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import directed_hausdorff as scipy_directed_hausdorff

from tactile_envs import gpis as gp


def test_hausdorff_matches_scipy():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(300, 3)), rng.normal(size=(200, 3)) + 0.3
    expected = max(scipy_directed_hausdorff(a, b)[0], scipy_directed_hausdorff(b, a)[0])
    assert gp.hausdorff(a, b) == pytest.approx(expected, rel=1e-12)
    expected = scipy_directed_hausdorff(a, b)[0]
    assert gp.directed_hausdorff(a, b) == pytest.approx(expected, rel=1e-12)


def test_chamfer_matches_direct_formula():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(120, 3)), rng.normal(size=(80, 3))
    d = np.linalg.norm(a[:, None] - b[None], axis=2)
    assert gp.chamfer(a, b) == pytest.approx(0.5 * (d.min(1).mean() + d.min(0).mean()), rel=1e-12)
    assert gp.chamfer(a, a) == 0.0


def test_empty_estimate_gives_documented_values():
    a = np.random.default_rng(2).normal(size=(50, 3))
    empty = np.zeros((0, 3))
    assert gp.hausdorff(a, empty) == np.inf
    assert gp.directed_hausdorff(empty, a) == 0.0
    assert gp.chamfer(a, empty) == np.inf
    assert gp.fscore(a, empty, 0.1) == (0.0, 0.0, 0.0)
    m = gp.shape_metrics(a, empty)
    assert m["hausdorff"] == np.inf and m["hausdorff_norm"] == np.inf and m["fscore"] == 0.0


def test_surface_error_counts_a_lost_surface_as_one_diagonal():
    a = np.random.default_rng(2).normal(size=(50, 3))
    lost = gp.shape_metrics(a, np.zeros((0, 3)))
    diag = gp.bounding_box_diagonal(a)
    assert gp.surface_error(lost, "chamfer_norm") == 1.0
    assert gp.surface_error(lost, "hausdorff") == pytest.approx(diag)
    near = gp.shape_metrics(a, a + 0.01)
    assert gp.surface_error(near, "chamfer_norm") == near["chamfer_norm"] < 1.0


def test_featured_hausdorff_uses_top_share_of_surface_variation():
    rng = np.random.default_rng(3)
    ref = rng.normal(size=(400, 3))
    est = ref[:300] + 0.01
    gamma = gp.surface_variation(ref, 16)
    mask = gp.featured_mask(ref, share=0.2, gamma=gamma)
    assert mask.sum() == 80
    assert gamma[mask].min() >= gamma[~mask].max()
    expected = gp.directed_hausdorff(ref[mask], est)
    assert gp.featured_hausdorff(ref, est, gamma=gamma) == pytest.approx(expected)
    sym = gp.featured_hausdorff(ref, est, gamma=gamma, symmetric=True)
    assert sym >= expected


def test_voxel_iou_and_fscore():
    grid = gp.RegularGrid([-1] * 3, [1] * 3, 21)
    inside = lambda p: np.linalg.norm(p, axis=1) < 0.5  # noqa: E731
    mean = (np.linalg.norm(grid.points, axis=1) - 0.5).reshape(grid.shape)
    assert gp.voxel_iou(inside, mean, grid) == pytest.approx(1.0)
    shifted = (np.linalg.norm(grid.points - [0.1, 0, 0], axis=1) - 0.5).reshape(grid.shape)
    occ_a, occ_b = mean < 0, shifted < 0
    expected = (occ_a & occ_b).sum() / (occ_a | occ_b).sum()
    assert gp.voxel_iou(occ_a, occ_b) == pytest.approx(expected)
    assert 0.5 < expected < 1.0
    with pytest.raises(ValueError, match="shapes"):
        gp.voxel_iou(occ_a, np.zeros((2, 2, 2), bool))
    ref = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]])
    est = np.array([[0.05, 0, 0], [1.05, 0, 0], [5, 0, 0]])
    f, p, r = gp.fscore(ref, est, 0.1)
    assert (p, r) == pytest.approx((2 / 3, 0.5))
    assert f == pytest.approx(2 * p * r / (p + r))


def test_shape_metrics_normalises_by_bbox_diagonal():
    rng = np.random.default_rng(4)
    ref = rng.uniform(0, 1, (200, 3)) * [2.0, 1.0, 1.0]
    est = ref + 0.01
    m = gp.shape_metrics(ref, est)
    diag = np.linalg.norm(ref.max(0) - ref.min(0))
    assert m["bbox_diagonal"] == pytest.approx(diag)
    for key in ("hausdorff", "chamfer", "featured_hausdorff"):
        assert m[f"{key}_norm"] == pytest.approx(m[key] / diag)
    assert m["hausdorff"] == pytest.approx(gp.hausdorff(ref, est))
    assert m["fscore_threshold"] == pytest.approx(0.02 * diag)
    assert m["fscore"] == 1.0


def test_shape_metrics_equal_the_separate_functions_exactly():
    """shape_metrics (a ReferenceSurface built once) gives the very numbers of the functions."""
    from tactile_envs.gpis import ReferenceSurface

    rng = np.random.default_rng(5)
    ref = rng.normal(size=(300, 3))
    est = ref[:200] + rng.normal(scale=0.02, size=(200, 3))
    gamma = gp.surface_variation(ref, 16)
    m = gp.shape_metrics(ref, est)
    assert m["hausdorff"] == gp.hausdorff(ref, est)
    assert m["chamfer"] == gp.chamfer(ref, est)
    assert m["featured_hausdorff"] == gp.featured_hausdorff(ref, est, gamma=gamma)
    assert (m["fscore"], m["precision"], m["recall"]) == gp.fscore(ref, est, m["fscore_threshold"])
    again = ReferenceSurface(ref)
    assert again.metrics(est) == m and again.metrics(est) == m  # reusable, no state kept
    with pytest.raises(ValueError, match="N > 16"):
        ReferenceSurface(ref[:10])


def test_reference_subsample_is_seeded_and_scores_on_its_points():
    rng = np.random.default_rng(0)
    ref_pts = rng.normal(size=(600, 3))
    ref_pts /= np.linalg.norm(ref_pts, axis=1)[:, None]
    est = 1.05 * ref_pts[:300] + 0.01 * rng.normal(size=(300, 3))
    full = gp.ReferenceSurface(ref_pts)
    sub = full.subsample(200, seed=3)
    again = full.subsample(200, seed=3)
    np.testing.assert_array_equal(sub.points, again.points)
    assert not np.array_equal(sub.points, full.subsample(200, seed=4).points)
    assert full.subsample(600) is full
    m, f = sub.metrics(est), full.metrics(est)
    # direct formula: reference -> estimate over the sample, estimate -> reference over all
    d_ref = np.min(np.linalg.norm(sub.points[:, None] - est[None], axis=2), axis=1)
    d_est = np.min(np.linalg.norm(est[:, None] - ref_pts[None], axis=2), axis=1)
    assert m["chamfer"] == pytest.approx(0.5 * (d_ref.mean() + d_est.mean()), rel=1e-12)
    assert m["bbox_diagonal"] == f["bbox_diagonal"] and m["precision"] == f["precision"]
    assert m["hausdorff"] <= f["hausdorff"]
    assert m["chamfer_norm"] == pytest.approx(f["chamfer_norm"], rel=0.1)
    assert sub.featured.sum() == 40  # the top 20% of the sample
    with pytest.raises(ValueError, match="n_points"):
        full.subsample(0)
