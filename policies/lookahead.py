"""A one-step look-ahead teacher that sees only the posterior: touches on posterior samples.

:class:`GreedyOracle` looks one touch ahead on the *true* object, which no agent can observe.
:class:`PosteriorLookahead` asks the same question of S samples of the GPIS posterior instead
(:class:`~tactile_envs.gpis.PosteriorSamples`, pathwise conditioning), each standing in for the
true shape: for each sample and each candidate, the touch along the candidate's approach line is
simulated on the sample's zero level set (contact, miss or an approach that starts inside),
turned into evidence by the episode's own rule (:meth:`~tactile_envs.exploration.ExplorationTask.
apply` on an O(1) queued copy), and the estimate after it is scored against the sample's own
surface by the screening proxy of the Chamfer distance (:func:`policies.screening.
proxy_chamfer`, batched over the candidates). A candidate's value is its gain averaged over the
samples: the expected one-step reduction of the error under the posterior.

Nothing here reads the true object: the choice depends only on the posterior, the candidates and
the policy's own generator.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import scipy.ndimage
from scipy.spatial import cKDTree

from tactile_envs.estimation import farthest_point_sampling
from tactile_envs.gpis import PosteriorSamples, estimate_surface
from tactile_envs.threads import blas_limit
from tactile_envs.validation import positive_float, positive_int

from .exploration import Policy
from .screening import proxy_chamfer

__all__ = ["PosteriorLookahead"]

_CHUNK = 8  # samples put on the grid at a time (bounds the memory at S x R^3)


class PosteriorLookahead(Policy):
    """Expected one-step gain of each candidate under ``n_samples`` posterior samples.

    Parameters
    ----------
    env:
        The exploration env (``env.unwrapped`` is used: its current ``task``).
    seed:
        Seed of the policy's generator, which draws the samples.
    n_samples:
        S, posterior samples per decision (default 16).
    n_features:
        Random Fourier features per sample (default 512).
    screen_points:
        Points of each sample's surface (farthest-point sampled) and of the current estimate
        that the proxy scores (default 256).
    max_evaluations:
        Evaluate at most this many valid candidates (every j-th); ``None`` (default) all.
    spread:
        Scale of the samples' deviation from the posterior mean (default 1: the posterior as it
        is; see :class:`~tactile_envs.gpis.PosteriorSamples`).
    refit:
        Refit the prior mean after each fantasised touch, as the episode would (default). Under
        ``prior_mean="learned"`` that refit is most of a decision's cost (measured: 5.9 of 7.4 s
        at S = 16, K = 64); ``False`` keeps the current prior mean for the look-ahead.

    A sample whose zero level set is empty (or holds no surface the estimator would keep) is
    skipped; if every sample is, all candidates score 0 and the first valid one is chosen.
    """

    name = "posterior_lookahead"

    def __init__(
        self,
        env: Any,
        seed: int | None = None,
        *,
        n_samples: int = 16,
        n_features: int = 512,
        screen_points: int = 256,
        max_evaluations: int | None = None,
        spread: float = 1.0,
        refit: bool = True,
    ) -> None:
        super().__init__(env.action_space, seed)
        self.env = env.unwrapped
        self.n_samples = positive_int(n_samples, "n_samples")
        self.n_features = positive_int(n_features, "n_features")
        self.screen_points = positive_int(screen_points, "screen_points", minimum=4)
        self.spread = positive_float(spread, "spread")
        self.refit = bool(refit)
        self.max_evaluations = (
            None if max_evaluations is None else positive_int(max_evaluations, "max_evaluations")
        )

    @classmethod
    def for_env(cls, env: Any, seed: int | None = None, **kwargs: Any) -> PosteriorLookahead:
        return cls(env, seed, **kwargs)

    # ------------------------------------------------------------------ decisions
    def evaluated_candidates(self) -> np.ndarray:
        """Indices of the candidates a decision considers (the valid ones, thinned to
        ``max_evaluations``)."""
        cand = self.env.task.candidates
        valid = np.flatnonzero(cand.mask.astype(bool))
        if len(valid) == 0:
            valid = np.arange(len(cand))
        if self.max_evaluations is not None and len(valid) > self.max_evaluations:
            valid = valid[:: int(np.ceil(len(valid) / self.max_evaluations))]
        return valid

    def candidate_gains(self) -> np.ndarray:
        """The expected proxy gain of every candidate (K values, NaN where not evaluated):
        the mean over the samples of (proxy Chamfer now - after the touch), normalised units."""
        task = self.env.task
        valid = self.evaluated_candidates()
        out = np.full(len(task.candidates), np.nan)
        with blas_limit(getattr(self.env, "blas_threads", None)):
            out[valid] = self._gains(task, valid)
        return out

    def act(self, obs: dict[str, np.ndarray]) -> Any:
        gains = self.candidate_gains()
        valid = self.evaluated_candidates()
        return self._action(obs, int(valid[int(np.argmax(gains[valid]))]))

    def choose(self, **_: Any) -> int:  # pragma: no cover - act() is overridden
        raise NotImplementedError("PosteriorLookahead needs the env; use act(obs)")

    # ------------------------------------------------------------------ internals
    def _gains(self, task: Any, valid: np.ndarray) -> np.ndarray:
        est = task.estimator
        post = est.posterior
        grid = post.grid
        region = task.region
        lines = [task.line_for_candidate(int(k)) for k in valid]
        surf = est.surface.vertices
        if len(surf) > self.screen_points:
            surf = surf[np.linspace(0, len(surf) - 1, self.screen_points).round().astype(int)]
        samples = PosteriorSamples(
            post, self.n_samples, self.rng, n_features=self.n_features, spread=self.spread
        )
        keep = est.config.surface_keep
        interior, contacts = post.interior_points, post.contact_points
        total = np.zeros(len(valid))
        used = 0
        for lo in range(0, self.n_samples, _CHUNK):
            fields = samples.grid(np.arange(lo, min(lo + _CHUNK, self.n_samples)))
            for field in fields.reshape(-1, *grid.shape):
                shape = estimate_surface(
                    field,
                    grid,
                    keep=keep,
                    interior_points=interior,
                    contact_points=contacts,
                    normals="marching_cubes",
                )
                if shape.is_empty or len(shape) < 4:
                    continue
                verts = shape.vertices
                ref = verts[farthest_point_sampling(verts, min(self.screen_points, len(verts)))]
                n_near = min(8, len(ref))
                _, idx = cKDTree(ref).query(surf, k=n_near)
                near = ref[np.reshape(idx, (len(surf), n_near))]
                blocks = []
                for line, result in zip(lines, _touch_sample(field, grid, region, lines)):
                    queued = task.copy(queue_only=True)
                    queued.apply(line, result)
                    blocks.append(queued.estimator.posterior.pending_observations())
                proxy = proxy_chamfer(post, blocks, ref, surf, near, refit=self.refit)
                total += proxy[-1] - proxy[:-1]
                used += 1
        return total / max(used, 1)


def _touch_sample(field: np.ndarray, grid: Any, region: Any, lines: list) -> list[SimpleNamespace]:
    """Noise-free touches along ``lines`` (world) on the zero level set of ``field`` (the grid's
    normalised coordinates, read trilinearly): the first crossing into ``field < 0`` within the
    line's length is a contact, with the field's normalised gradient as its normal; none is a
    miss; a line that starts inside is unreachable (the ray touch's rules)."""
    scale = region.scale
    step = 0.5 * float(np.min(grid.spacing))
    starts = region.to_normalised(np.stack([ln.start for ln in lines]))
    dirs = np.stack([ln.direction for ln in lines])
    lengths = np.array([ln.length for ln in lines]) * scale
    m = int(np.ceil(lengths.max() / step)) + 1
    frac = np.linspace(0.0, 1.0, m)
    t = lengths[:, None] * frac[None, :]  # (L, m)
    pts = starts[:, None, :] + t[:, :, None] * dirs[:, None, :]
    coords = ((pts.reshape(-1, 3) - grid.lo) / grid.spacing).T
    vals = scipy.ndimage.map_coordinates(field, coords, order=1, mode="nearest").reshape(t.shape)
    inside = vals < 0.0
    first = np.where(inside.any(axis=1), inside.argmax(axis=1), -1)
    hit = np.flatnonzero(first > 0)
    j = first[hit]
    f0, f1 = vals[hit, j - 1], vals[hit, j]
    tc = t[hit, j - 1] + f0 / (f0 - f1) * (t[hit, j] - t[hit, j - 1])
    points = starts[hit] + tc[:, None] * dirs[hit]
    normals = np.zeros((len(hit), 3))
    if len(hit):
        c = ((points - grid.lo) / grid.spacing).T
        grads = np.gradient(field, *grid.spacing)
        g = np.stack(
            [scipy.ndimage.map_coordinates(a, c, order=1, mode="nearest") for a in grads], axis=1
        )
        norm = np.linalg.norm(g, axis=1)
        ok = norm > 1e-12
        normals[ok] = g[ok] / norm[ok, None]
        normals[~ok] = -dirs[hit][~ok]
    out = [
        SimpleNamespace(status="miss" if f < 0 else "unreachable", point=None, normal=None)
        for f in first
    ]
    for i, p, n in zip(hit, region.to_world(points), normals, strict=True):
        out[i] = SimpleNamespace(status="contact", point=p, normal=n)
    return out
