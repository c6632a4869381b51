"""Shape metrics between a reference surface and an estimated surface (Section 3.5.3).

Points are compared as sets; every distance uses ``scipy.spatial.cKDTree`` nearest neighbours.
Conventions for empty sets: a distance *to* an empty set is ``inf``; the supremum over an empty
set is 0 (so ``directed_hausdorff([], b) == 0``); F-score with an empty estimate is 0.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from ..validation import points_array, positive_float, positive_int
from .region import RegularGrid
from .surface import surface_variation

__all__ = [
    "ReferenceSurface",
    "bounding_box_diagonal",
    "chamfer",
    "directed_hausdorff",
    "featured_hausdorff",
    "featured_mask",
    "fscore",
    "hausdorff",
    "nearest_distances",
    "shape_metrics",
    "surface_error",
    "voxel_iou",
]


def nearest_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point of ``a`` to its nearest point of ``b`` (``inf`` if ``b`` empty)."""
    a = points_array(a, "a")
    b = points_array(b, "b")
    if len(a) == 0:
        return np.zeros(0)
    if len(b) == 0:
        return np.full(len(a), np.inf)
    d, _ = cKDTree(b).query(a, k=1)
    return np.asarray(d, dtype=np.float64)


def directed_hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    """Directed Hausdorff distance of Eq. (3.36): ``sup_{x in a} inf_{q in b} ||x - q||``."""
    d = nearest_distances(a, b)
    return float(d.max()) if d.size else 0.0


def hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    """Hausdorff distance of Eq. (3.35): the larger of the two directed distances."""
    return max(directed_hausdorff(a, b), directed_hausdorff(b, a))


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Chamfer distance, *not squared*: ``1/2 (mean_a min_b ||a - b|| + mean_b min_a ||b - a||)``.

    The mean of the two directed mean nearest-neighbour distances (this project's choice), in the
    points' units. ``inf`` if exactly one set is empty, 0 if both are.
    """
    da = nearest_distances(a, b)
    db = nearest_distances(b, a)
    if da.size == 0 and db.size == 0:
        return 0.0
    if da.size == 0 or db.size == 0:
        return float("inf")
    return 0.5 * (float(da.mean()) + float(db.mean()))


def featured_mask(
    reference: np.ndarray, *, share: float = 0.2, k: int = 16, gamma: np.ndarray | None = None
) -> np.ndarray:
    """Boolean mask of the "featured areas": the ``share`` of reference points of highest ``gamma``.

    ``gamma`` is the surface variation of Eq. (3.18) over ``k`` nearest neighbours of the reference
    points (computed if not given). The top ``ceil(share * N)`` points by ``gamma`` (ties broken
    by index, stable) form the featured set: a fixed definition shared by every policy.
    """
    ref = points_array(reference, "reference", allow_empty=False)
    share = positive_float(share, "share")
    if share > 1:
        raise ValueError(f"share must be in (0, 1], got {share!r}")
    g = surface_variation(ref, positive_int(k, "k")) if gamma is None else np.asarray(gamma, float)
    if g.shape != (len(ref),):
        raise ValueError(f"gamma must have shape ({len(ref)},), got {g.shape}")
    n_feat = max(1, int(np.ceil(share * len(ref))))
    order = np.argsort(-g, kind="stable")
    mask = np.zeros(len(ref), dtype=bool)
    mask[order[:n_feat]] = True
    return mask


def featured_hausdorff(
    reference: np.ndarray,
    estimate: np.ndarray,
    *,
    share: float = 0.2,
    k: int = 16,
    gamma: np.ndarray | None = None,
    symmetric: bool = False,
) -> float:
    """Hausdorff distance at the featured areas (Tables 3.4/3.5, which leave them undefined).

    Definition used here: ``F`` = the featured reference points (:func:`featured_mask`, top 20% by
    surface variation ``gamma`` of Eq. 3.18 by default). The default, directed form is
    ``sup_{x in F} inf_{q in estimate} ||x - q||``: how far the estimate is from the high-curvature
    parts of the true surface. With ``symmetric=True`` it is the max of that and
    ``sup_{q in E_F} inf_{x in reference} ||q - x||`` where ``E_F`` are the estimate points whose
    nearest reference point is featured (the estimate's part *at* the featured areas).
    """
    ref = points_array(reference, "reference", allow_empty=False)
    est = points_array(estimate, "estimate")
    mask = featured_mask(ref, share=share, k=k, gamma=gamma)
    forward = directed_hausdorff(ref[mask], est)
    if not symmetric or len(est) == 0:
        return forward
    d, idx = cKDTree(ref).query(est, k=1)
    at_features = mask[idx]
    backward = float(d[at_features].max()) if np.any(at_features) else 0.0
    return max(forward, backward)


def voxel_iou(
    reference: np.ndarray | Callable[[np.ndarray], np.ndarray],
    estimate: np.ndarray,
    grid: RegularGrid | None = None,
) -> float:
    """Intersection over union of two occupancy grids.

    ``reference``: a boolean occupancy array, or an inside-test ``f(points (G, 3)) -> bool (G,)``
    evaluated on ``grid.points`` (``grid`` then required, in the same coordinates as the test).
    ``estimate``: a boolean occupancy array, or a float array read as the posterior mean
    (occupied where ``< 0``, Eq. 3.1) -- e.g. ``posterior.mean_grid()``. Both empty gives 1.0.
    """
    if callable(reference):
        if not isinstance(grid, RegularGrid):
            raise TypeError("voxel_iou with an inside-test needs grid=RegularGrid")
        occ_ref = np.asarray(reference(grid.points), dtype=bool).reshape(grid.shape)
    else:
        occ_ref = np.asarray(reference)
        if occ_ref.dtype != bool:
            raise TypeError(
                f"reference occupancy must be a boolean array, got dtype {occ_ref.dtype}"
            )
    est = np.asarray(estimate)
    occ_est = est if est.dtype == bool else est < 0
    if occ_ref.shape != occ_est.shape:
        raise ValueError(f"occupancy shapes differ: {occ_ref.shape} vs {occ_est.shape}")
    union = np.count_nonzero(occ_ref | occ_est)
    if union == 0:
        return 1.0
    return float(np.count_nonzero(occ_ref & occ_est) / union)


def fscore(
    reference: np.ndarray, estimate: np.ndarray, threshold: float
) -> tuple[float, float, float]:
    """F-score at ``threshold`` (Tatarchenko et al. 2019): returns ``(f, precision, recall)``.

    precision = share of estimate points within ``threshold`` of the reference; recall = share of
    reference points within ``threshold`` of the estimate; ``f = 2 P R / (P + R)`` (0 if both 0).
    """
    t = positive_float(threshold, "threshold")
    ref = points_array(reference, "reference", allow_empty=False)
    est = points_array(estimate, "estimate")
    if len(est) == 0:
        return 0.0, 0.0, 0.0
    precision = float(np.mean(nearest_distances(est, ref) <= t))
    recall = float(np.mean(nearest_distances(ref, est) <= t))
    f = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return f, precision, recall


def bounding_box_diagonal(points: np.ndarray) -> float:
    """Length of the diagonal of the points' axis-aligned bounding box."""
    pts = points_array(points, "points", allow_empty=False)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


class ReferenceSurface:
    """Ground-truth surface points with everything the metrics need precomputed.

    :meth:`metrics` gives Hausdorff (Eq. 3.35), Chamfer, the directed featured-area Hausdorff over
    the top ``featured_share`` of points by surface variation (Eq. 3.18, or ``gamma`` if given),
    F-score at ``fscore_threshold`` (default 2% of the bounding-box diagonal) and IoU, with the
    same values as the separate functions of this module. It keeps the reference KD-tree and the
    featured mask, and computes the two directed nearest-distance arrays once per call: an env
    evaluates the estimate after every touch. :func:`shape_metrics` is the one-shot form.
    """

    def __init__(
        self,
        points: np.ndarray,
        *,
        k: int = 16,
        featured_share: float = 0.2,
        fscore_threshold: float | None = None,
        gamma: np.ndarray | None = None,
    ) -> None:
        pts = points_array(points, "reference points", allow_empty=False)
        if gamma is None and len(pts) < k + 1:
            raise ValueError(
                f"reference points must be a finite (N, 3) array with N > {k}, got shape "
                f"{pts.shape}"
            )
        self.points = pts
        self.tree = cKDTree(pts)
        self.gamma = (
            np.asarray(surface_variation(pts, k)) if gamma is None else np.asarray(gamma, float)
        )
        self.featured = featured_mask(pts, share=featured_share, gamma=self.gamma)
        self.featured_share = float(featured_share)
        self.diagonal = bounding_box_diagonal(pts)
        if self.diagonal <= 0:
            raise ValueError("reference points must not all coincide (zero bounding-box diagonal)")
        self.threshold = (
            0.02 * self.diagonal
            if fscore_threshold is None
            else positive_float(fscore_threshold, "fscore_threshold")
        )

    def subsample(self, n_points: int, seed: int = 0) -> ReferenceSurface:
        """The same surface scored on a sample of ``n_points`` of its points (cheaper metrics).

        The sample is drawn without replacement by ``numpy.random.default_rng(seed)`` (all points
        if there are no more). Only the reference -> estimate terms use it: the Chamfer's mean and
        the recall over the sample are unbiased estimates of the full ones, the Hausdorff and
        featured-area maxima over it are lower bounds (the featured points are the top
        ``featured_share`` of the sample by its points' surface variation). The estimate ->
        reference distances still go to every point (:attr:`tree` is the full surface's), and the
        bounding-box diagonal (every ``*_norm`` metric's unit) and the F-score threshold are the
        full surface's.
        """
        n_points = positive_int(n_points, "n_points")
        if n_points >= len(self.points):
            return self
        idx = np.sort(np.random.default_rng(seed).choice(len(self.points), n_points, replace=False))
        new = object.__new__(ReferenceSurface)
        new.__dict__.update(self.__dict__)
        new.points = self.points[idx]
        new.gamma = self.gamma[idx]
        new.featured = featured_mask(new.points, share=self.featured_share, gamma=new.gamma)
        return new

    def metrics(
        self, estimate: np.ndarray, occupancy: tuple[np.ndarray, np.ndarray] | None = None
    ) -> dict[str, float]:
        """Metrics of ``estimate`` (M, 3) points; ``occupancy = (true_mask, posterior_mean)``.

        Keys as in :func:`shape_metrics`.
        """
        est = points_array(estimate, "estimate")
        diag, t = self.diagonal, self.threshold
        out: dict[str, float] = {"bbox_diagonal": diag, "n_estimate": float(len(est))}
        if len(est) == 0:
            inf = float("inf")
            out.update(hausdorff=inf, chamfer=inf, featured_hausdorff=inf)
            out.update(fscore=0.0, precision=0.0, recall=0.0)
        else:
            d_ref, _ = cKDTree(est).query(self.points, k=1)  # reference -> estimate
            d_est, _ = self.tree.query(est, k=1)  # estimate -> reference
            out["hausdorff"] = float(max(d_ref.max(), d_est.max()))
            out["chamfer"] = 0.5 * (float(d_ref.mean()) + float(d_est.mean()))
            out["featured_hausdorff"] = float(d_ref[self.featured].max())
            precision = float(np.mean(d_est <= t))
            recall = float(np.mean(d_ref <= t))
            f = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
            out.update(fscore=f, precision=precision, recall=recall)
        for key in ("hausdorff", "chamfer", "featured_hausdorff"):
            out[f"{key}_norm"] = out[key] / diag
        out.update(fscore_threshold=t, fscore_threshold_norm=t / diag)
        if occupancy is not None:
            out["iou"] = voxel_iou(occupancy[0], occupancy[1])
        return out


def surface_error(metrics: dict[str, float], key: str) -> float:
    """The distance ``metrics[key]`` (a key of :meth:`ReferenceSurface.metrics`), always finite:
    an estimate with no surface (the posterior mean has no zero level set, every distance
    ``inf``) counts as an error of one bounding-box diagonal (1 for a ``*_norm`` key), as the
    results tables count it. Rewards and look-ahead gains are differences of such errors."""
    value = float(metrics[key])
    if np.isfinite(value):
        return value
    return 1.0 if key.endswith("_norm") else float(metrics["bbox_diagonal"])


def shape_metrics(
    reference: np.ndarray,
    estimate: np.ndarray,
    *,
    fscore_threshold: float | None = None,
    featured_share: float = 0.2,
    k: int = 16,
    reference_gamma: np.ndarray | None = None,
    occupancy: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict[str, float]:
    """All metrics at once, each also normalised by the reference's bounding-box diagonal.

    Keys: ``hausdorff``, ``chamfer``, ``featured_hausdorff`` (directed, see
    :func:`featured_hausdorff`), each with a ``*_norm`` twin (divided by ``bbox_diagonal``);
    ``fscore``, ``precision``, ``recall`` at ``fscore_threshold`` (default 2% of the diagonal;
    the threshold used is ``fscore_threshold`` and ``fscore_threshold_norm``), ``bbox_diagonal``,
    ``n_estimate``, and ``iou`` when
    ``occupancy = (reference_occupancy, estimate_occupancy_or_mean)`` is given. An empty estimate
    gives ``inf`` distances and zero F-score. To evaluate many estimates against one reference,
    build a :class:`ReferenceSurface` once and call its :meth:`~ReferenceSurface.metrics`.
    """
    surface = ReferenceSurface(
        reference,
        k=k,
        featured_share=featured_share,
        fscore_threshold=fscore_threshold,
        gamma=reference_gamma,
    )
    return surface.metrics(estimate, occupancy)
