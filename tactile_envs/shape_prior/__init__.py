"""A learned shape prior for the GPIS: what the object suite teaches about shapes.

* :mod:`.data`: training shapes, signed distances of suite objects in the region's frame;
* :mod:`.model`: :class:`ShapeBasis` (mean shape + principal components) and its conditioning
  on touches, :class:`LearnedShapeMean`;
* :mod:`.prior`: ``prior_mean="learned"`` / ``"learned:PATH"`` (:func:`resolve_prior_mean`);
* :mod:`.validation`: the held-out check of a basis.
"""

from .model import MODEL_KIND, MODEL_VERSION, VARIANTS, LearnedShapeMean, ShapeBasis
from .prior import (
    PRIOR_MEAN_CHOICES,
    LearnedShapePrior,
    check_prior_mean,
    default_model_path,
    load_basis,
    resolve_prior_mean,
)

__all__ = [
    "MODEL_KIND",
    "MODEL_VERSION",
    "PRIOR_MEAN_CHOICES",
    "VARIANTS",
    "LearnedShapeMean",
    "LearnedShapePrior",
    "ShapeBasis",
    "check_prior_mean",
    "default_model_path",
    "load_basis",
    "resolve_prior_mean",
]
