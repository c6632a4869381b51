"""Network architectures for learned touch selection on ``TactileExploration-v0``.

The candidate action (``Discrete(K)``) indexes a *set*: the K candidate touch points that the env
samples on the estimated surface (the zero level set of the GPIS posterior mean, Eq. 3.9), each
with its features (position, outward normal, posterior variance Eq. 3.8, MI gain phi Eq. 3.14,
surface variation gamma Eq. 3.18). The thesis's sampler (Table 3.2) is itself a *shared per-point
score* ``T = alpha Phi + (1 - alpha) Gamma`` (Eq. 3.21) maximised over the set, with a global
weight alpha that depends on the whole posterior (Eq. 3.22). The learned architecture keeps that
structure and makes the score a network:

* every candidate ``k`` gets an embedding ``h_k = phi(x_k)`` from one shared MLP over its
  features ``x_k`` (the 9 env columns, the set-normalised variance/MI/gamma ``Phi``/``Gamma`` of
  Eq. 3.19/3.20, and the distance to the nearest touch so far);
* a global context ``c`` (the role alpha plays in Eq. 3.21) pools the set (masked mean and max
  of ``h_k``, a Deep Sets summary), the posterior grids (mean and variance, average-pooled to
  ``pool^3`` cells or a small 3-D CNN) and the scalars nu (mean predicted variance, Eq. 3.22),
  the inside fraction and ``touch_count``;
* the logit of candidate ``k`` is ``s_k = rho([h_k, c])``, one shared MLP again.

Why this and not SB3's default ``MultiInputPolicy`` (flatten everything, then an MLP to K
logits): (1) the result does not depend on the order of the candidates, i.e. permuting the
candidates permutes the logits (*permutation equivariance*) and leaves the value unchanged
(*invariance*), so nothing is learned about an index that carries no meaning; (2) the number of
weights does not grow with K, and one network serves any K and any grid size R (pooling is
adaptive), so a model trained at K=32, R=16 can be run at K=64, R=24; (3) candidates that are the
same point get the same score (the env pads a short list by repeating candidates).

Masking: with ``mask_invalid=True`` (the default) the logits of candidates whose
``candidate_mask`` is 0 are set to ``-1e8`` inside the network (the value sb3-contrib's
``MaskablePPO`` uses), so plain SB3 ``PPO`` never samples them and no extra dependency is needed;
``MaskablePPO`` with ``env.action_masks()`` also works (it masks a second time, harmlessly). For
``DQN`` the Q-values must stay finite for the TD targets, so :class:`CandidateDQNPolicy` builds
its extractor with ``mask_invalid=False`` and masks only when choosing the greedy action (padded
candidates repeat valid ones and get identical Q-values, so the TD target max is unaffected).

Classes:

* :class:`CandidateSetExtractor`: the SB3 features extractor; features = ``[s_1..s_K, c]``
  (``include_scores=True``) or ``c`` only (for the ``point`` action, where the set summary is a
  permutation-invariant input to an ordinary MLP head, e.g. SAC or PPO ``MultiInputPolicy``);
* :class:`CandidateActorCriticPolicy` (PPO/A2C), :class:`MaskableCandidateActorCriticPolicy`
  (sb3-contrib ``MaskablePPO``), :class:`CandidateDQNPolicy` (DQN): the logits (Q-values) are
  the scores ``s_k`` themselves and the value head reads ``c`` only.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.dqn.policies import DQNPolicy, QNetwork
from torch import nn

from tactile_envs.exploration import CANDIDATE_FEATURES, FEATURE_INDEX

__all__ = [
    "MASK_LOGIT",
    "CandidateActorCriticPolicy",
    "CandidateDQNPolicy",
    "CandidateSetExtractor",
    "MaskableCandidateActorCriticPolicy",
    "POLICY_CLASSES",
    "candidate_logits",
]

#: Logit given to masked candidates (sb3-contrib's ``MaskableCategorical`` uses the same value).
MASK_LOGIT = -1e8
_REQUIRED_KEYS = ("mean", "variance", "touches", "touch_count", "candidates", "candidate_mask")
_N_ENV_FEATURES = len(CANDIDATE_FEATURES)  # columns of obs["candidates"]
_SCORE_COLUMNS = tuple(FEATURE_INDEX[n] for n in ("variance", "mi_gain", "surface_variation"))
_POSITION = slice(FEATURE_INDEX["x"], FEATURE_INDEX["z"] + 1)
_N_DERIVED = 4  # Phi-style normalised variance, MI, gamma (Eq. 3.19/3.20), distance to touches
_N_GLOBAL_SCALARS = 3  # nu, inside fraction, touch_count / touch_scale


def _mlp(sizes: list[int], activation: type[nn.Module], final_activation: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or final_activation:
            layers.append(activation())
    return nn.Sequential(*layers)


def _masked_minmax(x: th.Tensor, mask: th.Tensor) -> th.Tensor:
    """Min-max normalisation over the valid set (Eq. 3.19/3.20); 0 where the range is empty."""
    big = th.finfo(x.dtype).max
    lo = th.where(mask, x, th.full_like(x, big)).amin(dim=1, keepdim=True)
    hi = th.where(mask, x, th.full_like(x, -big)).amax(dim=1, keepdim=True)
    rng = hi - lo
    out = (x - lo) / th.where(rng > 1e-12, rng, th.ones_like(rng))
    return th.where(mask & (rng > 1e-12), out, th.zeros_like(out))


class CandidateSetExtractor(BaseFeaturesExtractor):
    """Permutation-equivariant candidate scorer with a global context (see the module docstring).

    Parameters
    ----------
    observation_space:
        The ``Dict`` observation space of ``TactileExploration-v0`` (any K and R).
    hidden:
        Width of the per-candidate MLPs ``phi`` and ``rho``.
    context_dim:
        Size of the global context ``c``.
    grid:
        ``"pool"``: mean and variance grids average-pooled to ``pool^3`` cells, then a linear
        layer (cheap, R-independent); ``"cnn"``: a two-layer strided 3-D CNN, then adaptive
        pooling to ``pool^3``; ``"none"``: only the scalar grid statistics.
    pool:
        Cells per axis of the pooled grid.
    include_scores:
        Output ``[s_1..s_K, c]`` (``K + context_dim`` features, for the candidate policies) or
        only ``c`` (``context_dim``; invariant features for the ``point`` action).
    mask_invalid:
        Set the scores of candidates with ``candidate_mask == 0`` to :data:`MASK_LOGIT`.
    activation:
        ``"relu"``, ``"tanh"`` or ``"elu"``.
    touch_scale:
        ``touch_count`` is divided by this constant (not by the env's N = initial + budget), so
        the context means the same under any ``touch_budget``.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        *,
        hidden: int = 64,
        context_dim: int = 64,
        grid: Literal["pool", "cnn", "none"] = "pool",
        pool: int = 4,
        include_scores: bool = True,
        mask_invalid: bool = True,
        activation: str = "relu",
        touch_scale: float = 50.0,
    ) -> None:
        if not isinstance(observation_space, spaces.Dict):
            raise TypeError(
                f"observation_space must be a gymnasium Dict space, got {type(observation_space)}"
            )
        missing = [k for k in _REQUIRED_KEYS if k not in observation_space.spaces]
        if missing:
            raise ValueError(
                f"observation_space lacks key(s) {missing}; CandidateSetExtractor needs "
                f"{list(_REQUIRED_KEYS)} (TactileExploration-v0 observations)"
            )
        cand_shape = observation_space["candidates"].shape
        if len(cand_shape) != 2 or cand_shape[1] != _N_ENV_FEATURES:
            raise ValueError(
                f"obs['candidates'] must have shape (K, {_N_ENV_FEATURES}), got {cand_shape}"
            )
        for name, value, lo in (("hidden", hidden, 1), ("context_dim", context_dim, 1)):
            if isinstance(value, bool) or not isinstance(value, int) or value < lo:
                raise ValueError(f"{name} must be an integer >= {lo}, got {value!r}")
        if isinstance(pool, bool) or not isinstance(pool, int) or pool < 1:
            raise ValueError(f"pool must be an integer >= 1, got {pool!r}")
        if grid not in ("pool", "cnn", "none"):
            raise ValueError(f"grid must be 'pool', 'cnn' or 'none', got {grid!r}")
        activations = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}
        if activation not in activations:
            raise ValueError(f"activation must be one of {sorted(activations)}, got {activation!r}")
        k = int(cand_shape[0])
        self.n_candidates = k
        self.include_scores = bool(include_scores)
        super().__init__(observation_space, (k if include_scores else 0) + context_dim)
        act = activations[activation]
        self.mask_invalid = bool(mask_invalid)
        self.grid_mode = grid
        if not np.isfinite(touch_scale) or touch_scale <= 0:
            raise ValueError(f"touch_scale must be a finite number > 0, got {touch_scale!r}")
        self.touch_scale = float(touch_scale)
        self.sigma0_sq = float(np.max(observation_space["variance"].high))

        self.phi = _mlp([_N_ENV_FEATURES + _N_DERIVED, hidden, hidden], act, True)
        if grid == "pool":
            self.grid_net: nn.Module = nn.Sequential(
                nn.AdaptiveAvgPool3d(pool), nn.Flatten(), nn.Linear(2 * pool**3, hidden), act()
            )
            grid_dim = hidden
        elif grid == "cnn":
            self.grid_net = nn.Sequential(
                nn.Conv3d(2, 8, 3, stride=2, padding=1),
                act(),
                nn.Conv3d(8, 16, 3, stride=2, padding=1),
                act(),
                nn.AdaptiveAvgPool3d(pool),
                nn.Flatten(),
                nn.Linear(16 * pool**3, hidden),
                act(),
            )
            grid_dim = hidden
        else:
            self.grid_net = nn.Identity()
            grid_dim = 0
        self._grid_dim = grid_dim
        self.context = _mlp([2 * hidden + grid_dim + _N_GLOBAL_SCALARS, context_dim], act, True)
        self.rho = _mlp([hidden + context_dim, hidden, 1], act, False)

    # ------------------------------------------------------------------ pieces
    def candidate_inputs(self, obs: dict[str, th.Tensor]) -> tuple[th.Tensor, th.Tensor]:
        """Per-candidate inputs ``x_k`` (B, K, 13) and the boolean mask (B, K)."""
        cand = obs["candidates"].float()
        mask = obs["candidate_mask"].float() > 0.5
        # A set with no valid entry (never produced by the env) is treated as all valid.
        mask = mask | ~mask.any(dim=1, keepdim=True)
        norm = [_masked_minmax(cand[..., j], mask) for j in _SCORE_COLUMNS]
        touches = obs["touches"].float()
        count = obs["touch_count"].float().reshape(-1, 1)
        n = touches.shape[1]
        valid_t = th.arange(n, device=touches.device).reshape(1, n) < count  # (B, N)
        d = th.cdist(cand[..., _POSITION], touches)  # (B, K, N)
        d = th.where(valid_t[:, None, :], d, th.full_like(d, 4.0))
        nearest = d.amin(dim=2).clamp(max=4.0) if n else th.full_like(cand[..., 0], 4.0)
        x = th.cat([cand, th.stack([*norm, nearest], dim=-1)], dim=-1)
        return x, mask

    def global_context(self, obs: dict[str, th.Tensor], h: th.Tensor, mask: th.Tensor) -> th.Tensor:
        """The context ``c``: pooled candidate embeddings, pooled grids and global scalars."""
        m = mask.unsqueeze(-1).float()
        mean_pool = (h * m).sum(1) / m.sum(1).clamp(min=1.0)
        max_pool = th.where(mask.unsqueeze(-1), h, th.full_like(h, -1e4)).amax(dim=1)
        mean = obs["mean"].float()
        var = obs["variance"].float()
        b = mean.shape[0]
        nu = var.reshape(b, -1).mean(1, keepdim=True) / self.sigma0_sq
        inside = (mean < 0).float().reshape(b, -1).mean(1, keepdim=True)
        count = obs["touch_count"].float().reshape(b, 1) / self.touch_scale
        parts = [mean_pool, max_pool]
        if self._grid_dim:
            grids = th.stack([th.tanh(mean), var / self.sigma0_sq], dim=1)  # (B, 2, R, R, R)
            parts.append(self.grid_net(grids))
        parts += [nu, inside, count]
        return self.context(th.cat(parts, dim=1))

    def scores_and_context(self, obs: dict[str, th.Tensor]) -> tuple[th.Tensor, th.Tensor]:
        """Logits ``s`` (B, K) of the candidates (masked when ``mask_invalid``) and ``c``."""
        x, mask = self.candidate_inputs(obs)
        h = self.phi(x)
        c = self.global_context(obs, h, mask)
        cb = c.unsqueeze(1).expand(-1, h.shape[1], -1)
        s = self.rho(th.cat([h, cb], dim=-1)).squeeze(-1)
        if self.mask_invalid:
            s = th.where(mask, s, th.full_like(s, MASK_LOGIT))
        return s, c

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        s, c = self.scores_and_context(observations)
        return th.cat([s, c], dim=1) if self.include_scores else c

    @property
    def score_layer(self) -> nn.Linear:
        """The last linear layer of ``rho`` (re-initialised small, like SB3's action head)."""
        return self.rho[-1]


# ---------------------------------------------------------------------- policies
class _SplitLatent(nn.Module):
    """SB3 ``mlp_extractor`` stand-in: actor latent = the K scores, critic latent = MLP(c)."""

    def __init__(self, k: int, context_dim: int, vf_arch: list[int], activation: type[nn.Module]):
        super().__init__()
        self.k = k
        self.latent_dim_pi = k
        self.value_mlp = _mlp([context_dim, *vf_arch], activation, True) if vf_arch else None
        self.latent_dim_vf = vf_arch[-1] if vf_arch else context_dim

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        return features[:, : self.k]

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        c = features[:, self.k :]
        return c if self.value_mlp is None else self.value_mlp(c)

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)


def _candidate_policy_kwargs(observation_space: spaces.Space, kwargs: dict[str, Any]) -> None:
    kwargs.setdefault("features_extractor_class", CandidateSetExtractor)
    fe_kwargs = dict(kwargs.get("features_extractor_kwargs") or {})
    if fe_kwargs.get("include_scores") is False:
        raise ValueError("candidate policies need include_scores=True in features_extractor_kwargs")
    kwargs["features_extractor_kwargs"] = fe_kwargs
    kwargs.setdefault("share_features_extractor", True)
    if not kwargs["share_features_extractor"]:
        raise ValueError("candidate policies need share_features_extractor=True")


class _CandidateActorCriticMixin:
    """Shared construction and ``_build``: logits = the extractor's scores, value head on ``c``."""

    vf_arch: list[int]

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Any,
        *args: Any,
        vf_arch: list[int] | None = None,
        **kwargs: Any,
    ) -> None:
        if not isinstance(action_space, spaces.Discrete):
            raise ValueError(
                f"{type(self).__name__} needs a Discrete(K) action space (action_type="
                f"'candidate'), got {action_space}"
            )
        self.vf_arch = list(vf_arch) if vf_arch is not None else [64]
        _candidate_policy_kwargs(observation_space, kwargs)
        super().__init__(observation_space, action_space, lr_schedule, *args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["vf_arch"] = self.vf_arch
        return data

    def _build_mlp_extractor(self) -> None:  # type: ignore[override]
        fe = self.features_extractor
        if not isinstance(fe, CandidateSetExtractor):
            raise TypeError(
                f"{type(self).__name__} needs a CandidateSetExtractor, got {type(fe).__name__}"
            )
        self.mlp_extractor = _SplitLatent(
            fe.n_candidates, fe.features_dim - fe.n_candidates, self.vf_arch, self.activation_fn
        )

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)  # type: ignore[misc]
        self.action_net = nn.Identity()
        # Small initial logits (SB3's action-head gain 0.01): a near-uniform first policy.
        layer = self.features_extractor.score_layer
        nn.init.orthogonal_(layer.weight, gain=0.01)
        nn.init.zeros_(layer.bias)
        self.optimizer = self.optimizer_class(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )


class CandidateActorCriticPolicy(_CandidateActorCriticMixin, ActorCriticPolicy):
    """PPO/A2C policy whose logits are the permutation-equivariant candidate scores.

    ``vf_arch`` is the critic MLP on the context ``c`` (the actor has no MLP of its own: the
    scorer is the actor). Other arguments as SB3's ``ActorCriticPolicy``; ``net_arch`` is unused.
    """


try:  # sb3-contrib is optional (MaskablePPO)
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
except ImportError:  # pragma: no cover - exercised only without sb3-contrib
    MaskableActorCriticPolicy = None  # type: ignore[assignment, misc]

if MaskableActorCriticPolicy is not None:

    class MaskableCandidateActorCriticPolicy(_CandidateActorCriticMixin, MaskableActorCriticPolicy):
        """The same scorer for sb3-contrib's ``MaskablePPO`` (masks via ``env.action_masks()``)."""

else:  # pragma: no cover
    MaskableCandidateActorCriticPolicy = None  # type: ignore[assignment, misc]


class _ScoresHead(nn.Module):
    def __init__(self, k: int) -> None:
        super().__init__()
        self.k = k

    def forward(self, features: th.Tensor) -> th.Tensor:
        return features[:, : self.k]


class CandidateQNetwork(QNetwork):
    """Q-network whose Q-values are the candidate scores; the greedy action respects the mask."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        fe = self.features_extractor
        if not isinstance(fe, CandidateSetExtractor):
            raise TypeError(f"CandidateQNetwork needs a CandidateSetExtractor, got {type(fe)}")
        self.q_net = _ScoresHead(fe.n_candidates)

    def _predict(self, observation: Any, deterministic: bool = True) -> th.Tensor:
        q = self(observation)
        mask = observation["candidate_mask"].float() > 0.5
        mask = mask | ~mask.any(dim=1, keepdim=True)
        return th.where(mask, q, th.full_like(q, -th.inf)).argmax(dim=1).reshape(-1)


class CandidateDQNPolicy(DQNPolicy):
    """DQN policy over the candidate scores (extractor built with ``mask_invalid=False``)."""

    def __init__(
        self, observation_space: spaces.Space, action_space: spaces.Space, *args: Any, **kw: Any
    ) -> None:
        if not isinstance(action_space, spaces.Discrete):
            raise ValueError(
                f"CandidateDQNPolicy needs a Discrete(K) action space, got {action_space}"
            )
        kw.setdefault("features_extractor_class", CandidateSetExtractor)
        fe_kwargs = dict(kw.get("features_extractor_kwargs") or {})
        if fe_kwargs.get("mask_invalid"):
            raise ValueError("CandidateDQNPolicy needs mask_invalid=False (finite TD targets)")
        fe_kwargs["mask_invalid"] = False
        kw["features_extractor_kwargs"] = fe_kwargs
        kw.setdefault("net_arch", [])
        super().__init__(observation_space, action_space, *args, **kw)

    def make_q_net(self) -> CandidateQNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return CandidateQNetwork(**net_args).to(self.device)


#: The policy classes by name (hyperparameter files name them by module path:
#: ``policy: policies.extractors.CandidateActorCriticPolicy``).
POLICY_CLASSES: dict[str, Any] = {
    "CandidateActorCriticPolicy": CandidateActorCriticPolicy,
    "MaskableCandidateActorCriticPolicy": MaskableCandidateActorCriticPolicy,
    "CandidateDQNPolicy": CandidateDQNPolicy,
}


def candidate_logits(policy: Any, obs: dict[str, np.ndarray] | dict[str, th.Tensor]) -> th.Tensor:
    """Candidate logits (or Q-values) of an SB3 policy built on :class:`CandidateSetExtractor`.

    Works for any K and R (the scorer is size-agnostic); ``obs`` is one observation or a batch.
    """
    fe = policy.q_net.features_extractor if hasattr(policy, "q_net") else policy.features_extractor
    if not isinstance(fe, CandidateSetExtractor):
        raise TypeError(f"policy has no CandidateSetExtractor (found {type(fe).__name__})")
    t = {}
    for key in _REQUIRED_KEYS:
        t[key] = th.as_tensor(np.asarray(obs[key]), dtype=th.float32, device=policy.device)
    if t["candidates"].ndim == 2:
        t = {k: v.unsqueeze(0) for k, v in t.items()}
    with th.no_grad():
        s, _ = fe.scores_and_context(t)
    return s
