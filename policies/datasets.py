"""Offline datasets of the project's experts in Minari's format (Farama's standard).

Three datasets, built by ``scripts/make_datasets.py`` into the local Minari root
(``MINARI_DATASETS_PATH``, else ``~/.minari/datasets``) and read back offline with
``minari.load_dataset(id)`` or :func:`load_dataset`:

* ``tactile-envs/exploration/multi_fidelity-v0``: episodes of :class:`~policies.MultiFidelity`
  (the thesis's sampler, Table 3.2) on the tactile exploration env over the object suite's train
  split (``object="suite:train"``, random placements, R = 24, K = 64, 20 touches,
  ``metric_points=1000``), one episode per env seed ``seed, seed + 1, ...``;
* ``tactile-envs/exploration/oracle-v0``: the same episodes (same seeds, so the same objects and
  placements) with :class:`~policies.GreedyOracle`, the ground-truth one-step look-ahead, in the
  settings that label the imitation recipes (every candidate screened, the best few looked ahead
  exactly: ``ORACLE_KWARGS``). 3-5x slower than the sampler, so fewer episodes by default;
* ``tactile-envs/grasp/demonstrator-v0``: one-grasp ``TaskGrasp`` trials on family mugs of the
  train split (``mugs="suite:train"``) with the scripted demonstrator's grasp as the action.

The grasp dataset uses ``action_type="raw"`` (the 14 grasp parameters), not the default codebook
index: the demonstrator (:func:`policies.grasping.demonstration_trial`, the rules of Section 4.7.3)
produces a grasp, not a codebook entry, and the codebook is itself a compression of such
demonstrations. For each trial (env seed) the demonstrator draws up to ``max_attempts`` grasps for
the trial's mug, task and yaw (``collect_grasps.py`` draws them the same way) and each is executed
in the env's own trial (same seed: same mug, task, yaw, friction and mass; the WAM executor); the
first one that succeeds fully, else the one with the highest reward, is the recorded action. So
every episode is the best grasp the demonstrator knows for that trial, the imitation target; its
reward says how good it was (``rewards_sum``; ``demonstrator_success`` in the episode metadata
says whether any attempt succeeded fully).

What is recorded: observations (``T + 1`` per episode: the reset one and one per step), actions,
rewards, terminations and truncations; no infos (the env's reset and step infos have different
keys). Minari stores each episode's reset seed (``seed`` in the episode metadata), so
:func:`replay_observations` rebuilds any episode from the seed and the actions; the env spec with
its kwargs is stored too, so ``dataset.recover_environment()`` builds the env. Per-episode extras
are in the episode metadata (``dataset.storage.get_episode_metadata``), and the dataset metadata
holds ``"tactile_envs"``: the env id, its kwargs, the policy and its settings, the seed and the
package version.

:func:`to_labelled_states` turns an exploration dataset into the
:class:`~policies.imitation.LabelledStates` that :func:`policies.imitation.clone` fits, and
:func:`behaviour_clone` fits the project's candidate scorer to it (``scripts/train_bc.py``).
"""

from __future__ import annotations

import os
import shutil
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "BC_POLICY_KWARGS",
    "DATASET_IDS",
    "DEMONSTRATOR_ID",
    "EXPLORATION_ENV_ID",
    "EXPLORATION_ENV_KWARGS",
    "GRASP_ENV_ID",
    "GRASP_ENV_KWARGS",
    "MULTI_FIDELITY_ID",
    "ORACLE_ID",
    "ORACLE_KWARGS",
    "RECIPES",
    "DatasetRecipe",
    "behaviour_clone",
    "build_dataset",
    "dataset_exists",
    "datasets_root",
    "episode_metadata",
    "load_dataset",
    "replay_observations",
    "to_labelled_states",
]

#: The env ids the datasets are recorded on: the current versions (``tactile_envs.LATEST_ENV_IDS``;
#: one edit when the envs get a new version). The recorded spec holds every kwarg, so a dataset
#: keeps recovering the env it was built on.
EXPLORATION_ENV_ID = "TactileExploration-v1"
GRASP_ENV_ID = "TaskGrasp-v1"

MULTI_FIDELITY_ID = "tactile-envs/exploration/multi_fidelity-v0"
ORACLE_ID = "tactile-envs/exploration/oracle-v0"
DEMONSTRATOR_ID = "tactile-envs/grasp/demonstrator-v0"

#: :data:`EXPLORATION_ENV_ID` settings of the exploration datasets (the imitation recipes' training
#: distribution: the suite's train split, random placements, 20 touches).
EXPLORATION_ENV_KWARGS: dict[str, Any] = {
    "object": "suite:train",
    "R": 24,
    "K": 64,
    "touch_budget": 20,
    "randomize_pose": True,
    "metric_points": 1000,
}
#: The look-ahead oracle's settings (those of ``scripts/configs/imitation.yml``'s main recipe).
ORACLE_KWARGS: dict[str, Any] = {
    "metric": "chamfer_norm",
    "max_evaluations": None,
    "shortlist": 4,
    "shortlist_margin": 0.2,
}
#: :data:`GRASP_ENV_ID` settings of the grasp dataset: train-family mugs, raw grasp actions.
GRASP_ENV_KWARGS: dict[str, Any] = {"mugs": "suite:train", "action_type": "raw"}

_AUTHOR = "tactile-envs developers"
_CODE = "https://github.com/tactile-envs/tactile-envs/blob/main/policies/datasets.py"


@dataclass(frozen=True)
class DatasetRecipe:
    """How one dataset is built: the env, the expert and the default number of episodes."""

    dataset_id: str
    env_id: str
    env_kwargs: dict[str, Any]
    policy: str  # a make_policy name, or "demonstrator"
    episodes: int
    description: str
    policy_kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def kind(self) -> str:
        return "grasp" if self.policy == "demonstrator" else "exploration"


RECIPES: dict[str, DatasetRecipe] = {
    r.dataset_id: r
    for r in (
        DatasetRecipe(
            MULTI_FIDELITY_ID,
            EXPLORATION_ENV_ID,
            EXPLORATION_ENV_KWARGS,
            "multi_fidelity",
            100,
            "Tactile shape estimation on the object suite's train split (random placements): "
            "episodes of the thesis's multi-fidelity sampler (mutual information + curvature, "
            "policies.MultiFidelity). Action: index of the touched candidate.",
        ),
        DatasetRecipe(
            ORACLE_ID,
            EXPLORATION_ENV_ID,
            EXPLORATION_ENV_KWARGS,
            "greedy_oracle",
            40,
            "Tactile shape estimation on the object suite's train split (random placements): "
            "episodes of the ground-truth one-step look-ahead (policies.GreedyOracle, fast "
            "look-ahead: every candidate screened, the best few evaluated exactly). Same seeds "
            "as multi_fidelity-v0. Action: index of the touched candidate.",
            dict(ORACLE_KWARGS),
        ),
        DatasetRecipe(
            DEMONSTRATOR_ID,
            GRASP_ENV_ID,
            GRASP_ENV_KWARGS,
            "demonstrator",
            50,
            "Task-oriented grasps of train-family mugs: one TaskGrasp trial per episode, the "
            "action the scripted demonstrator's best grasp for the trial (raw grasp parameters; "
            "its attempts executed in the trial itself, the first full success or else the best "
            "reward kept).",
            {"max_attempts": 10},
        ),
    )
}
#: Every dataset id :func:`build_dataset` knows.
DATASET_IDS: tuple[str, ...] = tuple(RECIPES)


# ------------------------------------------------------------------------------------ minari
def _minari() -> Any:
    try:
        import minari
    except ImportError:
        raise ImportError(
            "the datasets need Minari: pip install 'tactile-envs[datasets]' (minari[hdf5])"
        ) from None
    return minari


def datasets_root() -> Path:
    """The local Minari root: ``MINARI_DATASETS_PATH``, else Minari's default."""
    root = os.environ.get("MINARI_DATASETS_PATH")
    return Path(root) if root else Path.home() / ".minari" / "datasets"


def dataset_exists(dataset_id: str) -> bool:
    """Whether ``dataset_id`` has a folder under the local root (built, or left broken)."""
    return (datasets_root() / dataset_id).exists()


def load_dataset(dataset_id: str) -> Any:
    """``minari.load_dataset(dataset_id)`` (offline); ``ValueError`` listing the built ids when
    there is no such dataset."""
    minari = _minari()
    try:
        return minari.load_dataset(dataset_id)
    except (FileNotFoundError, ValueError) as exc:
        why = "" if isinstance(exc, FileNotFoundError) else f" ({exc})"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # misconfigured leftovers: not the question here
            built = sorted(minari.list_local_datasets())
        raise ValueError(
            f"no Minari dataset {dataset_id!r} under {str(datasets_root())!r}{why}; built there: "
            f"{built or 'none'}. scripts/make_datasets.py builds {list(DATASET_IDS)}"
        ) from None


def episode_metadata(dataset: Any) -> list[dict[str, Any]]:
    """The metadata of every episode of ``dataset`` (``seed``, ``rewards_sum``, the extras)."""
    ids = [int(i) for i in dataset.episode_indices]
    return list(dataset.storage.get_episode_metadata(ids))


def _recipe(dataset_id: str) -> DatasetRecipe:
    if dataset_id not in RECIPES:
        raise ValueError(f"unknown dataset id {dataset_id!r}; known: {list(DATASET_IDS)}")
    return RECIPES[dataset_id]


# ------------------------------------------------------------------------------------ building
def build_dataset(
    dataset_id: str,
    *,
    episodes: int | None = None,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    policy_kwargs: dict[str, Any] | None = None,
    if_exists: str = "error",
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> Any:
    """Build ``dataset_id`` (one of :data:`DATASET_IDS`) and return it as a ``MinariDataset``.

    Episode ``i`` is reset with seed ``seed + i`` (the policy reseeded with it too), so the same
    arguments give the same dataset. ``env_kwargs`` / ``policy_kwargs`` update the recipe's (for
    small test builds; they are recorded). ``if_exists``: ``"error"`` (default: raise
    ``FileExistsError``), ``"skip"`` (return the existing dataset, build nothing) or
    ``"overwrite"`` (replace it once the new one is collected: an interrupted build leaves the old
    one). Nothing appears under the id until the build is complete. ``progress(i, n, row)`` is
    called after each episode.
    """
    minari = _minari()
    import gymnasium as gym

    import tactile_envs

    recipe = _recipe(dataset_id)
    if if_exists not in ("error", "skip", "overwrite"):
        raise ValueError(f"if_exists must be 'error', 'skip' or 'overwrite', got {if_exists!r}")
    n = recipe.episodes if episodes is None else int(episodes)
    if n < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes!r}")
    if not (isinstance(seed, int | np.integer) and seed >= 0):
        raise ValueError(f"seed must be an int >= 0, got {seed!r}")
    if dataset_exists(dataset_id):
        if if_exists == "skip":
            return load_dataset(dataset_id)
        if if_exists == "error":
            raise FileExistsError(
                f"dataset {dataset_id!r} already exists under {str(datasets_root())!r}: "
                "overwrite it (--overwrite) or skip it (--resume)"
            )
    kwargs = {**recipe.env_kwargs, **(env_kwargs or {})}
    pkw = {**recipe.policy_kwargs, **(policy_kwargs or {})}
    t0 = time.perf_counter()
    env = gym.make(recipe.env_id, **kwargs)
    collector = minari.DataCollector(env, record_infos=False, jpeg_encoding=False)
    try:
        trials = _grasp_trials if recipe.kind == "grasp" else _exploration_trials
        extras = _run_trials(trials(collector, recipe, int(seed), pkw), n, int(seed), progress)
        if dataset_exists(dataset_id):  # if_exists == "overwrite"
            shutil.rmtree(datasets_root() / dataset_id)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"`author_email` is set to None")
            dataset = collector.create_dataset(
                dataset_id=dataset_id,
                eval_env=env.spec,
                algorithm_name=recipe.policy,
                code_permalink=_CODE,
                author=_AUTHOR,
                description=recipe.description,
                requirements=[f"tactile-envs=={tactile_envs.__version__}"],
            )
        dataset.storage.update_episode_metadata(extras)
        dataset.storage.update_metadata(
            {
                "tactile_envs": {
                    "env_id": recipe.env_id,
                    "env_version": int(recipe.env_id.rsplit("-v", 1)[1]),
                    "env_kwargs": kwargs,
                    "policy": recipe.policy,
                    "policy_kwargs": pkw,
                    "seed": int(seed),
                    "episode_seeds": [int(seed) + i for i in range(n)],
                    "package_version": tactile_envs.__version__,
                    "build_seconds": round(time.perf_counter() - t0, 1),
                }
            }
        )
    finally:
        collector.close()
    return load_dataset(dataset_id)


#: Records one episode: ``trial(i, s)`` runs episode ``i`` (reset seed ``s``), returns its row.
_Trial = Callable[[int, int], dict[str, Any]]


def _run_trials(
    trial: _Trial,
    n: int,
    seed: int,
    progress: Callable[[int, int, dict[str, Any]], None] | None,
) -> list[dict[str, Any]]:
    """Run episodes ``0..n-1`` (seeds ``seed + i``) and return their rows; ``progress(i, n, row)``
    after each (the row with its ``seconds``)."""
    extras = []
    for i in range(n):
        t = time.perf_counter()
        row = trial(i, seed + i)
        extras.append(dict(row))
        if progress is not None:
            progress(i + 1, n, {**row, "seconds": time.perf_counter() - t})
    return extras


def _exploration_trials(
    collector: Any, recipe: DatasetRecipe, seed: int, policy_kwargs: dict[str, Any]
) -> _Trial:
    from .rollout import make_policy

    policy = make_policy(recipe.policy, collector, seed=seed, **policy_kwargs)

    def trial(i: int, s: int) -> dict[str, Any]:
        policy.reset(s)
        obs, info = collector.reset(seed=s)
        row: dict[str, Any] = {"object": str(info["object"]), "steps": 0, "return": 0.0}
        done = False
        while not done:
            action = int(np.asarray(policy.act(obs)).reshape(-1)[0])
            obs, reward, terminated, truncated, info = collector.step(action)
            row["steps"] += 1
            row["return"] += float(reward)
            done = terminated or truncated
        row.update(
            final_chamfer_norm=float(info["chamfer_norm"]),
            final_hausdorff_norm=float(info["hausdorff_norm"]),
            is_success=bool(info["is_success"]),
        )
        return row

    return trial


def _raw_action(grasp: dict[str, np.ndarray]) -> np.ndarray:
    keys = ("joint_init", "finger_velocity", "hand_position", "hand_quaternion")
    return np.concatenate([np.asarray(grasp[k], dtype=np.float64) for k in keys]).astype(np.float32)


def _grasp_trials(
    collector: Any, recipe: DatasetRecipe, seed: int, policy_kwargs: dict[str, Any]
) -> _Trial:
    from tactile_envs.objects.grasp_mugs import grasp_mug, mug_key

    from .grasping import demonstration_trial

    unknown = set(policy_kwargs) - {"max_attempts"}
    if unknown:
        raise ValueError(f"the demonstrator takes max_attempts only, got {sorted(unknown)}")
    max_attempts = int(policy_kwargs.get("max_attempts", 10))
    if max_attempts < 1:
        raise ValueError(f"max_attempts must be >= 1, got {max_attempts}")
    base = collector.unwrapped
    if getattr(base, "action_type", None) != "raw":
        raise ValueError("the demonstrator dataset records raw grasps: action_type='raw'")

    def trial(i: int, s: int) -> dict[str, Any]:
        rng = np.random.default_rng([seed, i])  # the demonstrator's draws for this trial
        best: tuple[float, np.ndarray] | None = None
        success = False
        attempts = 0
        while attempts < max_attempts and not success:
            # attempts run on the bare env (not recorded), each in this very trial
            _, info = base.reset(seed=s)
            obj = grasp_mug(mug_key(info["mug"]))
            _, grasp = demonstration_trial(obj, info["task"], rng, yaw=info["yaw"])
            action = _raw_action(grasp)
            _, reward, _, _, step_info = base.step(action)
            attempts += 1
            success = bool(step_info["is_success"])
            if best is None or reward > best[0]:
                best = (float(reward), action)
        assert best is not None
        _, info = collector.reset(seed=s)
        _, reward, _, _, step_info = collector.step(best[1])
        row = {
            "mug": str(info["mug"]),
            "task": str(info["task"]),
            "yaw": float(info["yaw"]),
            "friction": float(info["friction"]),
            "mass": float(info["mass"]),
            "attempts": attempts,
            "demonstrator_success": success,
            "return": float(reward),
            "is_success": bool(step_info["is_success"]),
        }
        if not np.isclose(reward, best[0]):
            warnings.warn(
                f"{recipe.dataset_id} trial {i} (seed {s}): the recorded grasp scored "
                f"{reward:.3f}, its attempt {best[0]:.3f} (physics not repeatable?)",
                RuntimeWarning,
                stacklevel=3,  # attributed to build_dataset (trial < _run_trials < build_dataset)
            )
        return row

    return trial


# ------------------------------------------------------------------------------------ reading
def _stack(rows: Sequence[Any]) -> Any:
    if isinstance(rows[0], dict):
        return {k: np.stack([np.asarray(r[k]) for r in rows]) for k in rows[0]}
    return np.stack([np.asarray(r) for r in rows])


def replay_observations(dataset: Any, index: int, env: Any = None) -> Any:
    """Episode ``index`` of ``dataset`` rerun: reset with its recorded seed, its actions stepped.

    Returns the observations as the dataset stores them (``T + 1`` rows; a dict of arrays for the
    Dict spaces), to compare with ``dataset[index].observations``. ``env``: the env to rerun in
    (default ``dataset.recover_environment()``, closed afterwards).
    """
    episode = dataset[index]
    meta = next(iter(dataset.storage.get_episode_metadata([int(episode.id)])))
    own = env is None
    if own:
        env = dataset.recover_environment()
    try:
        obs, _ = env.reset(seed=meta["seed"])
        rows = [obs]
        for action in episode.actions:
            obs, *_ = env.step(action)
            rows.append(obs)
    finally:
        if own:
            env.close()
    return _stack(rows)


def to_labelled_states(dataset: Any, episodes: Iterable[int] | None = None) -> Any:
    """The states of an exploration dataset labelled with the expert's action: a
    :class:`~policies.imitation.LabelledStates` (every observation but each episode's last, the
    action taken there) for :func:`policies.imitation.clone`. ``episodes``: positions in
    ``dataset`` (default all)."""
    from gymnasium import spaces

    from .imitation import LabelledStates

    if not isinstance(dataset.action_space, spaces.Discrete):
        raise ValueError(
            f"{dataset.spec.dataset_id}: labelled states are candidate indices (a Discrete action "
            f"space), this dataset's actions are {dataset.action_space}; read ds[i].actions"
        )
    picks = range(len(dataset)) if episodes is None else episodes
    obs_parts: list[dict[str, np.ndarray]] = []
    actions: list[np.ndarray] = []
    for i in picks:
        ep = dataset[int(i)]
        if not isinstance(ep.observations, dict):
            raise ValueError("to_labelled_states needs a dataset with Dict observations")
        obs_parts.append({k: np.asarray(v)[:-1] for k, v in ep.observations.items()})
        actions.append(np.asarray(ep.actions).reshape(-1))
    if not actions:
        raise ValueError("no episodes selected")
    obs = {k: np.concatenate([p[k] for p in obs_parts]) for k in obs_parts[0]}
    return LabelledStates(obs, np.concatenate(actions))


#: The candidate scorer of ``scripts/configs/ppo.yml`` (the shipped exploration agent's network).
BC_POLICY_KWARGS: dict[str, Any] = {
    "features_extractor_kwargs": {"hidden": 64, "context_dim": 64, "grid": "pool", "pool": 4},
    "vf_arch": [64],
}


def behaviour_clone(
    dataset: Any,
    *,
    holdout: int = 0,
    epochs: int = 30,
    batch_size: int = 64,
    learning_rate: float = 3e-3,
    seed: int = 0,
    policy_kwargs: dict[str, Any] | None = None,
    env: Any = None,
) -> tuple[Any, dict[str, Any]]:
    """Behaviour cloning of an exploration dataset's expert: ``(model, log)``.

    A PPO model with the permutation-equivariant candidate scorer
    (:class:`policies.extractors.CandidateActorCriticPolicy`, ``policy_kwargs`` default
    :data:`BC_POLICY_KWARGS`) is fitted by :func:`policies.imitation.clone` (cross-entropy with
    the recorded candidate index) on all episodes but the last ``holdout``; ``log`` has the loss
    per epoch (``losses``), the states used and, with a holdout, the held-out agreement with the
    expert and its chance level. ``env``: the env the model is built for (default
    ``dataset.recover_environment()``; the model keeps it, so it is not closed here). The model
    is a plain stable-baselines3 PPO: ``model.save``, :class:`policies.LearnedPolicy`, and PPO
    fine-tuning continue from it.
    """
    from stable_baselines3 import PPO

    from .extractors import CandidateActorCriticPolicy
    from .imitation import agreement, chance_agreement, clone

    n = len(dataset)
    holdout = int(holdout)
    if not 0 <= holdout < n:
        raise ValueError(f"holdout must be in [0, {n}) episodes of the dataset, got {holdout}")
    train = to_labelled_states(dataset, range(n - holdout))
    if env is None:
        env = dataset.recover_environment()
    # a small rollout buffer: PPO allocates n_steps observations (the grids are large) and BC
    # never fills it
    model = PPO(
        CandidateActorCriticPolicy,
        env,
        n_steps=64,
        batch_size=64,
        seed=seed,
        device="cpu",
        policy_kwargs=dict(BC_POLICY_KWARGS if policy_kwargs is None else policy_kwargs),
    )
    losses = clone(
        model, train, epochs=epochs, batch_size=batch_size, learning_rate=learning_rate, seed=seed
    )
    log: dict[str, Any] = {
        "losses": losses,
        "train_states": len(train),
        "train_agreement": agreement(model, train),
    }
    if holdout:
        held = to_labelled_states(dataset, range(n - holdout, n))
        log.update(
            heldout_states=len(held),
            heldout_agreement=agreement(model, held),
            chance_agreement=chance_agreement(held),
        )
    return model, log
