"""``prior_mean="learned"``: the shipped shape basis (or a user's) as a refitted GPIS prior mean.

:func:`resolve_prior_mean` turns the ``prior_mean`` setting of the envs and of
:class:`~tactile_envs.ShapeEstimator` into what :class:`~tactile_envs.gpis.GPISPosterior` takes:

* a number: a constant mean (``0.0`` is the thesis's);
* ``"sphere"``: a sphere fitted to the contacts (the default);
* ``"learned"``: the shape basis shipped in the package (``assets/priors/shape_prior.npz``,
  trained on the object suite's train split by ``scripts/train_prior.py``);
* ``"learned:PATH"``: a model file of your own, written by the same script.

A learned prior (:class:`LearnedShapePrior`) starts from the suite's mean shape and, after each
touch, is refitted to every contact, sensed normal and free-space point so far
(:meth:`~tactile_envs.shape_prior.model.ShapeBasis.fit`); the GPIS models the residual.
"""

from __future__ import annotations

import functools
import numbers
from pathlib import Path
from typing import Any

import numpy as np

from ..gpis.prior import PriorMean, PriorModel, fit_sphere
from .model import VARIANTS, FitCache, LearnedShapeMean, ShapeBasis

__all__ = [
    "PRIOR_MEAN_CHOICES",
    "LearnedShapePrior",
    "check_prior_mean",
    "default_model_path",
    "load_basis",
    "resolve_prior_mean",
]

PRIOR_MEAN_CHOICES = ("a number", "'sphere'", "'learned'", "'learned:PATH'")


def default_model_path() -> Path:
    """The shipped model: ``priors/shape_prior.npz`` of the package's assets."""
    from .._paths import assets_dir

    return assets_dir() / "priors" / "shape_prior.npz"


class LearnedShapePrior(PriorModel):
    """A :class:`ShapeBasis` conditioned on the touches (a :class:`~tactile_envs.gpis.PriorModel`).

    ``variant``: ``"basis"`` (Bayesian linear fit of the coefficients), ``"template"`` (the
    nearest training shape) or ``"refined"`` (the nearest training shape, then the basis fit
    around it); default the model's own. ``contact_noise``: variance (normalised units squared)
    of a contact's position along the normal, added to the basis's own surface error.
    ``path``: the file the basis was read from (``"shipped"`` for the package's), for display.

    ``fallback`` (default on): the ``"sphere"`` prior itself (the sphere fitted to the
    contacts, radius times ``sphere_radius_scale``, with its +-1 exterior and interior values)
    is a second hypothesis beside the suite's shape. Before each touch is conditioned on, both
    hypotheses' GP posteriors predict where its approach line meets the surface; the posterior
    keeps the prior whose predictions have been better so far
    (:meth:`~tactile_envs.gpis.GPISPosterior._model_refit`). A shape unlike the suite's falls
    back to the sphere prior once the touches show it.
    """

    def __init__(
        self,
        basis: ShapeBasis,
        *,
        variant: str | None = None,
        contact_noise: float = 0.0,
        path: str | None = None,
        fallback: bool = True,
        sphere_radius_scale: float = 0.8,
    ) -> None:
        variant = basis.variant if variant is None else variant
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
        self.basis = basis
        self.variant = variant
        self.contact_noise = float(contact_noise)
        self.path = path
        self.fallback = bool(fallback)
        self.sphere_radius_scale = float(sphere_radius_scale)
        self._cache = FitCache()  # the episode's per-touch rows (one prior per estimator)

    def __repr__(self) -> str:
        return f"LearnedShapePrior({self.path or 'in memory'!s}, variant={self.variant!r})"

    def initial(self) -> PriorMean:
        return LearnedShapeMean(self.basis, np.zeros(self.basis.rank), self.variant)

    def fit(self, surface: np.ndarray, normals: np.ndarray | None, free: np.ndarray) -> PriorMean:
        if len(surface) == 0 and len(free) == 0:
            return self.initial()
        if normals is not None and not np.any(normals):
            normals = None
        if getattr(self, "_cache", None) is None:  # a prior pickled before the cache existed
            self._cache = FitCache()
        learned = self.basis.fit(
            surface,
            normals,
            free,
            variant=self.variant,
            contact_noise=self.contact_noise,
            cache=self._cache,
        )
        if not self.fallback:
            return learned
        # a sphere once 4 contacts span some space (the sphere prior's rule)
        sphere: PriorMean | None = None
        if len(surface) >= 4 and np.ptp(surface, axis=0).max() > 0.0:
            sphere = fit_sphere(surface, radius_scale=self.sphere_radius_scale)
        return [learned, sphere]


@functools.lru_cache(maxsize=4)
def _load(path: str, mtime_ns: int) -> ShapeBasis:
    del mtime_ns  # part of the key only: a rewritten file is read again
    return ShapeBasis.load(path)


def load_basis(path: str | Path | None = None) -> ShapeBasis:
    """The model at ``path`` (default: the shipped one), read once per file version."""
    p = Path(default_model_path() if path is None else path)
    if not p.is_file():
        what = "the shipped shape prior" if path is None else "shape prior model"
        raise FileNotFoundError(f"{what} file not found: {str(p)!r}")
    return _load(str(p.resolve()), p.stat().st_mtime_ns)


def _unpickle_basis(path: str, sha256: str) -> ShapeBasis:
    """A pickled basis read from its file (the same file: its SHA-256 is checked)."""
    from ..io import sha256_file

    if sha256_file(path) != sha256:
        raise ValueError(f"shape prior model {path!r} changed since this object was pickled")
    return load_basis(path)


def check_prior_mean(value: Any) -> Any:
    """``value`` if it is an allowed ``prior_mean`` setting, else ``ValueError`` listing them."""
    if isinstance(value, bool):
        pass
    elif isinstance(value, numbers.Real):
        if np.isfinite(float(value)):
            return float(value)
    elif isinstance(value, str) and (
        value in ("sphere", "learned") or (value.startswith("learned:") and len(value) > 8)
    ):
        return value
    elif isinstance(value, (PriorMean, PriorModel)):
        return value
    raise ValueError(
        f"prior_mean must be {', '.join(PRIOR_MEAN_CHOICES)} (or a PriorMean/PriorModel), got "
        f"{value!r}"
    )


def resolve_prior_mean(
    value: Any, *, margin: float | None = None, contact_noise: float = 0.0
) -> Any:
    """What :class:`~tactile_envs.gpis.GPISPosterior` takes for a ``prior_mean`` setting.

    ``margin``: the region margin the estimate uses; a learned model trained for another one
    refuses (its shapes would be at another scale in the region's frame). ``contact_noise``:
    the contacts' variance in normalised units squared, for a learned prior
    (:class:`LearnedShapePrior`).
    """
    value = check_prior_mean(value)
    if not (isinstance(value, str) and value.startswith("learned")):
        return value
    path = None if value == "learned" else value[len("learned:") :]
    basis = load_basis(path)
    if margin is not None and abs(float(margin) - basis.margin) > 1e-9:
        raise ValueError(
            f"shape prior {str(path or 'shipped')!r} was trained for region_margin="
            f"{basis.margin!r}, this estimate uses {float(margin)!r}: train one for it "
            "(scripts/train_prior.py --margin) or use that margin"
        )
    return LearnedShapePrior(basis, contact_noise=contact_noise, path=path or "shipped")
