"""Batch-learning SOM (thesis Eq. 4.1-4.4): agreement with direct formulas, recovery, API."""

from __future__ import annotations

import numpy as np
import pytest

from policies.som import BatchSOM, batch_som_update, cluster_distortions, sigma_h_schedule
from policies.som.som import lattice_positions


def _blobs(rng: np.random.Generator, centres: np.ndarray, n: int, sd: float) -> np.ndarray:
    return np.vstack([c + sd * rng.standard_normal((n, centres.shape[1])) for c in centres])


def _naive_update(X, W, sigma, positions=None):
    """Eq. 4.1, 4.2 and 4.4 written as loops over samples and neurons (MiniSom-like batch step)."""
    k = W.shape[0]
    bmu = [int(np.argmin([np.sum((x - w) ** 2) for w in W])) for x in X]
    ref = W if positions is None else positions
    new = np.empty_like(W)
    for j in range(k):
        num = np.zeros(W.shape[1])
        den = 0.0
        for i, x in enumerate(X):
            h = np.exp(-np.sum((ref[j] - ref[bmu[i]]) ** 2) / (2 * sigma**2))
            num += h * x
            den += h
        new[j] = num / den
    return new, np.asarray(bmu)


@pytest.mark.parametrize("lattice", [False, True])
def test_one_iteration_matches_direct_formula(lattice):
    rng = np.random.default_rng(3)
    X = rng.standard_normal((40, 3))
    W = rng.standard_normal((6, 3))
    pos = lattice_positions(6, (2, 3)) if lattice else None
    sigma = 0.9
    got, labels = batch_som_update(X, W, sigma, pos)
    want, want_labels = _naive_update(X, W, sigma, pos)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(labels, want_labels)


def test_sigma_schedule_eq_4_3():
    assert sigma_h_schedule(2.0, 1, 10) == 2.0
    assert sigma_h_schedule(2.0, 10, 10) == pytest.approx(2.0 * np.exp(-0.9))


def test_recovers_planted_centres():
    rng = np.random.default_rng(0)
    centres = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0], [5.0, 5.0]])
    X = _blobs(rng, centres, 50, 0.3)
    som = BatchSOM(4, sigma_h0=0.2, max_iter=30).fit(X)
    # each planted centre has a neuron within 0.15 of the sample mean of its blob
    means = X.reshape(4, 50, 2).mean(axis=1)
    d = np.linalg.norm(means[:, None, :] - som.cluster_centers_[None], axis=2)
    assert np.all(d.min(axis=1) < 0.15)
    assert sorted(np.argmin(d, axis=1)) == [0, 1, 2, 3]
    # a tiny weight-space neighbourhood makes the fixed point the cluster means (k-means)
    for j in range(4):
        np.testing.assert_allclose(
            som.cluster_centers_[j], X[som.labels_ == j].mean(axis=0), atol=1e-9
        )
    assert som.inertia_ == pytest.approx(-som.score(X))
    np.testing.assert_allclose(som.distortions_, cluster_distortions(X, som.weights_, som.labels_))
    assert som.quantization_errors_.shape == (som.n_iter_,)
    assert som.quantization_errors_[-1] <= som.quantization_errors_[0] + 1e-12


def test_lattice_chain_orders_neurons_on_a_line():
    # a 1-D lattice SOM on points along a line should order its neurons monotonically (topology)
    rng = np.random.default_rng(1)
    X = np.c_[np.linspace(0, 10, 200), 0.05 * rng.standard_normal(200)]
    init = X[rng.choice(200, 8, replace=False)]
    som = BatchSOM(8, neighbourhood="lattice", sigma_h0=2.0, max_iter=40, init=init, tol=0.0).fit(X)
    x = som.cluster_centers_[:, 0]
    steps = np.diff(x)
    assert np.all(steps > 0) or np.all(steps < 0)


def test_weight_neighbourhood_merges_close_neurons():
    # Eq. 4.2 as written: a sigma_h much wider than the blob spacing pulls every neuron to the mean
    rng = np.random.default_rng(2)
    X = _blobs(rng, np.array([[0.0, 0.0], [1.0, 0.0]]), 30, 0.05)
    wide = BatchSOM(2, sigma_h0=50.0, max_iter=5).fit(X)
    narrow = BatchSOM(2, sigma_h0=0.05, max_iter=5).fit(X)
    assert np.linalg.norm(wide.weights_[0] - wide.weights_[1]) < 0.01
    assert np.linalg.norm(narrow.weights_[0] - narrow.weights_[1]) > 0.9


def test_transform_predict_and_defaults():
    rng = np.random.default_rng(4)
    X = rng.standard_normal((30, 2))
    som = BatchSOM(3).fit(X)
    D = som.transform(X)
    assert D.shape == (30, 3)
    np.testing.assert_array_equal(som.predict(X), np.argmin(D, axis=1))
    np.testing.assert_array_equal(som.fit_predict(X), som.labels_)
    assert som.sigma_h0_ == pytest.approx(0.1 * np.sqrt(np.var(X, axis=0).sum()))
    assert som.get_params()["n_neurons"] == 3 and som.sigma_h0 is None


@pytest.mark.parametrize("init", ["random", "forgy", "k-means++"])
def test_deterministic_under_random_state(init):
    X = np.random.default_rng(5).standard_normal((60, 2))
    a = BatchSOM(5, init=init, random_state=7).fit(X)
    b = BatchSOM(5, init=init, random_state=7).fit(X)
    c = BatchSOM(5, init=init, random_state=8).fit(X)
    np.testing.assert_array_equal(a.weights_, b.weights_)
    assert not np.array_equal(a.weights_, c.weights_)


def test_bad_inputs_raise_clear_errors():
    X = np.zeros((5, 2))
    with pytest.raises(ValueError, match="2-D"):
        BatchSOM(2).fit(np.zeros(5))
    with pytest.raises(ValueError, match="NaN"):
        BatchSOM(2).fit(np.array([[0.0, np.nan], [1.0, 1.0]]))
    with pytest.raises(ValueError, match="exceeds"):
        BatchSOM(9).fit(X)
    with pytest.raises(ValueError, match="neighbourhood"):
        BatchSOM(2, neighbourhood="grid").fit(X)
    with pytest.raises(ValueError, match="init"):
        BatchSOM(2, init="bogus").fit(X)
    with pytest.raises(ValueError, match="shape"):
        BatchSOM(2, init=np.zeros((3, 2))).fit(X)
    with pytest.raises(ValueError, match="lattice_shape"):
        BatchSOM(4, neighbourhood="lattice", lattice_shape=(3, 3)).fit(np.eye(5, 2))
    with pytest.raises(TypeError, match="n_neurons"):
        BatchSOM(2.5).fit(X)
    with pytest.raises(ValueError, match="not fitted"):
        BatchSOM(2).predict(X)
    with pytest.raises(ValueError, match="features"):
        BatchSOM(2).fit(np.eye(4, 2)).predict(np.zeros((2, 3)))
