"""Initialisations (Eq. 4.6-4.8 / Table 4.1, Eq. 4.14, Kaufman Table 2.2) and Fig. 4.5 capture."""

from __future__ import annotations

import numpy as np
import pytest

from policies.som import (
    euclidean_init_indices,
    gaussian_kernel_init_indices,
    initial_neurons,
    kaufman_init_indices,
)
from policies.som.synthetic import outlier_dataset_1, outlier_dataset_3


def _direct_kernel_init(X, k, sigma):
    """Table 4.1 and Eq. 4.8 evaluated term by term."""
    n = len(X)

    def kern(a, b):
        return np.exp(-np.sum((a - b) ** 2) / (2 * sigma**2))

    first = max(range(n), key=lambda i: sum(kern(X[i], X[l]) for l in range(n) if l != i))
    chosen = [first]
    while len(chosen) < k:
        best, best_xi = None, np.inf
        for i in range(n):
            if i in chosen:
                continue
            num = np.mean([kern(X[i], X[j]) for j in chosen])
            others = [l for l in range(n) if l not in chosen and l != i]
            den = np.mean([kern(X[i], X[l]) for l in others])
            if num / den < best_xi:
                best, best_xi = i, num / den
        chosen.append(best)
    return chosen


def _direct_kaufman(X, k):
    n = len(X)
    d = np.linalg.norm(X[:, None] - X[None], axis=2)
    chosen = [int(np.argmin(d.sum(axis=1)))]
    while len(chosen) < k:
        D = d[:, chosen].min(axis=1)
        gains = {}
        for i in range(n):
            if i in chosen:
                continue
            gains[i] = sum(max(D[j] - d[j, i], 0.0) for j in range(n) if j not in chosen and j != i)
        chosen.append(max(gains, key=gains.get))
    return chosen


def test_kernel_init_matches_direct_formula():
    X = np.random.default_rng(0).uniform(size=(25, 2))
    for sigma in (0.2, 1.0):
        got = gaussian_kernel_init_indices(X, 5, sigma)
        assert list(got) == _direct_kernel_init(X, 5, sigma)


def test_kaufman_matches_direct_formula():
    X = np.random.default_rng(1).uniform(size=(25, 2))
    assert list(kaufman_init_indices(X, 5)) == _direct_kaufman(X, 5)


def test_first_neuron_is_most_central():
    X = np.random.default_rng(2).uniform(size=(50, 2))
    sq = np.sum((X[:, None] - X[None]) ** 2, axis=2)
    mean_sim = (np.exp(-sq / 2).sum(axis=1) - 1) / 49
    assert gaussian_kernel_init_indices(X, 1, 1.0)[0] == np.argmax(mean_sim)
    assert euclidean_init_indices(X, 1)[0] == np.argmin(np.sqrt(sq).sum(axis=1))


def test_fig_4_5_outlier_capture_kernel_vs_kaufman():
    # measured over 20 seeds: outlier clusters (of 2) holding one of K = 4 initial neurons
    captured = {"kernel": [], "euclidean": [], "kaufman": []}
    for seed in range(20):
        X, region = outlier_dataset_1(np.random.default_rng(seed))
        for name, idx in (
            ("kernel", gaussian_kernel_init_indices(X, 4, 1.0)),
            ("euclidean", euclidean_init_indices(X, 4)),
            ("kaufman", kaufman_init_indices(X, 4)),
        ):
            captured[name].append(len(set(region[idx]) - {0}))
    mean = {k: np.mean(v) for k, v in captured.items()}
    # thesis Fig. 4.5: KA ignores the outliers, EA finds one cluster, the kernel method both
    assert mean["kaufman"] <= 0.2
    assert mean["euclidean"] == 1.0
    assert mean["kernel"] >= 1.5
    assert max(captured["kernel"]) == 2


def test_fig_4_7_four_outlier_regions():
    X, region = outlier_dataset_3(np.random.default_rng(0))
    idx = gaussian_kernel_init_indices(X, 6, 0.3)
    assert set(region[idx]) == {0, 1, 2, 3, 4}


def test_random_methods_are_seeded_and_shaped():
    X = np.random.default_rng(3).standard_normal((40, 3))
    for method in ("random", "forgy", "k-means++"):
        a = initial_neurons(X, 4, method, random_state=11)
        b = initial_neurons(X, 4, method, random_state=11)
        assert a.shape == (4, 3)
        np.testing.assert_array_equal(a, b)
    # random partition: neurons are means of groups, so they lie inside the data's bounding box
    r = initial_neurons(X, 4, "random", random_state=0)
    assert np.all(r >= X.min(axis=0)) and np.all(r <= X.max(axis=0))


def test_init_errors():
    X = np.zeros((3, 2))
    with pytest.raises(ValueError, match="exceeds"):
        initial_neurons(X, 4)
    with pytest.raises(ValueError, match="init"):
        initial_neurons(X, 2, "bogus")
    with pytest.raises(ValueError, match="sigma_k"):
        gaussian_kernel_init_indices(X, 2, 0.0)
