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
from tactile_envs.gpis import multi_fidelity_weight
from tactile_envs.threads import blas_limit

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
    """

    name = "greedy_oracle"

    def __init__(
        self,
        env: Any,
        seed: int | None = None,
        *,
        metric: str = "chamfer_norm",
        max_evaluations: int | None = 32,
    ) -> None:
        base = env.unwrapped
        super().__init__(env.action_space, seed)
        self.env = base
        self.metric = metric
        self.max_evaluations = max_evaluations

    @classmethod
    def for_env(cls, env: Any, seed: int | None = None, **kwargs: Any) -> GreedyOracle:
        return cls(env, seed, **kwargs)

    def lookahead(self, k: int) -> float:
        """The ``metric`` after touching candidate ``k`` (the env's episode is not changed)."""
        task = self.env.task
        line = task.line_for_candidate(k)
        after = task.copy()
        after.apply(line, self.env.simulate_touch(line))
        return float(after.metrics[self.metric])

    def act(self, obs: dict[str, np.ndarray]) -> Any:
        valid = np.flatnonzero(self.env.task.candidates.mask.astype(bool))
        if len(valid) == 0:
            valid = np.arange(len(self.env.task.candidates))
        if self.max_evaluations is not None and len(valid) > self.max_evaluations:
            valid = valid[:: int(np.ceil(len(valid) / self.max_evaluations))]
        # The env's BLAS thread limit holds for the look-ahead too: it makes many small
        # factorisations, which a threaded BLAS slows down ~10x on a busy machine.
        with blas_limit(getattr(self.env, "blas_threads", None)):
            errors = [self.lookahead(int(k)) for k in valid]
        return self._action(obs, int(valid[int(np.argmin(errors))]))

    def choose(self, **_: Any) -> int:  # pragma: no cover - act() is overridden
        raise NotImplementedError("GreedyOracle needs the env; use act(obs)")
