"""The candidate-set architecture of policies.extractors: equivariance, invariance, masking."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import DQN, PPO

import tactile_envs  # noqa: F401
from policies.extractors import (
    MASK_LOGIT,
    CandidateActorCriticPolicy,
    CandidateDQNPolicy,
    CandidateSetExtractor,
    candidate_logits,
)
from policies.learned import LearnedPolicy

K, R = 16, 12
SMALL = {"hidden": 16, "context_dim": 16, "pool": 2}


def _space(k: int = K, r: int = R, action_type: str = "candidate") -> gym.Env:
    # Building the env does not reset it (no MuJoCo scene): cheap.
    return gym.make(
        "TactileExploration-v0", object="sphere", R=r, K=k, touch_budget=4, action_type=action_type
    )


def _obs(space: gym.spaces.Dict, seed: int, batch: int = 3) -> dict[str, th.Tensor]:
    rng = np.random.default_rng(seed)
    out = {}
    for key, sub in space.spaces.items():
        if isinstance(sub, gym.spaces.MultiBinary):
            v = rng.integers(0, 2, size=(batch, *sub.shape))
            v[:, 0] = 1
        else:
            v = rng.uniform(sub.low, sub.high, size=(batch, *sub.shape))
        out[key] = th.as_tensor(v, dtype=th.float32)
    out["touch_count"] = th.tensor([[3.0], [6.0], [10.0]][:batch])
    return out


def _permute(obs: dict[str, th.Tensor], perm: np.ndarray) -> dict[str, th.Tensor]:
    out = dict(obs)
    out["candidates"] = obs["candidates"][:, perm]
    out["candidate_mask"] = obs["candidate_mask"][:, perm]
    return out


@pytest.fixture(scope="module")
def env() -> gym.Env:
    return _space()


@pytest.fixture(scope="module")
def ppo(env: gym.Env) -> PPO:
    return PPO(
        CandidateActorCriticPolicy,
        env,
        seed=0,
        n_steps=8,
        batch_size=8,
        policy_kwargs={"features_extractor_kwargs": SMALL, "vf_arch": [16]},
        device="cpu",
    )


@pytest.mark.parametrize("grid", ["pool", "cnn", "none"])
def test_scores_are_permutation_equivariant_and_context_invariant(env: gym.Env, grid: str) -> None:
    th.manual_seed(0)
    fe = CandidateSetExtractor(env.observation_space, grid=grid, **SMALL)
    # Non-trivial weights in the score head (SB3 would initialise it small).
    obs = _obs(env.observation_space, seed=1)
    s, c = fe.scores_and_context(obs)
    for seed in range(3):
        perm = np.random.default_rng(seed).permutation(K)
        s_p, c_p = fe.scores_and_context(_permute(obs, perm))
        np.testing.assert_allclose(s_p.detach(), s[:, perm].detach(), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(c_p.detach(), c.detach(), rtol=1e-5, atol=1e-6)
    # The scores do depend on the features (not a constant that is trivially equivariant).
    valid = obs["candidate_mask"][0] > 0
    assert float(s[0][valid].std().detach()) > 1e-4


def test_policy_logits_equivariant_value_invariant(ppo: PPO, env: gym.Env) -> None:
    obs = _obs(env.observation_space, seed=2)
    perm = np.random.default_rng(5).permutation(K)
    with th.no_grad():
        logits = ppo.policy.get_distribution(obs).distribution.logits
        logits_p = ppo.policy.get_distribution(_permute(obs, perm)).distribution.logits
        v = ppo.policy.predict_values(obs)
        v_p = ppo.policy.predict_values(_permute(obs, perm))
    # logits are normalised log-probabilities: compare on valid entries
    valid = obs["candidate_mask"][:, perm] > 0
    np.testing.assert_allclose(logits_p[valid], logits[:, perm][valid], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(v_p, v, rtol=1e-5, atol=1e-6)


def test_default_multi_input_policy_is_not_equivariant(env: gym.Env) -> None:
    """The property is not automatic: SB3's flatten-and-MLP policy breaks it."""
    model = PPO("MultiInputPolicy", env, seed=0, n_steps=8, batch_size=8, device="cpu")
    obs = _obs(env.observation_space, seed=3)
    perm = np.random.default_rng(0).permutation(K)
    with th.no_grad():
        logits = model.policy.get_distribution(obs).distribution.logits
        logits_p = model.policy.get_distribution(_permute(obs, perm)).distribution.logits
    assert not np.allclose(logits_p, logits[:, perm], atol=1e-4)


def test_masked_candidates_get_mask_logit_and_zero_probability(ppo: PPO, env: gym.Env) -> None:
    obs = _obs(env.observation_space, seed=4)
    mask = obs["candidate_mask"] > 0
    assert (~mask).any()
    s, _ = ppo.policy.features_extractor.scores_and_context(obs)
    assert th.all(s[~mask] == MASK_LOGIT)
    assert th.all(s[mask] > MASK_LOGIT / 2)
    with th.no_grad():
        dist = ppo.policy.get_distribution(obs)
        probs = dist.distribution.probs
        samples = th.stack([dist.sample() for _ in range(200)])  # (200, B)
    assert float(probs[~mask].max()) < 1e-12
    np.testing.assert_allclose(probs.sum(1), 1.0, rtol=1e-6)
    for b in range(samples.shape[1]):
        assert bool(mask[b, samples[:, b]].all())


def test_dqn_q_values_finite_and_greedy_action_masked(env: gym.Env) -> None:
    model = DQN(
        CandidateDQNPolicy,
        env,
        seed=0,
        buffer_size=10,
        learning_starts=0,
        policy_kwargs={"features_extractor_kwargs": SMALL},
        device="cpu",
    )
    obs = _obs(env.observation_space, seed=6)
    with th.no_grad():
        q = model.q_net(obs)
    assert q.shape == (3, K) and th.isfinite(q).all()
    # Mask the best candidate of each row: the greedy action must be the best valid one.
    obs["candidate_mask"] = th.ones_like(obs["candidate_mask"])
    with th.no_grad():
        q = model.q_net(obs)
    best = q.argmax(1)
    obs["candidate_mask"][th.arange(3), best] = 0
    with th.no_grad():
        a = model.q_net._predict(obs)
        expected = model.q_net(obs)  # the mask also enters the set pooling: recompute
    assert th.isfinite(expected).all()  # DQN's Q-values stay finite under masking
    expected[th.arange(3), best] = -th.inf
    assert th.equal(a, expected.argmax(1))
    # ... and the LearnedPolicy wrapper does the same on one (numpy) observation.
    pol = LearnedPolicy(model, env.action_space)
    one = {k: v[0].numpy() for k, v in obs.items()}
    assert pol.act(one) == int(expected[0].argmax())


def test_learned_policy_never_picks_a_masked_candidate(ppo: PPO, env: gym.Env) -> None:
    pol = LearnedPolicy(ppo, env.action_space)
    obs = {k: v[0].numpy() for k, v in _obs(env.observation_space, seed=7).items()}
    obs["candidate_mask"] = np.ones(K, dtype=np.int8)
    best = pol.act(obs)
    obs["candidate_mask"][best] = 0
    second = pol.act(obs)
    assert second != best and obs["candidate_mask"][second] == 1
    logits = pol.logits(obs)
    order = np.argsort(-np.where(obs["candidate_mask"] > 0, logits, -np.inf))
    assert second == order[0]


def test_scorer_is_size_agnostic(ppo: PPO) -> None:
    """The same network scores K=24 candidates on an R=16 grid (trained at K=16, R=12)."""
    big = _space(k=24, r=16).observation_space
    obs = _obs(big, seed=8)
    s = candidate_logits(ppo.policy, obs)
    assert s.shape == (3, 24)
    # Duplicated candidates (the env pads this way) get identical scores.
    obs["candidates"][:, 1] = obs["candidates"][:, 0]
    obs["candidate_mask"][:, :2] = 1
    s = candidate_logits(ppo.policy, obs)
    np.testing.assert_allclose(s[:, 0], s[:, 1], rtol=1e-6)


def test_bad_inputs_raise_clear_errors(env: gym.Env) -> None:
    with pytest.raises(TypeError, match="Dict"):
        CandidateSetExtractor(gym.spaces.Box(0, 1, (3,)))
    with pytest.raises(ValueError, match="lacks key"):
        CandidateSetExtractor(gym.spaces.Dict({"mean": env.observation_space["mean"]}))
    with pytest.raises(ValueError, match="grid must be"):
        CandidateSetExtractor(env.observation_space, grid="mlp")
    with pytest.raises(ValueError, match="hidden"):
        CandidateSetExtractor(env.observation_space, hidden=0)
    with pytest.raises(ValueError, match="Discrete"):
        PPO(CandidateActorCriticPolicy, _space(action_type="point"), device="cpu")
    with pytest.raises(ValueError, match="mask_invalid=False"):
        DQN(
            CandidateDQNPolicy,
            env,
            buffer_size=10,
            policy_kwargs={"features_extractor_kwargs": {"mask_invalid": True}},
            device="cpu",
        )
