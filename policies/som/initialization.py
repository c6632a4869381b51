"""Initial neurons for the batch SOM (thesis Section 4.5.1 and Section 2.4.1).

Five methods, all returning ``n_neurons`` rows to start the batch SOM (Eq. 4.1-4.4) from:

- ``"gaussian_kernel"``: the proposed method, Eq. 4.6-4.8 and Table 4.1.
- ``"euclidean"``: the thesis's Euclidean-distance variant (EA), Eq. 4.14.
- ``"kaufman"``: the Kaufman approach (KA), Table 2.2.
- ``"random"``: random partition (Section 2.4.1: "the total input data is first randomly divided
  into k clusters. Then, the initial centroids of each cluster are computed").
- ``"forgy"``: ``n_neurons`` distinct data points drawn at random (Forgy, Section 2.4.1).
- ``"k-means++"``: :func:`sklearn.cluster.kmeans_plusplus`.

The three greedy methods (kernel, Euclidean, Kaufman) pick data points, so they return indices
into ``X`` (:func:`gaussian_kernel_init_indices` etc.); :func:`initial_neurons` is the dispatcher
the estimators use.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.cluster import kmeans_plusplus

from tactile_envs.validation import check_choice, check_data, positive_float, positive_int

INIT_METHODS: tuple[str, ...] = (
    "gaussian_kernel",
    "euclidean",
    "kaufman",
    "random",
    "forgy",
    "k-means++",
)

_TINY = np.finfo(np.float64).tiny


def _check_k(X: np.ndarray, n_neurons: object) -> int:
    k = positive_int(n_neurons, "n_neurons")
    if k > X.shape[0]:
        raise ValueError(f"n_neurons={k} exceeds the number of samples ({X.shape[0]})")
    return k


def gaussian_kernel(A: np.ndarray, B: np.ndarray, sigma_k: float) -> np.ndarray:
    """Squared-exponential similarity of Eq. 4.6: ``exp(-||a - b||^2 / (2 sigma_k^2))``."""
    return np.exp(-cdist(A, B, "sqeuclidean") / (2.0 * sigma_k * sigma_k))


def _greedy_ratio_selection(S: np.ndarray, k: int, similarity: bool) -> np.ndarray:
    """Greedy selection of Table 4.1 on a pairwise matrix ``S`` (similarity or distance).

    First pick (Table 4.1, lines 1-6): the point with the largest mean similarity to all other
    points (``argmin 1 / mean k``), i.e. the most central point; for distances, the smallest mean
    distance.

    Later picks (Eq. 4.7/4.8): ``Xi_i = mean_j S(i, chosen_j) / mean_l S(i, l)`` with ``l`` over the
    unselected points other than ``i`` (``N - J - 1`` of them). Similarities are minimised (far from
    the chosen neurons, close to the remaining data). For distances (Eq. 4.14) the same quotient is
    *maximised*: see :func:`euclidean_init_indices` for why.
    """
    n = S.shape[0]
    diag = np.diag(S).copy()
    row_total = S.sum(axis=1) - diag  # sum over all l != i
    chosen = np.zeros(n, dtype=bool)
    sum_to_chosen = np.zeros(n)
    order: list[int] = []
    for j in range(k):
        if j == 0:
            score = row_total / max(n - 1, 1)
            idx = int(np.argmax(score)) if similarity else int(np.argmin(score))
        else:
            n_other = n - j - 1  # unselected points other than i
            num = sum_to_chosen / j
            if n_other > 0:
                den = (row_total - sum_to_chosen) / n_other
            else:
                den = np.ones(n)
            # tiny offsets make 0/0 (a point isolated from everything) read as 1, not NaN
            xi = (num + _TINY) / (den + _TINY)
            xi[chosen] = np.inf if similarity else -np.inf
            idx = int(np.argmin(xi)) if similarity else int(np.argmax(xi))
        order.append(idx)
        chosen[idx] = True
        sum_to_chosen += S[:, idx]
    return np.asarray(order, dtype=np.intp)


def gaussian_kernel_init_indices(X: object, n_neurons: int, sigma_k: float = 1.0) -> np.ndarray:
    """Indices of the initial neurons chosen by the proposed method (Eq. 4.6-4.8, Table 4.1).

    Reading taken: the first neuron maximises the mean kernel similarity to the
    rest of the data (Table 4.1 line 6, ``argmin 1 / mean k``: the most central point); each later
    neuron minimises ``Xi_i`` of Eq. 4.8 = (mean similarity to the chosen neurons) / (mean
    similarity to the ``N - J - 1`` unselected data other than itself). Table 4.1 line 9 cites
    Eq. 4.14 for the later picks; that is the Euclidean variant, so we read it as a typo for
    Eq. 4.8. The denominator rewards dense regions, so a duplicate of a chosen point in a dense
    region can be picked before an isolated point once the outliers are taken.

    Cost: one ``N x N`` kernel matrix, then ``O(N)`` per pick.
    """
    X = check_data(X)
    k = _check_k(X, n_neurons)
    s = positive_float(sigma_k, "sigma_k")
    return _greedy_ratio_selection(gaussian_kernel(X, X, s), k, similarity=True)


def euclidean_init_indices(X: object, n_neurons: int) -> np.ndarray:
    """Indices chosen by the Euclidean-distance approach (EA) of Eq. 4.14.

    Eq. 4.14 replaces the kernel by the l2 distance in Eq. 4.8. Read literally with the argmin of
    Eq. 4.7, it would pick the point *nearest* the chosen neurons, which is not an initialisation
    (the second neuron would sit on the first). A distance is a dissimilarity, so the quotient is
    maximised instead: far from the chosen neurons, near the unselected data. The first neuron is
    the point of smallest mean distance (the most central one, as for the kernel method).
    """
    X = check_data(X)
    k = _check_k(X, n_neurons)
    return _greedy_ratio_selection(cdist(X, X), k, similarity=False)


def kaufman_init_indices(X: object, n_neurons: int) -> np.ndarray:
    """Indices chosen by the Kaufman approach (KA), thesis Table 2.2.

    First: the most centrally located point (smallest sum of distances). Then, for every
    unselected candidate ``x_i``, the gain ``sum_j C_ji`` with ``C_ji = max(D_j - d_ji, 0)`` over
    the unselected points ``x_j != x_i`` (``D_j``: distance of ``x_j`` to its closest chosen
    centroid; ``d_ji``: distance between ``x_j`` and ``x_i``); the largest gain is chosen.
    Table 2.2 writes ``D_j`` as the distance of ``x_i`` to its closest centroid; the index must be
    ``j`` for ``D_j`` to vary with ``j`` (Kaufman & Rousseeuw 1990), which is what we implement.
    """
    X = check_data(X)
    k = _check_k(X, n_neurons)
    d = cdist(X, X)
    first = int(np.argmin(d.sum(axis=1)))
    order = [first]
    chosen = np.zeros(X.shape[0], dtype=bool)
    chosen[first] = True
    nearest = d[:, first].copy()  # D_j
    for _ in range(1, k):
        # gain[i] = sum_j max(D_j - d_ji, 0) over unselected j
        c = np.maximum(nearest[:, None] - d, 0.0)
        c[chosen, :] = 0.0
        np.fill_diagonal(c, 0.0)  # j != i
        gain = c.sum(axis=0)
        gain[chosen] = -np.inf
        idx = int(np.argmax(gain))
        order.append(idx)
        chosen[idx] = True
        nearest = np.minimum(nearest, d[:, idx])
    return np.asarray(order, dtype=np.intp)


def random_partition_init(X: object, n_neurons: int, rng: np.random.Generator) -> np.ndarray:
    """Random initialisation of Section 2.4.1: random partition into ``k`` groups, their means."""
    X = check_data(X)
    k = _check_k(X, n_neurons)
    labels = np.concatenate([np.arange(k), rng.integers(0, k, size=X.shape[0] - k)])
    rng.shuffle(labels)
    sums = np.zeros((k, X.shape[1]))
    np.add.at(sums, labels, X)
    return sums / np.bincount(labels, minlength=k)[:, None]


def initial_neurons(
    X: object,
    n_neurons: int,
    method: str = "gaussian_kernel",
    *,
    sigma_k: float = 1.0,
    random_state: int | np.random.Generator | None = None,
) -> np.ndarray:
    """Initial neuron weights (``n_neurons x n_features``) by ``method`` (one of ``INIT_METHODS``).

    ``sigma_k`` is used by ``"gaussian_kernel"`` only; ``random_state`` by the random methods.
    """
    X = check_data(X)
    check_choice(method, "init", INIT_METHODS)
    k = _check_k(X, n_neurons)
    if method == "gaussian_kernel":
        return X[gaussian_kernel_init_indices(X, k, sigma_k)].copy()
    if method == "euclidean":
        return X[euclidean_init_indices(X, k)].copy()
    if method == "kaufman":
        return X[kaufman_init_indices(X, k)].copy()
    rng = np.random.default_rng(random_state)
    if method == "random":
        return random_partition_init(X, k, rng)
    if method == "forgy":
        return X[rng.choice(X.shape[0], size=k, replace=False)].copy()
    seed = int(rng.integers(0, 2**31 - 1))
    centers, _ = kmeans_plusplus(X, k, random_state=seed)
    return centers
