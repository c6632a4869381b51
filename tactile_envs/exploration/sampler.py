"""The thesis's multi-fidelity touch rule (Table 3.2, Eq. 3.19-3.23), free of any policy class.

``T = alpha Phi + (1 - alpha) Gamma`` (Eq. 3.21) over the candidates, with ``Phi`` and ``Gamma``
the min-max normalised mutual-information gain and surface variation (Eq. 3.19, 3.20) and
``alpha = log(sqrt(nu) + 1) / log 2`` (Eq. 3.22); the next touch maximises ``T`` among the
candidates with ``Phi >= phi_min`` (Eq. 3.23). :class:`policies.MultiFidelity` scores with
:func:`multi_fidelity_objective`; :func:`multi_fidelity_touch` applies the rule to an
:class:`~tactile_envs.exploration.ExplorationTask`'s candidates, the default touch policy of the
env layer (e.g. :mod:`tactile_envs.perception`), which may not import :mod:`policies`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..gpis import normalise_criterion

if TYPE_CHECKING:
    from .task import ExplorationTask

__all__ = ["DEFAULT_PHI_MIN", "multi_fidelity_objective", "multi_fidelity_touch"]

#: The exploration constraint ``phi_min`` of Eq. (3.23).
DEFAULT_PHI_MIN = 0.5


def multi_fidelity_objective(
    mi_gain: np.ndarray, surface_variation: np.ndarray, valid: np.ndarray, alpha: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(T, Phi)`` of Eq. (3.21)/(3.19) over the candidates; entries not ``valid`` are 0."""
    valid = np.asarray(valid, dtype=bool)
    phi = np.zeros(len(valid))
    gam = np.zeros(len(valid))
    phi[valid] = normalise_criterion(np.asarray(mi_gain, float)[valid])
    gam[valid] = normalise_criterion(np.asarray(surface_variation, float)[valid])
    a = float(alpha)
    return a * phi + (1.0 - a) * gam, phi


def multi_fidelity_touch(task: ExplorationTask, phi_min: float = DEFAULT_PHI_MIN) -> int:
    """Index of the candidate of ``task`` that the multi-fidelity rule touches next.

    ``alpha`` comes from the task's posterior (Eq. 3.22, ``nu`` normalised by ``sigma_0^2``);
    ties go to the lowest index (deterministic). Padding candidates (mask 0) are never chosen
    unless every candidate is padding.
    """
    cand = task.candidates
    valid = cand.mask.astype(bool)
    if not valid.any():
        valid = np.ones(len(valid), dtype=bool)
    alpha = task.estimator.alpha()
    t, phi = multi_fidelity_objective(
        cand.column("mi_gain"), cand.column("surface_variation"), valid, alpha
    )
    keep = valid & (phi >= phi_min - 1e-12)
    return int(np.argmax(np.where(keep, t, -np.inf)))
