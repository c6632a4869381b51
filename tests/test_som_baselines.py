"""Baselines with the codebook's select interface: flat k-means, nearest neighbour, random."""

from __future__ import annotations

import numpy as np
import pytest

from policies import som
from policies.som.initialization import gaussian_kernel_init_indices


@pytest.fixture(scope="module")
def dataset(grasp_dataset):
    return grasp_dataset(1, 8)


def test_nearest_neighbour_picks_same_mug(dataset):
    nn = som.NearestNeighbourGrasp().fit(dataset)
    for mug, dims in som.TRAINING_MUG_DIMENSIONS.items():
        best = nn.select("transportation", dims, n_candidates=1)[0]
        assert dataset.object_names[best.leaf_index] == mug
        assert np.argmax(best.record[som.FIELD_SLICES["task"]]) == 0
    # with an approach: among that mug's grasps, the one closest in direction comes first
    best = nn.select(
        "delivery", som.TRAINING_MUG_DIMENSIONS["pluto"], approach=[0, 1, 0], n_candidates=1
    )[0]
    assert best.record[som.FIELD_SLICES["approach"]] @ np.array([0, 1, 0]) > 0.99


def test_kmeans_codebook_gaussian_init_is_like_for_like(dataset):
    km = som.KMeansCodebook(24, init="gaussian_kernel").fit(dataset)
    F = km.features(dataset)
    init = F[gaussian_kernel_init_indices(F, 24, 1.0)]
    km2 = som.KMeansCodebook(24, init=init).fit(dataset)
    np.testing.assert_allclose(km.cluster_centers_, km2.cluster_centers_)
    assert km.leaf_records_.shape == (24, 25)
    c = km.select(
        "delivery", som.NOVEL_MUG_DIMENSIONS["piglet"], approach=[1, 0, 0], n_candidates=3
    )
    assert len(c) == 3 and c[0].distance <= c[1].distance <= c[2].distance
    assert all(np.argmax(x.record[som.FIELD_SLICES["task"]]) == 1 for x in c)
    # k-means++ is seeded
    a = som.KMeansCodebook(10, random_state=3).fit(dataset).cluster_centers_
    b = som.KMeansCodebook(10, random_state=3).fit(dataset).cluster_centers_
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="shape"):
        som.KMeansCodebook(4, init=np.zeros((3, 3))).fit(dataset)


def test_multistep_dims_error_comparable_to_flat_kmeans(dataset):
    # same number of representative grasps: the multi-step codebook keeps the task and direction
    # of every pick and matches the novel mugs' dims as well as a flat k-means codebook (measured
    # on this set: 6.96 mm vs 6.81 mm mean max-dim error)
    ms = som.MultiStepSOM().fit(dataset)
    km = som.KMeansCodebook(ms.n_leaves_, init="gaussian_kernel").fit(dataset)
    err_ms, err_km = [], []
    for dims in som.NOVEL_MUG_DIMENSIONS.values():
        for task in (0, 1):
            for approach in ([1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]):
                m = ms.select(task, dims, approach=approach, n_candidates=1)[0]
                k = km.select(task, dims, approach=approach, n_candidates=1)[0]
                err_ms.append(np.abs(m.fields()["object_dims"] - dims).max())
                err_km.append(np.abs(k.fields()["object_dims"] - dims).max())
                assert m.fields()["approach"] @ np.asarray(approach) > 0.95
    assert abs(np.mean(err_ms) - np.mean(err_km)) < 1.5e-3
    assert np.mean(err_ms) < 0.012


def test_random_grasp_is_seeded_and_task_respecting(dataset):
    ms = som.MultiStepSOM().fit(dataset)
    r1 = som.RandomCodebookGrasp(random_state=5).fit(ms.codebook_)
    r2 = som.RandomCodebookGrasp(random_state=5).fit(ms.codebook_)
    seq1 = [
        r1.select("delivery", som.NOVEL_MUG_DIMENSIONS["sushi"], n_candidates=2)[0].leaf_index
        for _ in range(5)
    ]
    seq2 = [
        r2.select("delivery", som.NOVEL_MUG_DIMENSIONS["sushi"], n_candidates=2)[0].leaf_index
        for _ in range(5)
    ]
    assert seq1 == seq2 and len(set(seq1)) > 1
    picks = r1.select("transportation", som.NOVEL_MUG_DIMENSIONS["sushi"], n_candidates=10)
    assert len({p.leaf_index for p in picks}) == 10
    assert all(np.argmax(p.record[som.FIELD_SLICES["task"]]) == 0 for p in picks)
    # the random baseline is worse on dims than nearest neighbour, measured
    nn = som.NearestNeighbourGrasp().fit(dataset)
    rnd = som.RandomCodebookGrasp(random_state=0).fit(dataset)
    d = np.asarray(som.NOVEL_MUG_DIMENSIONS["piglet"])
    e_nn = np.abs(nn.select(1, d, n_candidates=1)[0].fields()["object_dims"] - d).max()
    e_rnd = np.mean(
        [
            np.abs(rnd.select(1, d, n_candidates=1)[0].fields()["object_dims"] - d).max()
            for _ in range(30)
        ]
    )
    assert e_nn < 0.5 * e_rnd
