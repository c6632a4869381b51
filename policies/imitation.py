"""Imitation of the look-ahead oracle: behaviour cloning and DAgger for the candidate scorer.

The one-step :class:`~policies.exploration.GreedyOracle` knows the true surface and needs 4-7x
fewer touches than the thesis sampler; an agent that imitates it from the GPIS observation alone
is the learned explorer's starting point (then fine-tuned by PPO, ``scripts/imitate.py``).

* :func:`collect` runs episodes and records, at every visited state, the observation and the
  oracle's choice. Which action is *executed* is the DAgger mixture (Ross, Gordon and Bagnell
  2011): the oracle's with probability ``beta``, else the learner's. ``beta = 1`` is plain
  behaviour cloning on the oracle's own trajectories; later rounds visit the states the learner
  itself reaches, labelled by the oracle, which is what removes the compounding error of BC.
* :func:`clone` fits a stable-baselines3 actor-critic policy to labelled states by maximum
  likelihood (cross-entropy of the policy's categorical distribution over the K candidates with
  the oracle's index; the permutation-equivariant scorer of :mod:`policies.extractors` gives one
  logit per candidate). Only the action head is trained; PPO's value head learns in fine-tuning.
* :func:`agreement` is the share of states where the learner's greedy choice is the oracle's.
* :func:`dagger` chains them: round 0 with ``beta = 1``, then ``beta = beta_decay ** round``,
  aggregating all labelled states and refitting after each round, with the agreement on states
  the current learner visits (held out, labelled but not trained on) after each round.

Labelled states are a :class:`LabelledStates` (stacked observation arrays + the oracle's actions),
saved atomically as one ``.npz``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tactile_envs.io import atomic_write
from tactile_envs.validation import positive_int

__all__ = ["LabelledStates", "agreement", "chance_agreement", "clone", "collect", "dagger"]


@dataclass
class LabelledStates:
    """Observations (dict of ``(N, ...)`` arrays, as the env gives them) and the oracle's action
    ``(N,)`` at each."""

    observations: dict[str, np.ndarray]
    actions: np.ndarray

    def __post_init__(self) -> None:
        self.actions = np.asarray(self.actions, dtype=np.int64).reshape(-1)
        n = len(self.actions)
        bad = {k: v.shape for k, v in self.observations.items() if len(v) != n}
        if bad:
            raise ValueError(f"observation arrays must have {n} rows like the actions, got {bad}")

    def __len__(self) -> int:
        return len(self.actions)

    def __add__(self, other: LabelledStates) -> LabelledStates:
        if set(other.observations) != set(self.observations):
            raise ValueError("cannot join labelled states with different observation keys")
        obs = {k: np.concatenate([v, other.observations[k]]) for k, v in self.observations.items()}
        return LabelledStates(obs, np.concatenate([self.actions, other.actions]))

    def subset(self, idx: np.ndarray) -> LabelledStates:
        return LabelledStates({k: v[idx] for k, v in self.observations.items()}, self.actions[idx])

    def save(self, path: str | os.PathLike[str]) -> None:
        """One ``.npz`` (``obs/<key>`` arrays and ``actions``), written atomically."""
        with atomic_write(Path(path), "wb") as fh:
            np.savez_compressed(
                fh, actions=self.actions, **{f"obs/{k}": v for k, v in self.observations.items()}
            )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> LabelledStates:
        try:
            with np.load(path) as z:
                obs = {k[4:]: z[k] for k in z.files if k.startswith("obs/")}
                actions = z["actions"]
        except (OSError, ValueError, KeyError) as exc:
            raise ValueError(f"{str(path)!r} is not a labelled-states file ({exc})") from None
        return cls(obs, actions)


def _stack(rows: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.stack([r[k] for r in rows]) for k in rows[0]}


def collect(
    env: Any,
    oracle: Any,
    n_states: int,
    *,
    learner: Callable[[dict[str, np.ndarray]], int] | None = None,
    beta: float = 1.0,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
) -> LabelledStates:
    """``n_states`` states visited by the DAgger mixture, each labelled with the oracle's action.

    ``env``: a ``TactileExploration-v0`` env with the candidate action (``oracle`` looks ahead in
    its ``unwrapped`` episode); ``oracle.act(obs)`` gives the label; ``learner(obs)`` the
    learner's action (needed when ``beta < 1``). Episodes are seeded ``seed, seed + 1, ...``
    and the mixture's coin flips come from ``np.random.default_rng(seed)``: the same arguments
    give the same states.
    """
    n_states = positive_int(n_states, "n_states")
    if not (isinstance(beta, int | float) and 0.0 <= beta <= 1.0):
        raise ValueError(f"beta must be a probability in [0, 1], got {beta!r}")
    if beta < 1.0 and learner is None:
        raise ValueError("beta < 1 executes the learner's actions: give learner=")
    rng = np.random.default_rng(seed)
    rows: list[dict[str, np.ndarray]] = []
    labels: list[int] = []
    episode = 0
    while len(labels) < n_states:
        obs, _ = env.reset(seed=seed + episode)
        oracle.reset(seed + episode)
        episode += 1
        done = False
        while not done and len(labels) < n_states:
            label = int(oracle.act(obs))
            rows.append({k: np.array(v, copy=True) for k, v in obs.items()})
            labels.append(label)
            if progress is not None:
                progress(1)
            action = label if rng.random() < beta else int(learner(obs))  # type: ignore[misc]
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    return LabelledStates(_stack(rows), np.asarray(labels))


def _logits(policy: Any, obs: dict[str, np.ndarray]) -> Any:
    obs_t, _ = policy.obs_to_tensor(obs)
    return policy.get_distribution(obs_t).distribution.logits


def agreement(model: Any, data: LabelledStates, batch_size: int = 256) -> float:
    """Share of ``data``'s states where ``model``'s greedy action is the oracle's."""
    import torch as th

    policy = model.policy
    policy.set_training_mode(False)
    hits = 0
    with th.no_grad():
        for start in range(0, len(data), batch_size):
            part = data.subset(np.arange(start, min(start + batch_size, len(data))))
            pred = _logits(policy, part.observations).argmax(dim=1).cpu().numpy()
            hits += int(np.sum(pred == part.actions))
    return hits / max(len(data), 1)


def clone(
    model: Any,
    data: LabelledStates,
    *,
    epochs: int = 10,
    batch_size: int = 64,
    learning_rate: float = 3e-4,
    seed: int = 0,
) -> list[float]:
    """Fit ``model.policy``'s action distribution to ``data`` (cross-entropy); the mean loss per
    epoch. The policy's own optimiser is left as it is (a fresh Adam over the action path:
    features extractor, policy network and action head)."""
    import torch as th

    epochs = positive_int(epochs, "epochs")
    batch_size = positive_int(batch_size, "batch_size")
    if not (isinstance(learning_rate, float | int) and learning_rate > 0):
        raise ValueError(f"learning_rate must be > 0, got {learning_rate!r}")
    policy = model.policy
    policy.set_training_mode(True)
    params = [p for n, p in policy.named_parameters() if not n.startswith("value_net")]
    opt = th.optim.Adam(params, lr=float(learning_rate))
    rng = np.random.default_rng(seed)
    losses = []
    for _ in range(epochs):
        order = rng.permutation(len(data))
        total = 0.0
        for start in range(0, len(order), batch_size):
            part = data.subset(order[start : start + batch_size])
            logits = _logits(policy, part.observations)
            target = th.as_tensor(part.actions, device=logits.device)
            loss = th.nn.functional.cross_entropy(logits, target)
            opt.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(params, 1.0)
            opt.step()
            total += loss.item() * len(part)
        losses.append(total / len(order))
    policy.set_training_mode(False)
    return losses


def dagger(
    env: Any,
    oracle: Any,
    model: Any,
    *,
    rounds: int = 3,
    states_per_round: int = 400,
    validation_states: int = 100,
    beta_decay: float = 0.5,
    epochs: int = 10,
    batch_size: int = 64,
    learning_rate: float = 3e-4,
    seed: int = 0,
    on_round: Callable[[dict[str, Any]], None] | None = None,
    initial: LabelledStates | None = None,
) -> tuple[LabelledStates, list[dict[str, Any]]]:
    """Behaviour cloning then DAgger rounds (module docstring); ``(all labelled states, log)``.

    Each log entry: ``round``, ``beta``, ``states`` (aggregated), ``loss`` (last epoch),
    ``train_agreement`` and ``heldout_agreement`` (on ``validation_states`` fresh states that the
    fitted learner itself visits, seeds disjoint from the training episodes).
    """
    rounds = positive_int(rounds, "rounds")
    if not 0.0 <= beta_decay < 1.0:
        raise ValueError(f"beta_decay must be in [0, 1), got {beta_decay!r}")

    def learner(obs: dict[str, np.ndarray]) -> int:
        action, _ = model.predict(obs, deterministic=True)
        return int(np.asarray(action).reshape(-1)[0])

    data = initial
    log: list[dict[str, Any]] = []
    for r in range(rounds):
        beta = 1.0 if r == 0 else beta_decay**r
        new = collect(
            env,
            oracle,
            states_per_round,
            learner=learner,
            beta=beta,
            seed=seed + 10_000 * r,
        )
        data = new if data is None else data + new
        losses = clone(
            model,
            data,
            epochs=epochs,
            batch_size=batch_size,
            learning_rate=learning_rate,
            seed=seed + r,
        )
        entry: dict[str, Any] = {
            "round": r,
            "beta": beta,
            "states": len(data),
            "loss": losses[-1],
            "train_agreement": agreement(model, data),
        }
        if validation_states:
            held = collect(env, oracle, validation_states, learner=learner, beta=0.0,
                           seed=seed + 10_000 * r + 5_000)  # fmt: skip
            entry["heldout_agreement"] = agreement(model, held)
        log.append(entry)
        if on_round is not None:
            on_round(entry)
    assert data is not None
    return data, log


def chance_agreement(data: LabelledStates) -> float:
    """Agreement of a uniformly random choice among each state's valid candidates (the floor)."""
    mask = data.observations.get("candidate_mask")
    if mask is None:
        raise ValueError("the observations have no candidate_mask")
    return float(np.mean(1.0 / np.maximum(np.asarray(mask).sum(axis=1), 1)))
