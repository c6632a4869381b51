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
* Cost-sensitive imitation (``collect(..., gains=True)``, ``clone(..., loss="gains")``): the
  oracle's best touch is a sharp, rare pick (on the object suite at K = 64 about 2% of the
  candidates come within 5% of the best one-step gain), so one index per state is a weak label.
  With ``gains=True`` every state also records the exact one-step gain ``e_0 - e_k`` of *every*
  valid candidate (:meth:`~policies.exploration.GreedyOracle.candidate_gains`). The ``"gains"``
  loss regresses every candidate's logit on ``s_k / T``, ``s_k`` the share of the best gain that
  candidate ``k`` captures (clipped to [-1, 1]: a miss can cost several times the best gain),
  by the squared error after removing each state's mean over the valid candidates (a softmax
  does not see a common shift). This is the regression reduction of cost-sensitive
  classification (Tu and Lin 2010): the learner ranks all candidates, not just the top one, and
  the policy ``softmax(logits)`` approximates ``softmax(s / T)``, a start PPO can fine-tune.
  Measured on the object suite (2000 training states, 1000 held-out): the regression reached a
  held-out captured share of 0.18 where the cross-entropy with the soft target
  ``softmax(s / T)`` stayed at 0.12-0.15. :func:`captured_gain` is the matching measure: the
  mean share the learner's greedy choice captures (1 = the oracle's choice).
* :func:`dagger` chains them: round 0 with ``beta = 1``, then ``beta = beta_decay ** round``,
  aggregating all labelled states and refitting after each round, with the agreement on states
  the current learner visits (held out, labelled but not trained on) after each round.

Labelled states are a :class:`LabelledStates` (stacked observation arrays + the oracle's actions),
saved atomically as one ``.npz``. Exact gains cost K look-aheads per state (about 0.3 s at
R = 24, K = 64 on one core), so :class:`LabelJob` describes one chunk of :func:`collect` by
picklable settings (env kwargs, oracle kwargs, the walker's policy name) and :func:`run_jobs`
runs chunks in worker processes, in a fixed order: the same jobs give the same states with any
number of workers.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tactile_envs.io import atomic_write
from tactile_envs.validation import positive_float, positive_int

__all__ = [
    "LabelJob",
    "LabelledStates",
    "agreement",
    "captured_gain",
    "captured_shares",
    "chance_agreement",
    "clone",
    "collect",
    "dagger",
    "run_jobs",
]


@dataclass
class LabelledStates:
    """Observations (dict of ``(N, ...)`` arrays, as the env gives them), the oracle's action
    ``(N,)`` at each and, where collected, the oracle's one-step gain of every candidate
    ``gains`` ``(N, K)`` (NaN where a candidate was not evaluated)."""

    observations: dict[str, np.ndarray]
    actions: np.ndarray
    gains: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.actions = np.asarray(self.actions, dtype=np.int64).reshape(-1)
        n = len(self.actions)
        bad = {k: v.shape for k, v in self.observations.items() if len(v) != n}
        if bad:
            raise ValueError(f"observation arrays must have {n} rows like the actions, got {bad}")
        if self.gains is not None:
            self.gains = np.asarray(self.gains, dtype=np.float64)
            if self.gains.ndim != 2 or len(self.gains) != n:
                raise ValueError(f"gains must be (N={n}, K), got shape {self.gains.shape}")

    def __len__(self) -> int:
        return len(self.actions)

    def __add__(self, other: LabelledStates) -> LabelledStates:
        if set(other.observations) != set(self.observations):
            raise ValueError("cannot join labelled states with different observation keys")
        if (self.gains is None) != (other.gains is None):
            raise ValueError("cannot join labelled states with and without gains")
        obs = {k: np.concatenate([v, other.observations[k]]) for k, v in self.observations.items()}
        gains = None if self.gains is None else np.concatenate([self.gains, other.gains])
        return LabelledStates(obs, np.concatenate([self.actions, other.actions]), gains)

    def subset(self, idx: np.ndarray) -> LabelledStates:
        return LabelledStates(
            {k: v[idx] for k, v in self.observations.items()},
            self.actions[idx],
            None if self.gains is None else self.gains[idx],
        )

    def shares(self) -> np.ndarray:
        """``(N, K)``: the share ``(e_0 - e_k) / (e_0 - e*)`` of each state's best one-step gain
        that candidate ``k`` captures (NaN where not evaluated, or where no touch lowers the
        error)."""
        if self.gains is None:
            raise ValueError("these labelled states have no gains: collect(..., gains=True)")
        best = np.nanmax(np.where(np.isnan(self.gains), -np.inf, self.gains), axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = self.gains / best[:, None]
        out[best <= 1e-12] = np.nan
        return out

    def save(self, path: str | os.PathLike[str]) -> None:
        """One ``.npz`` (``obs/<key>`` arrays and ``actions``), written atomically."""
        extra = {} if self.gains is None else {"gains": self.gains}
        with atomic_write(Path(path), "wb") as fh:
            np.savez_compressed(
                fh,
                actions=self.actions,
                **extra,
                **{f"obs/{k}": v for k, v in self.observations.items()},
            )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> LabelledStates:
        try:
            with np.load(path) as z:
                obs = {k[4:]: z[k] for k in z.files if k.startswith("obs/")}
                actions = z["actions"]
                gains = z["gains"] if "gains" in z.files else None
        except (OSError, ValueError, KeyError) as exc:
            raise ValueError(f"{str(path)!r} is not a labelled-states file ({exc})") from None
        return cls(obs, actions, gains)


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
    gains: bool = False,
) -> LabelledStates:
    """``n_states`` states visited by the DAgger mixture, each labelled with the oracle's action.

    ``env``: a ``TactileExploration-v0`` env with the candidate action (``oracle`` looks ahead in
    its ``unwrapped`` episode); ``oracle.act(obs)`` gives the label; ``learner(obs)`` the
    learner's action (needed when ``beta < 1``). Episodes are seeded ``seed, seed + 1, ...``
    and the mixture's coin flips come from ``np.random.default_rng(seed)``: the same arguments
    give the same states. ``gains=True`` also records every candidate's exact one-step gain
    (``oracle.candidate_gains()``, K look-aheads per state) and labels the state with its argmax.
    """
    n_states = positive_int(n_states, "n_states")
    if not (isinstance(beta, int | float) and 0.0 <= beta <= 1.0):
        raise ValueError(f"beta must be a probability in [0, 1], got {beta!r}")
    if beta < 1.0 and learner is None:
        raise ValueError("beta < 1 executes the learner's actions: give learner=")
    rng = np.random.default_rng(seed)
    rows: list[dict[str, np.ndarray]] = []
    labels: list[int] = []
    gain_rows: list[np.ndarray] = []
    episode = 0
    while len(labels) < n_states:
        obs, _ = env.reset(seed=seed + episode)
        oracle.reset(seed + episode)
        episode += 1
        done = False
        while not done and len(labels) < n_states:
            if gains:
                g = np.asarray(oracle.candidate_gains(), dtype=np.float64)
                gain_rows.append(g)
                label = int(np.nanargmax(np.where(np.isnan(g), -np.inf, g)))
            else:
                label = int(oracle.act(obs))
            rows.append({k: np.array(v, copy=True) for k, v in obs.items()})
            labels.append(label)
            if progress is not None:
                progress(1)
            action = label if rng.random() < beta else int(learner(obs))  # type: ignore[misc]
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    return LabelledStates(_stack(rows), np.asarray(labels), np.stack(gain_rows) if gains else None)


def _logits(policy: Any, obs: dict[str, np.ndarray]) -> Any:
    obs_t, _ = policy.obs_to_tensor(obs)
    return policy.get_distribution(obs_t).distribution.logits


def _greedy(model: Any, data: LabelledStates, batch_size: int = 256) -> np.ndarray:
    """``model``'s greedy action at each of ``data``'s states."""
    import torch as th

    policy = model.policy
    policy.set_training_mode(False)
    out = []
    with th.no_grad():
        for start in range(0, len(data), batch_size):
            part = data.subset(np.arange(start, min(start + batch_size, len(data))))
            out.append(_logits(policy, part.observations).argmax(dim=1).cpu().numpy())
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def captured_shares(choices: np.ndarray, data: LabelledStates) -> np.ndarray:
    """Per state with a positive best gain, the share of it that ``choices`` (one candidate
    index per state) captures; a candidate that was not evaluated captures 0."""
    shares = data.shares()
    keep = ~np.all(np.isnan(shares), axis=1)
    picked = shares[np.arange(len(shares)), np.asarray(choices, dtype=np.int64)]
    return np.nan_to_num(picked[keep], nan=0.0)


def captured_gain(model: Any, data: LabelledStates) -> float:
    """Mean share of the oracle's best one-step gain that ``model``'s greedy choice captures,
    over ``data``'s states with a positive best gain (needs ``gains``; 1 = always the oracle's
    choice, the expectation of a uniform choice is ``np.nanmean(data.shares(), axis=1)``)."""
    return float(np.mean(captured_shares(_greedy(model, data), data)))


def agreement(model: Any, data: LabelledStates, batch_size: int = 256) -> float:
    """Share of ``data``'s states where ``model``'s greedy action is the oracle's."""
    pred = _greedy(model, data, batch_size)
    return int(np.sum(pred == data.actions)) / max(len(data), 1)


def _centred_squared_error(logits: Any, targets: np.ndarray, evaluated: np.ndarray) -> Any:
    """Mean squared error over the evaluated candidates of logits and targets, each centred by
    its state's mean over those candidates."""
    import torch as th

    w = th.as_tensor(evaluated, device=logits.device).to(logits.dtype)
    y = th.as_tensor(targets, device=logits.device, dtype=logits.dtype)
    n = w.sum(dim=1, keepdim=True).clamp(min=1.0)
    x = logits * w  # masked logits (-1e8) drop out
    x = x - x.sum(dim=1, keepdim=True) / n
    y = y - (y * w).sum(dim=1, keepdim=True) / n
    return (((x - y) * w) ** 2).sum() / w.sum().clamp(min=1.0)


def clone(
    model: Any,
    data: LabelledStates,
    *,
    epochs: int = 10,
    batch_size: int = 64,
    learning_rate: float = 3e-4,
    seed: int = 0,
    loss: str = "argmax",
    temperature: float = 1.0,
) -> list[float]:
    """Fit ``model.policy``'s action distribution to ``data``; the mean loss per epoch.

    ``loss="argmax"``: cross-entropy with the oracle's index (behaviour cloning).
    ``loss="gains"``: the squared error between the logits and ``s / temperature`` over the
    evaluated candidates, both centred per state, ``s`` the captured shares
    (:meth:`LabelledStates.shares`) clipped to [-1, 1]; states where no touch lowers the error
    are left out. The policy's own optimiser is left as it is (a fresh
    Adam over the action path: features extractor, policy network and action head)."""
    import torch as th

    if loss not in ("argmax", "gains"):
        raise ValueError(f"loss must be 'argmax' or 'gains', got {loss!r}")
    if loss == "gains":
        temperature = positive_float(temperature, "temperature")
        shares = data.shares()
        keep = np.flatnonzero(~np.all(np.isnan(shares), axis=1))
        if len(keep) == 0:
            raise ValueError("no state of data has a touch that lowers the error")
        evaluated = ~np.isnan(shares[keep])
        targets = np.clip(np.nan_to_num(shares[keep], nan=0.0), -1.0, 1.0) / temperature
        data = data.subset(keep)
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
            if loss == "gains":
                rows = order[start : start + batch_size]
                value = _centred_squared_error(logits, targets[rows], evaluated[rows])
            else:
                target = th.as_tensor(part.actions, device=logits.device)
                value = th.nn.functional.cross_entropy(logits, target)
            opt.zero_grad()
            value.backward()
            th.nn.utils.clip_grad_norm_(params, 1.0)
            opt.step()
            total += value.item() * len(part)
        losses.append(total / len(order))
    policy.set_training_mode(False)
    return losses


def dagger(
    env: Any,
    oracle: Any,
    model: Any,
    *,
    rounds: int = 3,
    states_per_round: int | list[int] = 400,
    validation_states: int = 100,
    beta_decay: float = 0.5,
    epochs: int = 10,
    batch_size: int = 64,
    learning_rate: float = 3e-4,
    seed: int = 0,
    on_round: Callable[[dict[str, Any]], None] | None = None,
    initial: LabelledStates | None = None,
    loss: str = "argmax",
    temperature: float = 1.0,
    first_walker: str | None = None,
    first_beta: float = 1.0,
    job: LabelJob | None = None,
    workers: int = 1,
    chunk_states: int = 500,
    start_round: int = 0,
    initial_log: list[dict[str, Any]] | None = None,
    on_checkpoint: Callable[[int, LabelledStates, list[dict[str, Any]]], None] | None = None,
) -> tuple[LabelledStates, list[dict[str, Any]]]:
    """Behaviour cloning then DAgger rounds (module docstring); ``(all labelled states, log)``.

    Round 0 executes the oracle's action with probability ``first_beta`` and otherwise the
    policy named ``first_walker`` (default: the oracle alone); round ``r > 0`` the oracle's with
    probability ``beta_decay ** r`` and otherwise the current learner's. ``loss="gains"``
    collects every candidate's gain and fits by cost-sensitive regression (:func:`clone`).

    ``states_per_round`` is one count for every round or a list of one count per round.
    States are collected in this process with ``env`` and ``oracle``, or, given ``job`` (a
    :class:`LabelJob` template: env and oracle settings), by :func:`run_jobs` in ``workers``
    processes, ``chunk_states`` states per job (``env`` and ``oracle`` may then be None; the
    learner reaches the workers as a saved model).

    Each log entry: ``round``, ``beta``, ``states`` (aggregated), ``loss`` (last epoch),
    ``train_agreement`` and ``heldout_agreement`` (on ``validation_states`` fresh states that the
    fitted learner itself visits, seeds disjoint from the training episodes), and with gains
    ``train_captured`` / ``heldout_captured`` (:func:`captured_gain`).

    ``on_checkpoint(r, data, log)`` is called after round ``r`` (the model fitted, ``data`` all
    states so far). A run continued from such a checkpoint passes ``start_round=r + 1``, the
    states as ``initial``, the log as ``initial_log`` and the model with the checkpoint's
    weights: every round is seeded by its index, so the continued run gives the rounds the
    uninterrupted one would have.
    """
    import tempfile
    from dataclasses import replace

    rounds = positive_int(rounds, "rounds")
    sizes = (
        states_per_round
        if isinstance(states_per_round, list | tuple)
        else [states_per_round] * rounds
    )
    if len(sizes) != rounds:
        raise ValueError(
            f"states_per_round must be one count or {rounds} counts (one per round), got "
            f"{states_per_round!r}"
        )
    sizes = [positive_int(n, "states_per_round") for n in sizes]
    if not 0.0 <= beta_decay < 1.0:
        raise ValueError(f"beta_decay must be in [0, 1), got {beta_decay!r}")
    if not (isinstance(first_beta, int | float) and 0.0 <= first_beta <= 1.0):
        raise ValueError(f"first_beta must be a probability in [0, 1], got {first_beta!r}")
    if first_walker is None and first_beta < 1.0:
        raise ValueError("first_beta < 1 executes first_walker's actions: name first_walker")
    if job is None and (env is None or oracle is None):
        raise ValueError("dagger needs env and oracle, or a LabelJob template (job=)")
    chunk_states = positive_int(chunk_states, "chunk_states")
    gains = loss == "gains"
    tmp = tempfile.TemporaryDirectory()

    def learner_name() -> str:
        path = Path(tmp.name) / "learner.zip"
        model.save(path)
        return f"learned:{path}"

    def gather(walker: str | None, beta: float, n: int, start: int) -> LabelledStates:
        if job is not None:
            chunks = [min(chunk_states, n - i) for i in range(0, n, chunk_states)]
            jobs = [
                replace(
                    job, n_states=m, seed=start + 1_000 * j, beta=beta, walker=walker, gains=gains
                )  # fmt: skip
                for j, m in enumerate(chunks)
            ]
            return run_jobs(jobs, workers)
        act = _walker_action(walker, env, start)
        return collect(env, oracle, n, learner=act, beta=beta, seed=start, gains=gains)

    if (
        isinstance(start_round, bool)
        or not isinstance(start_round, int)
        or not (0 <= start_round <= rounds)
    ):
        raise ValueError(f"start_round must be an integer in [0, {rounds}], got {start_round!r}")
    if start_round and initial is None:
        raise ValueError("start_round > 0 continues a run: pass its states as initial")
    data = initial
    log: list[dict[str, Any]] = list(initial_log or [])
    try:
        for r in range(start_round, rounds):
            if r == 0:
                beta, walker = float(first_beta), first_walker
            else:
                beta, walker = beta_decay**r, learner_name()
            new = gather(walker, beta, sizes[r], seed + 100_000 * r)
            data = new if data is None else data + new
            losses = clone(
                model,
                data,
                epochs=epochs,
                batch_size=batch_size,
                learning_rate=learning_rate,
                seed=seed + r,
                loss=loss,
                temperature=temperature,
            )
            entry: dict[str, Any] = {
                "round": r,
                "beta": beta,
                "states": len(data),
                "loss": losses[-1],
                "train_agreement": agreement(model, data),
            }
            if gains:
                entry["train_captured"] = captured_gain(model, data)
            if validation_states:
                held = gather(learner_name(), 0.0, validation_states, seed + 100_000 * r + 50_000)
                entry["heldout_agreement"] = agreement(model, held)
                if gains:
                    entry["heldout_captured"] = captured_gain(model, held)
            log.append(entry)
            if on_round is not None:
                on_round(entry)
            if on_checkpoint is not None:
                on_checkpoint(r, data, log)
    finally:
        tmp.cleanup()
    assert data is not None
    return data, log


def chance_agreement(data: LabelledStates) -> float:
    """Agreement of a uniformly random choice among each state's valid candidates (the floor)."""
    mask = data.observations.get("candidate_mask")
    if mask is None:
        raise ValueError("the observations have no candidate_mask")
    return float(np.mean(1.0 / np.maximum(np.asarray(mask).sum(axis=1), 1)))


@dataclass(frozen=True)
class LabelJob:
    """One chunk of :func:`collect`, by settings a worker process can rebuild.

    ``walker``: the policy name (:func:`policies.rollout.make_policy`, e.g. ``"multi_fidelity"``
    or ``"learned:PATH"``) whose action is executed with probability ``1 - beta``; ``None`` with
    ``beta = 1`` (the oracle's own trajectories).
    """

    env_kwargs: dict[str, Any]
    n_states: int
    seed: int
    oracle_kwargs: dict[str, Any] = field(default_factory=dict)
    beta: float = 1.0
    walker: str | None = None
    gains: bool = False
    env_id: str = "TactileExploration-v0"

    def run(self) -> LabelledStates:
        """Build the env, the oracle and the walker, and :func:`collect` the states."""
        import gymnasium as gym

        import tactile_envs  # noqa: F401 - registers the env ids

        from .exploration import GreedyOracle

        env = gym.make(self.env_id, **self.env_kwargs)
        try:
            oracle = GreedyOracle.for_env(env, seed=self.seed, **self.oracle_kwargs)
            return collect(
                env,
                oracle,
                self.n_states,
                learner=_walker_action(self.walker, env, self.seed),
                beta=self.beta,
                seed=self.seed,
                gains=self.gains,
            )
        finally:
            env.close()


def _walker_action(
    name: str | None, env: Any, seed: int
) -> Callable[[dict[str, np.ndarray]], int] | None:
    """The action of the policy ``name`` (:func:`policies.rollout.make_policy`) as an ``int``;
    None for no walker."""
    if name is None:
        return None
    from .rollout import make_policy

    policy = make_policy(name, env, seed=seed)

    def act(obs: dict[str, np.ndarray]) -> int:
        return int(np.asarray(policy.act(obs)).reshape(-1)[0])

    return act


def _run_job(job: LabelJob) -> LabelledStates:
    from tactile_envs.threads import blas_limit

    with blas_limit(1):
        return job.run()


def run_jobs(
    jobs: list[LabelJob],
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
) -> LabelledStates:
    """The states of all ``jobs``, joined in job order; ``workers > 1`` runs them in that many
    processes (spawned, one BLAS thread each). ``progress(n)`` is called with each finished
    job's state count."""
    if not jobs:
        raise ValueError("run_jobs needs at least one LabelJob")
    workers = positive_int(workers, "workers")
    parts: list[LabelledStates] = []
    if workers == 1:
        for job in jobs:
            parts.append(_run_job(job))
            if progress is not None:
                progress(len(parts[-1]))
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            for part in pool.map(_run_job, jobs):
                parts.append(part)
                if progress is not None:
                    progress(len(part))
    out = parts[0]
    for part in parts[1:]:
        out = out + part
    return out
