"""Fantasy posteriors: the GPIS mean after each of many hypothetical touches, all at once.

A one-step look-ahead asks, for every candidate touch ``b``, what the posterior mean (Eq. 3.7)
would be after conditioning on that touch's rows ``P_b`` (its contact ``f = 0``, the free space of
its approach ``f > 0``, a measured normal, ...). Doing it one posterior copy per candidate costs a
grid update each. :func:`fantasy_predict` instead evaluates the fantasised means (and their
gradients) at a set of query points only, for all candidates in one batch, from the block form
of the updated factor (the same algebra as the posterior's own append, Eq. 3.26):

* ``A_b = L^-1 K(X, P_b)``, ``S_b = K(P_b, P_b) + noise - A_b^T A_b = L22_b L22_b^T``;
* ``w_b = L^-1 (Y - m_b(X))`` (the stored ``w`` unless the touch refits the sphere prior
  ``m_b``, decided by the posterior's own rule);
* ``alpha_P = L22_b^-T L22_b^-1 (Y_P - m_b(P_b) - A_b^T w_b)``,
  ``alpha_X = L^-T (w_b - A_b alpha_P)``;
* ``mu_b(x) = m_b(x) + K(x, X) alpha_X + K(x, P_b) alpha_P`` and its analytic gradient.

The result equals what ``copy(); add rows; predict(points)`` gives (to rounding), for a cost of
O(n^2 B + (n + sum |P_b|) p B) with no grid work. The rows of a candidate are what
``ExplorationTask.copy(queue_only=True).apply(line, result)`` queues
(:meth:`GPISPosterior.pending_observations`), so the look-ahead uses the episode's own evidence
rule.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg

from ..validation import points_array
from .kernel import VALUE
from .posterior import GPISPosterior, robust_cholesky
from .prior import PriorMean, SphereMean

__all__ = ["fantasy_predict"]

Block = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _gradient_sums(
    q: np.ndarray, kse: np.ndarray, xs: np.ndarray, kinds: np.ndarray, coef: np.ndarray, l2: float
) -> np.ndarray:
    """``sum_j coef[j, b] d/dq cov(f(q), y_j)`` for all blocks -> (B, p, 3).

    ``kse`` (p, m) are the plain SE values ``k(q, x_j)``; a value row contributes
    ``-k r / l^2``, a gradient row of axis ``d`` ``k (e_d / l^2 - r r_d / l^4)``, ``r = q - x_j``.
    """
    p, b = len(q), coef.shape[1]
    out = np.zeros((b, p, 3))
    inv = 1.0 / l2
    value = kinds == VALUE
    if np.any(value):
        kv, cv, xv = kse[:, value], coef[value], xs[value]
        m0 = kv @ cv  # (p, B)
        for c in range(3):
            m1 = (kv * xv[:, c]) @ cv
            out[:, :, c] -= inv * (q[:, c : c + 1] * m0 - m1).T
    for d in range(3):
        rows = kinds == d + 1
        if not np.any(rows):
            continue
        kd, cd, xd = kse[:, rows], coef[rows], xs[rows]
        m0 = kd @ cd
        out[:, :, d] += inv * m0.T
        m1 = [(kd * xd[:, c]) @ cd for c in range(3)]
        for c in range(3):
            m2 = (kd * (xd[:, c] * xd[:, d])) @ cd
            qc, qd = q[:, c : c + 1], q[:, d : d + 1]
            out[:, :, c] -= inv * inv * (qc * qd * m0 - qc * m1[d] - qd * m1[c] + m2).T
    return out


def _batched_refits(post: GPISPosterior, blocks: list) -> dict[int, PriorMean]:
    """The sphere refit of each block by :meth:`GPISPosterior._refitted_prior`'s rule, batched.

    Blocks adding the same number of surface points share one stacked SVD for
    :func:`~tactile_envs.gpis.fit_sphere`'s least-squares (Kasa) fit; the fit's fallbacks and
    the refit tolerance are the posterior's. Equal to the one-block rule to rounding.
    """
    if post._model is not None:  # a learned model: each block's own fit
        fits = {
            b: post._model_refit(blk[0], blk[1], blk[3], commit=False)
            for b, blk in enumerate(blocks)
        }
        return {b: m for b, m in fits.items() if m is not None}
    if not post._auto_sphere:
        return {}
    n = post._n
    old_surf = post._x[:n][(post._y[:n] == 0.0) & (post._kind[:n] == VALUE)]
    new_surf = {}
    for b, (pts, vals, _, kinds) in enumerate(blocks):
        is_surf = (vals == 0.0) & (kinds == VALUE)
        if np.any(is_surf):
            new_surf.setdefault(int(is_surf.sum()), []).append((b, pts[is_surf]))
    old = post._prior
    out: dict[int, PriorMean] = {}
    for group in new_surf.values():
        surf = np.stack([np.concatenate([old_surf, p]) for _, p in group])  # (g, m, 3)
        m = surf.shape[1]
        if m < 4:
            continue
        ok = np.ptp(surf, axis=1).max(axis=1) > 0.0
        centroid = surf.mean(axis=1)
        rel = surf - centroid[:, None]
        spread = np.sqrt(np.mean(np.sum(rel**2, axis=2), axis=1))
        centre = centroid.copy()
        radius = np.mean(np.linalg.norm(rel, axis=2), axis=1)
        a = np.concatenate([2.0 * surf, np.ones((len(surf), m, 1))], axis=2)
        rhs = np.einsum("gij,gij->gi", surf, surf)
        u, sv, vt = np.linalg.svd(a, full_matrices=False)
        rank = np.sum(sv > np.finfo(float).eps * max(m, 4) * sv[:, :1], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):  # rank < 4: not used below
            sol = np.einsum("gji,gj->gi", vt, np.einsum("gji,gj->gi", u, rhs) / sv)
        c = sol[:, :3]
        r2 = sol[:, 3] + np.einsum("gi,gi->g", c, c)
        lsq = (rank == 4) & (sv[:, -1] > 1e-8 * sv[:, 0]) & (r2 > 0)
        lsq &= np.sqrt(np.maximum(r2, 0.0)) < 10.0 * spread
        centre[lsq] = c[lsq]
        radius[lsq] = np.sqrt(r2[lsq])
        radius *= post.sphere_radius_scale
        for i, (b, _) in enumerate(group):
            if not ok[i] or not spread[i] > 0.0:
                continue
            if (
                not isinstance(old, SphereMean)
                or np.linalg.norm(centre[i] - old.centre) + abs(radius[i] - old.radius)
                > post.sphere_refit_tol
            ):
                out[b] = SphereMean(centre[i], float(radius[i]))
    return out


def _block_cholesky(s: np.ndarray, scale: float) -> np.ndarray:
    """Lower factors of a stack of small matrices (g, k, k), :func:`robust_cholesky`'s rule."""
    try:
        chol = np.linalg.cholesky(s)
        pivots = np.einsum("gii->gi", chol) ** 2
        ok = pivots.min(axis=1) >= 1e-10 * scale
    except np.linalg.LinAlgError:
        chol = np.zeros_like(s)
        ok = np.zeros(len(s), dtype=bool)
    for i in np.flatnonzero(~ok):
        chol[i] = robust_cholesky(s[i], scale=scale)[0]
    return chol


def fantasy_predict(
    posterior: GPISPosterior,
    blocks: Sequence[Block],
    points: np.ndarray,
    *,
    gradient: bool = True,
    refit: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Posterior mean at ``points`` after each block of rows, without changing ``posterior``.

    Parameters
    ----------
    posterior:
        The current posterior (its queued adds are applied first).
    blocks:
        One ``(points (k, 3), values (k,), noise variances (k,), kinds (k,))`` per hypothetical
        update, as :meth:`GPISPosterior.pending_observations` returns them; an empty block is
        the current posterior.
    points:
        Query points (p, 3), in the posterior's coordinates.
    gradient:
        Also return the gradient of each fantasised mean.
    refit:
        Refit the sphere prior per block by the posterior's own rule (exact, batched over the
        blocks). ``False`` keeps the current prior mean for every block: an approximation (the
        refit moves the prior by at least ``sphere_refit_tol``), a little cheaper.

    Returns
    -------
    ``(mean (B, p), gradient (B, p, 3) or None)``.
    """
    if not isinstance(posterior, GPISPosterior):
        raise TypeError(f"posterior must be a GPISPosterior, got {type(posterior).__name__}")
    q = points_array(points, "points")
    refit_prior = bool(refit)
    posterior.flush()
    post = posterior
    n = post._n
    kern = post.kernel
    chol = post._chol[:n, :n]
    xs, kinds, ys = post._x[:n], post._kind[:n], post._y[:n]
    nb = len(blocks)
    checked = []
    for b, block in enumerate(blocks):
        pts, vals, noise, kk = (np.asarray(a) for a in block)
        if (
            pts.ndim != 2
            or pts.shape[1:] != (3,)
            or not (len(pts) == len(vals) == len(noise) == len(kk))
        ):
            raise ValueError(
                f"block {b} must be (points (k, 3), values (k,), noise (k,), kinds (k,)), got "
                f"shapes {[np.shape(a) for a in block]}"
            )
        checked.append((pts.astype(np.float64), vals.astype(np.float64), noise, kk.astype(np.int8)))
    sizes = np.array([len(c[0]) for c in checked], dtype=np.int64)
    ends = np.cumsum(sizes)
    p_x = np.concatenate([xs[:0], *(c[0] for c in checked)])
    p_y = np.concatenate([np.zeros(0), *(c[1] for c in checked)])
    p_noise = np.concatenate([np.zeros(0), *(c[2] for c in checked)])
    p_kind = np.concatenate([np.zeros(0, np.int8), *(c[3] for c in checked)])
    # One triangular solve for every block's A_b = L^-1 K(X, P_b).
    if n:
        a_all = scipy.linalg.solve_triangular(
            chol, post._cov(p_x, p_kind, xs, kinds).T, lower=True, check_finite=False
        )
    else:
        a_all = np.zeros((0, len(p_x)))
    k_pp = post._cov(p_x, p_kind, p_x, p_kind)
    # w_b: the stored w, or L^-1 (Y - m_b(X)) for a block that refits the sphere prior.
    w_all = np.repeat(post._w[:n, None], nb, axis=1)
    refit_priors = _batched_refits(post, checked) if refit_prior else {}
    if refit_priors:
        cols = list(refit_priors)
        r = np.column_stack([post._residuals(refit_priors[b], xs, ys, kinds) for b in cols])
        w_all[:, cols] = scipy.linalg.solve_triangular(chol, r, lower=True, check_finite=False)
    priors = [refit_priors.get(b, post._prior) for b in range(nb)]
    # Residuals of the new rows under each block's prior (one call for all unrefitted blocks).
    r_p = post._residuals(post._prior, p_x, p_y, p_kind)
    for b, prior in refit_priors.items():
        sl = slice(ends[b] - sizes[b], ends[b])
        r_p[sl] = post._residuals(prior, p_x[sl], p_y[sl], p_kind[sl])
    coef_p = np.zeros((len(p_x), nb))
    rhs = w_all.copy()
    # Blocks of equal size are solved together (batched k x k factors).
    for k in np.unique(sizes[sizes > 0]):
        group = np.flatnonzero(sizes == k)
        idx = (ends[group] - k)[:, None] + np.arange(k)  # (g, k) rows of each block
        a = a_all[:, idx].transpose(1, 0, 2)  # (g, n, k)
        s_b = k_pp[idx[:, :, None], idx[:, None, :]] - np.einsum("gnk,gnl->gkl", a, a)
        s_b[:, np.arange(k), np.arange(k)] += p_noise[idx]
        l22 = _block_cholesky(0.5 * (s_b + s_b.transpose(0, 2, 1)), kern.signal_var)
        res = r_p[idx] - np.einsum("gnk,ng->gk", a, w_all[:, group])
        w2 = np.linalg.solve(l22, res[:, :, None])
        alpha_p = np.linalg.solve(l22.transpose(0, 2, 1), w2)[:, :, 0]  # (g, k)
        coef_p[idx, group[:, None]] = alpha_p
        rhs[:, group] -= np.einsum("gnk,gk->ng", a, alpha_p)
    alpha_x = (
        scipy.linalg.solve_triangular(chol, rhs, lower=True, trans="T", check_finite=False)
        if n
        else rhs
    )
    all_x = np.concatenate([xs, p_x])
    all_kind = np.concatenate([kinds, p_kind])
    all_coef = np.concatenate([alpha_x, coef_p])
    kq = post._cov(q, np.zeros(len(q), np.int8), all_x, all_kind)
    mean = (kq @ all_coef).T
    grad = None
    if gradient:
        kse = kq if not np.any(all_kind) else kern.cross(q, all_x)
        grad = _gradient_sums(q, kse, all_x, all_kind, all_coef, kern.sigma_l**2)
    # The refitted spheres in one batch, then each other distinct prior mean once.
    spheres = {b for b in refit_priors if isinstance(refit_priors[b], SphereMean)}
    refit_b = np.array(sorted(spheres), dtype=np.int64)
    if len(refit_b):
        centres = np.stack([refit_priors[b].centre for b in refit_b])
        radii = np.array([refit_priors[b].radius for b in refit_b])
        d = q[None, :, :] - centres[:, None, :]
        r = np.sqrt(np.einsum("bpi,bpi->bp", d, d))
        mean[refit_b] += r - radii[:, None]
        if gradient:
            grad[refit_b] += d / np.maximum(r, 1e-12)[:, :, None]
    seen: dict[int, tuple[np.ndarray, np.ndarray | None]] = {}
    for b, prior in enumerate(priors):
        if b in spheres:
            continue
        if id(prior) not in seen:
            seen[id(prior)] = (
                np.asarray(prior(q), dtype=np.float64),
                prior.gradient(q) if gradient else None,
            )
        m, g = seen[id(prior)]
        mean[b] += m
        if gradient:
            grad[b] += g
    return mean, grad
