"""Touch-selection policies for ``TactileExploration-v0`` (thesis Chapter 3) and baselines.

Every policy works two ways:

* on an environment's observation, ``policy.act(obs) -> action`` (candidate index for
  ``action_type="candidate"``, the candidate's normalised position for ``"point"``), using the
  K candidates and their features (posterior variance, MI gain, surface variation) that the env
  puts in ``obs["candidates"]``;
* on a GPIS state directly, ``policy.select(estimator, points) -> index`` with any candidate set,
  e.g. every estimated-surface point as the thesis does (Table 3.1/3.2, "for all x in X_o_hat").

The env path therefore uses the env's K farthest-point-sampled candidates, the direct path the
candidates you pass (:func:`thesis_candidates` gives all estimated-surface points, optionally
thinned by farthest-point sampling to bound the O(m^3) MI denominators).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from gymnasium import spaces

from tactile_envs.estimation import ShapeEstimator, farthest_point_sampling
from tactile_envs.exploration import (
    DEFAULT_PHI_MIN,
    FEATURE_INDEX,
    feature_column,
    multi_fidelity_objective,
)
from tactile_envs.gpis import multi_fidelity_weight, surface_error
from tactile_envs.threads import blas_limit
from tactile_envs.validation import positive_float, positive_int

from .screening import proxy_chamfer

__all__ = [
    "GreedyOracle",
    "MaxVariance",
    "MultiFidelity",
    "MutualInformation",
    "Policy",
    "RandomTouch",
    "thesis_candidates",
]

_POSITION = slice(FEATURE_INDEX["x"], FEATURE_INDEX["z"] + 1)


def thesis_candidates(
    estimator: ShapeEstimator, max_points: int | None = 1000
) -> tuple[np.ndarray, np.ndarray]:
    """All estimated-surface points (Eq. 3.9) and their outward normals, in world coordinates.

    With ``max_points`` the set is thinned by farthest-point sampling (deterministic), which keeps
    the surface covered while bounding the cost of the MI denominators; ``None`` keeps every point.
    """
    pts, normals = estimator.surface_points, estimator.surface_normals
    if max_points is not None and len(pts) > max_points:
        idx = farthest_point_sampling(pts, max_points)
        pts, normals = pts[idx], normals[idx]
    return pts, normals


class Policy(ABC):
    """Base class: pick the next touch from candidate scores.

    Parameters
    ----------
    action_space:
        The env's action space; a ``Box`` makes :meth:`act` return the chosen candidate's
        normalised position (``action_type="point"``), anything else (or ``None``) an index.
    seed:
        Seed of the policy's own generator (used by random choices and tie-breaking only).
    """

    name = "policy"

    def __init__(self, action_space: spaces.Space | None = None, seed: int | None = None) -> None:
        self.action_space = action_space
        self.rng = np.random.default_rng(seed)

    @classmethod
    def for_env(cls, env: Any, seed: int | None = None, **kwargs: Any) -> Policy:
        """A policy matching ``env``'s action space."""
        return cls(action_space=env.action_space, seed=seed, **kwargs)

    def reset(self, seed: int | None = None) -> None:
        """Re-seed the policy's generator (call at each episode start for reproducible runs)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    # -- the two entry points -------------------------------------------------------------
    def act(self, obs: dict[str, np.ndarray]) -> Any:
        """The action for an env observation."""
        cand = np.asarray(obs["candidates"], dtype=np.float64)
        mask = np.asarray(obs["candidate_mask"]).astype(bool)
        if not mask.any():
            mask = np.ones(len(cand), dtype=bool)
        nu = float(np.mean(obs["variance"]))
        scores = {n: feature_column(cand, n) for n in ("variance", "mi_gain", "surface_variation")}
        return self._action(obs, self.choose(**scores, valid=mask, nu=nu))

    def _action(self, obs: dict[str, np.ndarray], k: int) -> Any:
        """Candidate ``k`` as an action of :attr:`action_space` (its position for a Box)."""
        if isinstance(self.action_space, spaces.Box):
            cand = np.asarray(obs["candidates"], dtype=np.float64)
            return np.clip(cand[k, _POSITION], -1.0, 1.0).astype(np.float32)
        return int(k)

    def select(self, estimator: ShapeEstimator, points: np.ndarray | None = None) -> int:
        """Index into ``points`` (world; default :func:`thesis_candidates`) of the next touch."""
        if points is None:
            points, _ = thesis_candidates(estimator)
        feats = estimator.candidate_features(points)
        return self.choose(
            variance=feats["variance"],
            mi_gain=feats["mi_gain"],
            surface_variation=feats["surface_variation"],
            valid=np.ones(len(points), dtype=bool),
            nu=estimator.mean_variance(),
        )

    @abstractmethod
    def choose(
        self,
        *,
        variance: np.ndarray,
        mi_gain: np.ndarray,
        surface_variation: np.ndarray,
        valid: np.ndarray,
        nu: float,
    ) -> int:
        """Index of the chosen candidate among those with ``valid`` True."""

    def __call__(self, task: Any) -> int:
        """Index of the next touch among an :class:`~tactile_envs.exploration.ExplorationTask`'s
        candidates: any policy is a ``touch_policy`` of :mod:`tactile_envs.perception`."""
        cand = task.candidates
        mask = cand.mask.astype(bool)
        if not mask.any():
            mask = np.ones(len(mask), dtype=bool)
        return self.choose(
            variance=cand.column("variance"),
            mi_gain=cand.column("mi_gain"),
            surface_variation=cand.column("surface_variation"),
            valid=mask,
            nu=task.estimator.mean_variance(),
        )

    def _argmax(self, score: np.ndarray, valid: np.ndarray) -> int:
        s = np.where(valid, score, -np.inf)
        best = np.flatnonzero(s == s.max())
        return int(best[0]) if len(best) == 1 else int(self.rng.choice(best))

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class RandomTouch(Policy):
    """Uniformly random valid candidate: the baseline every criterion must beat."""

    name = "random"

    def choose(self, *, valid: np.ndarray, **_: Any) -> int:
        return int(self.rng.choice(np.flatnonzero(valid)))


class MaxVariance(Policy):
    """Highest posterior variance (Eq. 3.8): the "most uncertain point" criterion of the prior
    work that the thesis argues against (Section 3.5.1: it favours the region's borders)."""

    name = "max_variance"

    def choose(self, *, variance: np.ndarray, valid: np.ndarray, **_: Any) -> int:
        return self._argmax(variance, valid)


class MutualInformation(Policy):
    """Greedy mutual-information gain (Table 3.1): ``argmax phi`` of Eq. (3.13)/(3.14)."""

    name = "mutual_information"

    def choose(self, *, mi_gain: np.ndarray, valid: np.ndarray, **_: Any) -> int:
        return self._argmax(mi_gain, valid)


class MultiFidelity(Policy):
    """The thesis's multi-fidelity sampler (Table 3.2).

    ``Phi`` and ``Gamma`` are the min-max normalised MI gain and surface variation (Eq. 3.19,
    3.20) over the valid candidates, ``T = alpha Phi + (1 - alpha) Gamma`` (Eq. 3.21) with
    ``alpha = log(sqrt(nu) + 1) / log 2`` (Eq. 3.22, nu normalised by ``sigma_0^2``), and the
    next touch maximises ``T`` subject to ``Phi >= phi_min`` (Eq. 3.23, ``phi_min = 0.5``).

    Parameters
    ----------
    phi_min:
        The exploration constraint of Eq. (3.23).
    sigma_0:
        Signal standard deviation of the GPIS kernel (to normalise nu).
    alpha:
        Fixed weight instead of Eq. (3.22) (``None``: adaptive, the thesis).
    """

    name = "multi_fidelity"

    def __init__(
        self,
        action_space: spaces.Space | None = None,
        seed: int | None = None,
        *,
        phi_min: float = DEFAULT_PHI_MIN,
        sigma_0: float = 1.0,
        alpha: float | None = None,
    ) -> None:
        super().__init__(action_space, seed)
        if not 0.0 <= float(phi_min) <= 1.0:
            raise ValueError(f"phi_min must be in [0, 1], got {phi_min!r}")
        if alpha is not None and not 0.0 <= float(alpha) <= 1.0:
            raise ValueError(f"alpha must be None or in [0, 1], got {alpha!r}")
        self.phi_min = float(phi_min)
        self.sigma_0 = float(sigma_0)
        self.alpha = alpha
        self.last_alpha: float | None = None

    def weight(self, nu: float) -> float:
        """alpha of Eq. (3.22) for the mean predicted variance ``nu`` (or the fixed value)."""
        if self.alpha is not None:
            return float(self.alpha)
        return multi_fidelity_weight(nu, self.sigma_0)

    def objective(
        self, mi_gain: np.ndarray, surface_variation: np.ndarray, valid: np.ndarray, nu: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(T, Phi)`` of Eq. (3.21)/(3.19) over the candidates (entries not ``valid`` are 0)."""
        a = self.weight(nu)
        self.last_alpha = a
        return multi_fidelity_objective(mi_gain, surface_variation, valid, a)

    def choose(
        self,
        *,
        mi_gain: np.ndarray,
        surface_variation: np.ndarray,
        valid: np.ndarray,
        nu: float,
        **_: Any,
    ) -> int:
        t, phi = self.objective(mi_gain, surface_variation, valid, nu)
        return self._argmax(t, valid & (phi >= self.phi_min - 1e-12))

    def __repr__(self) -> str:
        return f"MultiFidelity(phi_min={self.phi_min}, alpha={self.alpha})"


class GreedyOracle(Policy):
    """One-step look-ahead on the ground truth: the touch whose outcome most lowers the error.

    For every valid candidate the touch is simulated (a noise-free ray touch, no state change),
    applied to a copy of the episode (``task.copy().apply(line, result)``, the env's own rule for
    contacts, repeats and misses) and the resulting ``metric`` is computed against the true
    surface. An upper bound in the sense of Active-3D-Vision-and-Touch's greedy oracle; it needs
    the env (``env.unwrapped`` of a :class:`~tactile_envs.envs.TactileExplorationEnv`), and
    costs one posterior copy + surface extraction per evaluated candidate. ``max_evaluations``
    thins the candidates by taking every j-th one.

    ``shortlist=s`` (fast look-ahead) first screens every candidate without any grid work: the
    evidence each touch would add (the same :meth:`~tactile_envs.exploration.ExplorationTask.apply`
    rule, queued on an O(1) copy) conditions all fantasised posteriors at once at a few hundred
    points only (:func:`~tactile_envs.gpis.fantasy_predict`, each with its sphere refit), and a
    proxy of the Chamfer distance ranks them (:meth:`screen`):

    * reference -> estimate: ``|mu_b(x)| / |grad mu_b(x)|``, the first-order distance of each of
      ``screen_points`` fixed reference points to the fantasised zero level set;
    * estimate -> reference: ``screen_points`` current estimated-surface points moved by one
      Newton step for the change of the mean (``-(mu_b - mu) grad mu_b / |grad mu_b|^2``), their
      distance to the nearest of the 8 reference points nearest them before the move (measured:
      this term ranks the candidates far better than the distance to the one point nearest
      before the move).

    Only the ``s`` best by that proxy are evaluated exactly (the slow path above), so the choice
    is the exact one whenever the true best candidate makes the shortlist. ``shortlist_margin=t``
    makes the shortlist adaptive: the candidates whose proxy is within ``t (median - best)`` of
    the best one, at most ``shortlist`` (a clear winner is evaluated alone, a close race in full).
    ``None`` (the default) evaluates every candidate exactly, the old behaviour.

    Measured (``scripts/bench_env.py --oracle-agreement 5 --oracle-seeds 0 1 2 3``, R = 32,
    K = 128, 32 evaluated candidates, 20 states per object): the exact best (or one of equal
    error) is kept by a shortlist of 2 / 3 / 4 in 95 / 100 / 100% of the duck's states, 100% of
    the teapot's from 2, 80 / 100% of the sphere's, but only 80 / 85 / 90% of the torus's (8:
    100%). On a 2-core machine a screen costs about 1.5 exact look-aheads, so ``shortlist=2`` is
    about 10x faster than the exact oracle and ``shortlist=3`` about 7.5x.
    """

    name = "greedy_oracle"

    def __init__(
        self,
        env: Any,
        seed: int | None = None,
        *,
        metric: str = "chamfer_norm",
        max_evaluations: int | None = 32,
        shortlist: int | None = None,
        shortlist_margin: float | None = None,
        screen_points: int = 256,
    ) -> None:
        base = env.unwrapped
        super().__init__(env.action_space, seed)
        self.env = base
        self.metric = metric
        self.max_evaluations = max_evaluations
        self.shortlist = None if shortlist is None else positive_int(shortlist, "shortlist")
        if shortlist_margin is not None:
            if self.shortlist is None:
                raise ValueError("shortlist_margin needs a shortlist (its largest size)")
            shortlist_margin = positive_float(shortlist_margin, "shortlist_margin")
        self.shortlist_margin = shortlist_margin
        self.screen_points = positive_int(screen_points, "screen_points", minimum=4)
        self._screen_reference: tuple[int, np.ndarray] | None = None

    @classmethod
    def for_env(cls, env: Any, seed: int | None = None, **kwargs: Any) -> GreedyOracle:
        return cls(env, seed, **kwargs)

    def lookahead(self, k: int) -> float:
        """The ``metric`` after touching candidate ``k`` (the env's episode is not changed; an
        estimate that loses its surface counts as one bounding-box diagonal, ``surface_error``)."""
        task = self.env.task
        line = task.line_for_candidate(k)
        after = task.copy()
        after.apply(line, self.env.simulate_touch(line))
        # The metrics read only the surface's vertices: skip the analytic normals.
        est = after.estimator
        est.config = est.config.replace(surface_normals="marching_cubes")
        return surface_error(after.metrics, self.metric)

    def screen(self, candidates: np.ndarray) -> np.ndarray:
        """The proxy Chamfer distance (normalised units) after touching each of ``candidates``.

        Lower is better; only its order is used. See the class docstring for the two terms.
        """
        task = self.env.task
        est = task.estimator
        region = task.region
        blocks = []
        for k in candidates:
            line = task.line_for_candidate(int(k))
            queued = task.copy(queue_only=True)
            queued.apply(line, self.env.simulate_touch(line))
            blocks.append(queued.estimator.posterior.pending_observations())
        ref = region.to_normalised(self._reference_sample(task))
        surf = est.surface_points  # no surface yet: the reference term alone ranks them
        if len(surf) > self.screen_points:
            surf = surf[np.linspace(0, len(surf) - 1, self.screen_points).round().astype(int)]
        n_near = min(8, len(task.reference.points))
        _, idx = task.reference.tree.query(surf, k=n_near)
        near = region.to_normalised(task.reference.points[np.reshape(idx, (len(surf), n_near))])
        return proxy_chamfer(est.posterior, blocks, ref, region.to_normalised(surf), near)[:-1]

    def shortlist_size(self, proxy: np.ndarray) -> int:
        """How many of the best-screened candidates to evaluate exactly: ``shortlist``, or with
        ``shortlist_margin = t`` those whose proxy is within ``t (median - best)`` of the best
        proxy (at least 1, at most ``shortlist``)."""
        if self.shortlist_margin is None:
            return int(self.shortlist)
        p = np.sort(np.asarray(proxy, dtype=np.float64))
        spread = p[len(p) // 2] - p[0]
        within = int(np.count_nonzero(p - p[0] <= self.shortlist_margin * spread))
        return int(np.clip(within, 1, self.shortlist))

    def _reference_sample(self, task: Any) -> np.ndarray:
        """``screen_points`` reference points spread by farthest-point sampling (per episode)."""
        ref = task.reference.points
        key = id(task.reference)
        if self._screen_reference is None or self._screen_reference[0] != key:
            idx = farthest_point_sampling(ref, min(self.screen_points, len(ref)))
            self._screen_reference = (key, ref[idx])
        return self._screen_reference[1]

    def evaluated_candidates(self) -> np.ndarray:
        """Indices of the candidates a decision considers: the valid ones, every j-th of them
        when there are more than ``max_evaluations``."""
        valid = np.flatnonzero(self.env.task.candidates.mask.astype(bool))
        if len(valid) == 0:
            valid = np.arange(len(self.env.task.candidates))
        if self.max_evaluations is not None and len(valid) > self.max_evaluations:
            valid = valid[:: int(np.ceil(len(valid) / self.max_evaluations))]
        return valid

    def candidate_gains(self) -> np.ndarray:
        """The exact one-step gain ``e_0 - e_k`` of the ``metric`` for every candidate ``k``
        (``K`` values; NaN for candidates :meth:`evaluated_candidates` leaves out).

        Every evaluated candidate is looked ahead exactly (no shortlist): these are the dense
        labels of cost-sensitive imitation (:mod:`policies.imitation`), where the argmax alone
        says little because many touches are nearly as good, or nearly as bad.
        """
        valid = self.evaluated_candidates()
        out = np.full(len(self.env.task.candidates), np.nan)
        e0 = surface_error(self.env.task.metrics, self.metric)
        with blas_limit(getattr(self.env, "blas_threads", None)):
            out[valid] = [e0 - self.lookahead(int(k)) for k in valid]
        return out

    def act(self, obs: dict[str, np.ndarray]) -> Any:
        valid = self.evaluated_candidates()
        # The env's BLAS thread limit holds for the look-ahead too: it makes many small
        # factorisations, which a threaded BLAS slows down ~10x on a busy machine.
        with blas_limit(getattr(self.env, "blas_threads", None)):
            if self.shortlist is not None and self.shortlist < len(valid):
                proxy = self.screen(valid)
                keep = np.sort(np.argsort(proxy, kind="stable")[: self.shortlist_size(proxy)])
                valid = valid[keep]
            errors = [self.lookahead(int(k)) for k in valid]
        return self._action(obs, int(valid[int(np.argmin(errors))]))

    def choose(self, **_: Any) -> int:  # pragma: no cover - act() is overridden
        raise NotImplementedError("GreedyOracle needs the env; use act(obs)")
