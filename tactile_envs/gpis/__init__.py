"""Gaussian Process Implicit Surfaces (thesis Chapter 3, Appendix A). numpy/scipy only.

Typical use (the tactile-exploration env does this once per touch)::

    region = Region(lo, hi)                                # metres
    post = GPISPosterior.for_region(region, 32, SquaredExponentialKernel(1.0, 0.25, 0.05))
    post.add_surface_point(region.to_normalised(contact))  # y = 0
    post.add_exterior_points(region.to_normalised(free))   # y = +1, free space on the approach
    post.add_surface_normals(p[None], n[None])             # or: y = 0 and grad f = s * normal
    surf = estimate_surface(post)                          # Eq. 3.9, outward normals
    idx = surf.subsample(256, rng)
    phi = mutual_information_gain(post, surf.vertices[idx])          # Eq. 3.14
    gamma = surface_variation(surf.vertices, 16, query_points=surf.vertices[idx])  # Eq. 3.18
    alpha = multi_fidelity_weight(post.mean_variance(), post.kernel.sigma_0)       # Eq. 3.22

All GPIS quantities live in the region's normalised coordinates (longest side = 2 units), so the
thesis hyperparameters carry over; map back with ``region.to_world`` / ``surf.to_world(region)``.
"""

from __future__ import annotations

from .fantasy import fantasy_predict
from .information import (
    mi_denominators,
    multi_fidelity_weight,
    mutual_information_gain,
    normalise_criterion,
    posterior_variance_criterion,
)
from .kernel import SquaredExponentialKernel, fit_hyperparameters, log_marginal_likelihood
from .metrics import (
    ReferenceSurface,
    bounding_box_diagonal,
    chamfer,
    directed_hausdorff,
    featured_hausdorff,
    featured_mask,
    fscore,
    hausdorff,
    shape_metrics,
    surface_error,
    voxel_iou,
)
from .pathwise import PosteriorSamples
from .posterior import DEFAULT_ANCHORS, GPISPosterior, robust_cholesky
from .prior import ConstantMean, PriorMean, PriorModel, SphereMean, fit_sphere
from .region import Region, RegularGrid
from .sequential import SequentialGPR, sequential_mean_update, sequential_variance_update
from .surface import EstimatedSurface, estimate_surface, surface_variation

__all__ = [
    "DEFAULT_ANCHORS",
    "ConstantMean",
    "EstimatedSurface",
    "GPISPosterior",
    "PriorMean",
    "PriorModel",
    "ReferenceSurface",
    "Region",
    "RegularGrid",
    "SequentialGPR",
    "SphereMean",
    "SquaredExponentialKernel",
    "bounding_box_diagonal",
    "chamfer",
    "directed_hausdorff",
    "fantasy_predict",
    "estimate_surface",
    "featured_hausdorff",
    "featured_mask",
    "fit_hyperparameters",
    "fit_sphere",
    "fscore",
    "hausdorff",
    "log_marginal_likelihood",
    "mi_denominators",
    "multi_fidelity_weight",
    "mutual_information_gain",
    "normalise_criterion",
    "posterior_variance_criterion",
    "robust_cholesky",
    "sequential_mean_update",
    "sequential_variance_update",
    "shape_metrics",
    "surface_error",
    "surface_variation",
    "voxel_iou",
    "PosteriorSamples",
]
