"""Checkpoints of a training run that survive a kill, and ``--resume`` from the newest one.

A run with ``--checkpoint-freq N`` keeps a run folder ``OUT/NAME.run/``:

* ``run.json``: the settings the run depends on (for ``scripts/train.py``: env, algorithm,
  the hyperparameter file and its SHA-256, seed, ``--batched``, ``--init-from``, the rl-zoo3
  arguments), written when the run starts; ``"finished": true`` once ``OUT/NAME.zip`` is written.
* ``ckpt-STEPS/``: every ``N`` env steps, after the policy update that ends a rollout: the
  model (``model.zip``, with the optimizer state), the ``VecNormalize`` statistics
  (``ENV/vecnormalize.pkl``, where rl-zoo3's ``--trained-agent`` looks for them), the replay
  buffer of an off-policy algorithm (``replay_buffer.pkl``) and the random states of Python,
  NumPy and torch (``rng.pkl``). Written under a temporary name and renamed into place.
* ``checkpoint.json``: the newest complete checkpoint (its folder, step count and the SHA-256
  of each file), replaced atomically after the folder is in place; older folders are removed
  after it. A kill at any moment leaves the previous checkpoint or the new one.

``--resume`` reads ``checkpoint.json``, checks every file against its SHA-256, and continues
with rl-zoo3's ``--trained-agent`` from that checkpoint to the run's total steps: the step
counter, learning-rate schedule and random states continue from the checkpoint; the training
envs are reseeded with ``seed + steps`` (the episodes that were in progress at the kill are not
restored, so a resumed run is not bit-identical to one that was never killed).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import random
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from tactile_envs.io import atomic_write_json, read_json, sha256_file

__all__ = [
    "CHECKPOINT_FILE",
    "MODEL_FILE",
    "RUN_FILE",
    "Checkpoint",
    "RunCheckpoint",
    "checkpointing",
    "commit_checkpoint",
    "finish_run",
    "latest_checkpoint",
    "run_config_differences",
    "start_run",
]

RUN_FILE = "run.json"
CHECKPOINT_FILE = "checkpoint.json"
_RNG_FILE = "rng.pkl"
_PROGRESS_KEYS = ("finished", "resumed_at")
MODEL_FILE = "model.zip"


def _rng_state() -> dict[str, Any]:
    import torch

    state = {
        "python": random.getstate(),
        "numpy": np.random.get_state(),  # noqa: NPY002 - SB3 draws minibatches from it
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_available():
        state["torch_cuda"] = torch.cuda.get_rng_state_all()
    return state


def _set_rng_state(state: dict[str, Any]) -> None:
    import torch

    random.setstate(state["python"])
    np.random.set_state(state["numpy"])  # noqa: NPY002
    torch.set_rng_state(state["torch"])
    if "torch_cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["torch_cuda"])


def _fsync_tree(folder: Path) -> None:
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            with open(path, "rb") as fh:
                os.fsync(fh.fileno())


class Checkpoint:
    """One complete checkpoint of a run folder (read from its ``checkpoint.json``)."""

    def __init__(self, run_dir: Path, record: dict[str, Any]) -> None:
        self.run_dir = run_dir
        self.record = record

    @property
    def folder(self) -> Path:
        return self.run_dir / self.record["folder"]

    @property
    def num_timesteps(self) -> int:
        return int(self.record["num_timesteps"])

    @property
    def model_path(self) -> Path:
        return self.folder / MODEL_FILE

    def verify(self) -> None:
        """Every file of the checkpoint against its SHA-256: ``ValueError`` naming the first
        that is missing or differs (a checkpoint cut short or changed since)."""
        for rel, want in self.record["files"].items():
            path = self.folder / rel
            if not path.is_file():
                raise ValueError(f"checkpoint file {str(path)!r} is missing")
            got = sha256_file(path)
            if got != want:
                raise ValueError(
                    f"checkpoint file {str(path)!r} does not match its SHA-256 in "
                    f"{str(self.run_dir / CHECKPOINT_FILE)!r} (cut short or changed)"
                )

    def rng_state(self) -> dict[str, Any]:
        with open(self.folder / _RNG_FILE, "rb") as fh:
            return pickle.load(fh)


def latest_checkpoint(run_dir: str | os.PathLike) -> Checkpoint | None:
    """The newest complete checkpoint of ``run_dir`` (``None`` if it has none yet)."""
    run_dir = Path(run_dir)
    path = run_dir / CHECKPOINT_FILE
    if not path.is_file():
        return None
    record = read_json(path, what="checkpoint record")
    keys = ("folder", "files")
    if not isinstance(record, dict) or any(k not in record for k in keys):
        raise ValueError(f"checkpoint record {str(path)!r} lacks one of {list(keys)}")
    return Checkpoint(run_dir, record)


def run_config_differences(saved: dict[str, Any], config: dict[str, Any]) -> list[str]:
    """``"key: saved -> given"`` for each setting (a key of either, but the run's own progress
    keys) where the two runs differ."""
    keys = sorted((set(saved) | set(config)) - set(_PROGRESS_KEYS))
    return [
        f"{k}: {saved.get(k)!r} -> {config.get(k)!r}" for k in keys if saved.get(k) != config.get(k)
    ]


def start_run(
    run_dir: Path, config: dict[str, Any], *, resume: bool, progress: str = "num_timesteps"
) -> Checkpoint | None:
    """Open ``run_dir`` for a run of ``config``: a fresh run writes ``run.json`` (refusing a
    folder that holds an unfinished run unless ``resume``); ``resume`` checks the saved settings
    (``ValueError`` listing the keys that differ), verifies the newest checkpoint and returns it
    (``None`` if the run was killed before its first), recording its ``progress`` field in
    ``run.json``'s ``resumed_at``."""
    run_file = run_dir / RUN_FILE
    saved = read_json(run_file, what="run settings") if run_file.is_file() else None
    if not resume:
        if saved is not None and not saved.get("finished"):
            raise ValueError(
                f"{str(run_dir)!r} holds an unfinished run: pass --resume to continue it, or "
                "another --out/--name"
            )
        if run_dir.exists():
            shutil.rmtree(run_dir)
        run_dir.mkdir(parents=True)
        atomic_write_json(run_file, {**config, "finished": False, "resumed_at": []}, indent=1)
        return None
    if saved is None:
        raise ValueError(f"--resume: {str(run_dir)!r} holds no run ({RUN_FILE} is missing)")
    if saved.get("finished"):
        raise ValueError(f"--resume: the run in {str(run_dir)!r} has finished; nothing to resume")
    diff = run_config_differences(saved, config)
    if diff:
        raise ValueError(
            f"--resume: {str(run_dir)!r} is a run of other settings: " + "; ".join(diff)
        )
    ckpt = latest_checkpoint(run_dir)
    if ckpt is not None:
        ckpt.verify()
        saved["resumed_at"] = [*saved.get("resumed_at", []), ckpt.record.get(progress)]
        atomic_write_json(run_file, saved, indent=1)
    return ckpt


def finish_run(run_dir: Path) -> list[int]:
    """Mark the run finished (its model is written); returns where it was resumed (the
    checkpoints' progress fields)."""
    run_file = run_dir / RUN_FILE
    saved = read_json(run_file, what="run settings")
    saved["finished"] = True
    atomic_write_json(run_file, saved, indent=1)
    return list(saved.get("resumed_at", []))


class RunCheckpoint(BaseCallback):
    """An SB3 callback that writes a checkpoint of the run every ``every`` env steps.

    ``resume_from``: the checkpoint the run continues (its step count becomes the model's, its
    random states are restored and the training envs reseeded with ``seed + steps``).
    """

    def __init__(
        self,
        run_dir: str | os.PathLike,
        every: int,
        *,
        env_name: str,
        seed: int,
        resume_from: Checkpoint | None = None,
    ) -> None:
        super().__init__(verbose=0)
        self.run_dir = Path(run_dir)
        self.every = int(every)
        self.env_name = env_name
        self.seed = int(seed)
        self.resume_from = resume_from
        self.last_saved = 0

    def _on_training_start(self) -> None:
        ckpt = self.resume_from
        if ckpt is None:
            return
        steps = ckpt.num_timesteps
        self.model.num_timesteps = steps
        # the schedule's progress counts the whole run (rl-zoo3 passes the total as -n)
        self.model._update_current_progress_remaining(steps, self.model._total_timesteps)
        _set_rng_state(ckpt.rng_state())
        env = self.model.get_env()
        env.seed(self.seed + steps)
        self.model._last_obs = env.reset()
        self.model._last_episode_starts = np.ones((env.num_envs,), dtype=bool)
        self.last_saved = steps

    def _on_rollout_start(self) -> None:
        # after the update of the last rollout: the model is consistent with the step count
        if self.model.num_timesteps - self.last_saved >= self.every:
            self.save()

    def _on_step(self) -> bool:
        return True

    def save(self) -> Path:
        """Write a checkpoint at the model's step count; returns its folder."""
        steps = int(self.model.num_timesteps)

        def fill(folder: Path) -> None:
            self.model.save(folder / MODEL_FILE)
            vec_normalize = self.model.get_vec_normalize_env()
            if vec_normalize is not None:
                (folder / self.env_name).mkdir()
                vec_normalize.save(str(folder / self.env_name / "vecnormalize.pkl"))
            if getattr(self.model, "replay_buffer", None) is not None:
                self.model.save_replay_buffer(folder / "replay_buffer.pkl")
            with open(folder / _RNG_FILE, "wb") as fh:
                pickle.dump(_rng_state(), fh)

        final = commit_checkpoint(self.run_dir, f"ckpt-{steps}", fill, num_timesteps=steps)
        self.last_saved = steps
        return final


def commit_checkpoint(
    run_dir: str | os.PathLike, name: str, fill: Callable[[Path], None], **fields: Any
) -> Path:
    """Write one checkpoint: ``fill(folder)`` writes its files into a temporary folder, which is
    synced and renamed to ``run_dir/name``; then ``checkpoint.json`` (``folder``, the SHA-256 of
    each file and ``fields``) is replaced atomically, and older checkpoint folders are removed.
    Returns the folder."""
    run_dir = Path(run_dir)
    tmp = run_dir / f".{name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    fill(tmp)
    _fsync_tree(tmp)
    final = run_dir / name
    if final.exists():  # a checkpoint of the same name that a kill left unrecorded
        shutil.rmtree(final)
    os.replace(tmp, final)
    files = {
        p.relative_to(final).as_posix(): sha256_file(p)
        for p in sorted(final.rglob("*"))
        if p.is_file()
    }
    atomic_write_json(
        run_dir / CHECKPOINT_FILE, {"folder": name, "files": files, **fields}, indent=1
    )
    for old in run_dir.iterdir():  # the run folder holds checkpoint folders only
        if old.is_dir() and old.name != name:
            shutil.rmtree(old, ignore_errors=True)
    return final


@contextlib.contextmanager
def checkpointing(callback: RunCheckpoint | None) -> Iterator[None]:
    """rl-zoo3's training loop runs with ``callback`` among its callbacks meanwhile."""
    if callback is None:
        yield
        return
    from rl_zoo3.exp_manager import ExperimentManager

    old = ExperimentManager.learn

    def learn(self: Any, model: Any) -> None:
        self.callbacks.append(callback)
        return old(self, model)

    ExperimentManager.learn = learn
    try:
        yield
    finally:
        ExperimentManager.learn = old
