"""A proxy of the Chamfer distance after each of many hypothetical touches, with no grid work.

Used to screen look-ahead candidates: the ground-truth :class:`policies.GreedyOracle` (against the
true surface) and :class:`policies.PosteriorLookahead` (against posterior samples) both rank
candidates by it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tactile_envs.gpis import GPISPosterior, fantasy_predict

__all__ = ["NO_ROWS", "proxy_chamfer"]

#: An empty block of rows: :func:`~tactile_envs.gpis.fantasy_predict`'s current posterior.
NO_ROWS = (np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int8))


def proxy_chamfer(
    posterior: GPISPosterior,
    blocks: Sequence[tuple[np.ndarray, ...]],
    reference: np.ndarray,
    surface: np.ndarray,
    near: np.ndarray,
    *,
    refit: bool = True,
) -> np.ndarray:
    """The proxy Chamfer distance (normalised units) after each block, and of the current
    posterior last: ``len(blocks) + 1`` values, lower is better.

    All points are in the posterior's coordinates: ``reference`` (m, 3) points of the surface
    the estimate is scored against, ``surface`` (s, 3) current estimated-surface points and
    ``near`` (s, j, 3) the ``j`` reference points nearest each of them. ``refit``: each block
    refits the prior mean by the posterior's rule (exact; ``False`` keeps the current prior
    mean, see :func:`~tactile_envs.gpis.fantasy_predict`). The two terms:

    * reference -> estimate: ``|mu_b(x)| / |grad mu_b(x)|``, the first-order distance of each
      reference point to the fantasised zero level set (at most 1 where the mean is flat);
    * estimate -> reference: each current surface point moved by one Newton step for the change
      of the mean (``-(mu_b - mu) grad mu_b / |grad mu_b|^2``, at most 1 long), its distance to
      the nearest of its ``near`` points.
    """
    q = np.concatenate([reference, surface])
    mean, grad = fantasy_predict(posterior, [*blocks, NO_ROWS], q, refit=refit)
    change = mean - mean[-1]
    m = len(reference)
    g2 = np.maximum(np.einsum("bpc,bpc->bp", grad, grad), 1e-12)
    to_est = np.minimum(np.abs(mean[:, :m]) / np.sqrt(g2[:, :m]), 1.0)
    step = (-change[:, m:] / g2[:, m:])[:, :, None] * grad[:, m:]
    length = np.linalg.norm(step, axis=2, keepdims=True)
    step *= np.minimum(1.0, 1.0 / np.maximum(length, 1e-12))
    moved = surface[None] + step  # (B, s, 3)
    if len(surface):
        d2 = np.sum((moved[:, :, None, :] - near[None]) ** 2, axis=3)
        to_ref = np.sqrt(d2.min(axis=2))
    else:
        to_ref = np.zeros((len(mean), 1))
    return 0.5 * (to_est.mean(axis=1) + to_ref.mean(axis=1))
