"""Train a stable-baselines3 agent on a tactile-envs environment from a YAML config.

The config follows rl-baselines3-zoo's hyperparameter files: one mapping per env id with
``n_timesteps``, ``policy``, ``n_envs``, ``env_kwargs``, ``policy_kwargs`` and the algorithm's
own hyperparameters at the same level, plus ``algo`` (one file per experiment here, not per
algorithm) and a few training-loop keys. Every key is checked: a misspelt key is rejected with
its name and the allowed ones, before anything is built.

    python scripts/train.py --config scripts/configs/exploration_smoke.yaml --seed 0
    python scripts/train.py --config scripts/configs/exploration_full.yaml \\
        --out assets/checkpoints --name exploration_ppo --n-timesteps 20000
    python scripts/train.py --config scripts/configs/exploration_full.yaml \\
        --init-from assets/checkpoints/exploration_ppo.zip --n-timesteps 60000 --name more

``--init-from`` (rl-zoo3's ``--trained-agent``) starts from the weights and optimizer state of a
saved model of the same algorithm and architecture and trains ``n_timesteps`` more; the
learning-rate schedule starts again, and the manifest records the parent model's file, SHA-256
and timesteps (``init_from``) and the total (``total_timesteps``).

Outputs: ``OUT/NAME.zip`` (the SB3 model) and ``OUT/NAME.json`` (the manifest: command, seed,
config, package versions, wall time, the model's SHA-256, final evaluation against a random
policy: final normalised Chamfer/Hausdorff on ``TactileExploration-v0``, mean return on other envs;
``final_eval`` is null until that evaluation has finished), written as one
consistent pair by :func:`tactile_envs.io.atomic_save_pair` (a kill at any moment leaves the old
pair or the new one; the manifest's ``model_sha256`` is checked on loading); TensorBoard logs,
periodic checkpoints and the EvalCallback's best model and ``evaluations.npz`` under
``--log-dir``.

Config keys (besides the algorithm's constructor arguments, e.g. ``learning_rate``, ``n_steps``,
``batch_size``, ``gamma``, ``buffer_size``):

| key | default | meaning |
|---|---|---|
| algo | (required) | ppo, a2c, dqn, sac, td3, maskable_ppo (sb3-contrib) |
| n_timesteps | (required) | environment steps to train |
| policy | MultiInputPolicy | an SB3 policy name or one of ``policies.extractors.POLICY_CLASSES`` |
| policy_kwargs | {} | ``features_extractor_kwargs``, ``vf_arch``, ``net_arch``, ``activation_fn`` |
| n_envs | 1 | parallel training envs |
| vec_env | dummy | dummy or subproc |
| env_kwargs | {} | kwargs of ``gymnasium.make(env_id, ...)`` |
| eval_env_kwargs | {} | overrides of env_kwargs for the evaluation env (e.g. another object) |
| reward_scale | 1.0 | multiplies the training reward (the env's reward is a small error decrease) |
| eval_freq | 0 | timesteps between EvalCallback runs (0: none) |
| n_eval_episodes | 5 | episodes per EvalCallback run |
| save_freq | 0 | timesteps between checkpoints (0: none) |
| final_eval_episodes | 5 | seeded episodes of the final learned-vs-random comparison (0: none) |

``learning_rate`` (and ``clip_range``) may be ``lin_<value>`` for a linear decay to 0 (the zoo's
convention).
"""

from __future__ import annotations

import argparse
import functools
import inspect
import json
import os
import platform
import shlex
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import yaml

from policies.learned import sb3_algorithms
from tactile_envs.io import atomic_save_pair, atomic_write_json, read_pair_manifest, sha256_file

__all__ = [
    "ALGOS",
    "CONFIG_KEYS",
    "ConfigError",
    "TrainResult",
    "build_model",
    "load_config",
    "main",
    "train",
]

#: Training-loop keys of a config (all other keys are algorithm hyperparameters).
CONFIG_KEYS: dict[str, Any] = {
    "algo": None,
    "n_timesteps": None,
    "policy": "MultiInputPolicy",
    "policy_kwargs": {},
    "n_envs": 1,
    "vec_env": "dummy",
    "env_kwargs": {},
    "eval_env_kwargs": {},
    "reward_scale": 1.0,
    "eval_freq": 0,
    "n_eval_episodes": 5,
    "save_freq": 0,
    "final_eval_episodes": 5,
}
_SET_BY_SCRIPT = ("env", "seed", "tensorboard_log", "verbose", "device")


class ConfigError(ValueError):
    """A malformed training config; the message names the bad key and what is allowed."""


ALGOS: dict[str, type] = sb3_algorithms()


# ---------------------------------------------------------------------- config
def load_config(path: str | os.PathLike, env_id: str | None = None) -> tuple[str, dict[str, Any]]:
    """Read and validate a YAML config; returns ``(env_id, config)`` with defaults filled in.

    Raises :class:`ConfigError` (a ``ValueError``) naming the bad key or value.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    with open(path) as f:
        try:
            data = yaml.safe_load(f)
        except yaml.YAMLError as e:
            raise ConfigError(f"config {str(path)!r} is not valid YAML: {e}") from None
    if not isinstance(data, dict) or not data:
        raise ConfigError(f"config {str(path)!r} must map env ids to settings, got {data!r}")
    if env_id is None:
        if len(data) != 1:
            raise ConfigError(
                f"config {str(path)!r} has several env ids {sorted(data)}; choose one with --env"
            )
        env_id = next(iter(data))
    if env_id not in data:
        raise ConfigError(f"env id {env_id!r} not in config {str(path)!r}; it has {sorted(data)}")
    return env_id, validate_config(env_id, data[env_id], where=f"{path}:{env_id}")


def validate_config(env_id: str, raw: Any, where: str = "config") -> dict[str, Any]:
    """Check every key of one env's settings and fill in the defaults of :data:`CONFIG_KEYS`."""
    import tactile_envs  # noqa: F401 - registers the env ids

    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: settings must be a mapping, got {raw!r}")
    for key in raw:
        if not isinstance(key, str):
            raise ConfigError(f"{where}: keys must be strings, got {key!r}")
    try:
        spec = gym.spec(env_id)
    except gym.error.Error:
        raise ConfigError(
            f"{where}: unknown env id {env_id!r}; registered tactile envs: "
            f"{sorted(k for k in gym.registry if 'Tactile' in k or 'Grasp' in k)}"
        ) from None
    cfg = {k: (dict(v) if isinstance(v, dict) else v) for k, v in CONFIG_KEYS.items()}
    cfg.update(raw)
    algo = cfg["algo"]
    if algo not in ALGOS:
        raise ConfigError(f"{where}: key 'algo' must be one of {sorted(ALGOS)}, got {algo!r}")
    algo_cls = ALGOS[algo]
    allowed_hp = _constructor_args(algo_cls)
    hyper = {k: v for k, v in raw.items() if k not in CONFIG_KEYS}
    for key in hyper:
        if key in _SET_BY_SCRIPT:
            raise ConfigError(f"{where}: key {key!r} is set by train.py, not by the config")
        if key not in allowed_hp:
            raise ConfigError(
                f"{where}: unknown key {key!r} for algo {algo!r}; allowed: training keys "
                f"{sorted(CONFIG_KEYS)} and {algo_cls.__name__} hyperparameters "
                f"{sorted(allowed_hp)}"
            )
    n = cfg["n_timesteps"]
    if isinstance(n, float) and n.is_integer():
        n = int(n)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"{where}: key 'n_timesteps' must be an integer >= 1, got {n!r}")
    cfg["n_timesteps"] = n
    for key in ("n_envs", "n_eval_episodes"):
        v = cfg[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"{where}: key {key!r} must be an integer >= 1, got {v!r}")
    for key in ("eval_freq", "save_freq", "final_eval_episodes"):
        v = cfg[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ConfigError(f"{where}: key {key!r} must be an integer >= 0, got {v!r}")
    if cfg["vec_env"] not in ("dummy", "subproc"):
        raise ConfigError(
            f"{where}: key 'vec_env' must be 'dummy' or 'subproc', got {cfg['vec_env']!r}"
        )
    rs = cfg["reward_scale"]
    if isinstance(rs, bool) or not isinstance(rs, int | float) or not np.isfinite(rs) or rs <= 0:
        raise ConfigError(f"{where}: key 'reward_scale' must be a number > 0, got {rs!r}")
    for key in ("env_kwargs", "eval_env_kwargs", "policy_kwargs"):
        if cfg[key] is None:
            cfg[key] = {}
        if not isinstance(cfg[key], dict):
            raise ConfigError(f"{where}: key {key!r} must be a mapping, got {cfg[key]!r}")
    env_args = _env_kwargs_allowed(spec)
    if env_args is not None:
        for key in ("env_kwargs", "eval_env_kwargs"):
            for k in cfg[key]:
                if k not in env_args:
                    raise ConfigError(
                        f"{where}: unknown key {key}.{k} for {env_id}; allowed: {sorted(env_args)}"
                    )
    _policy(cfg["policy"], where)
    _policy_kwargs(cfg["policy_kwargs"], where)
    for key in ("learning_rate", "clip_range"):
        if key in hyper:
            _schedule(hyper[key], f"{where}: key {key!r}")
    return cfg


def _constructor_args(cls: type) -> set[str]:
    params = inspect.signature(cls.__init__).parameters
    return {k for k, p in params.items() if k != "self" and p.kind is not p.VAR_KEYWORD}


def _env_kwargs_allowed(spec: Any) -> set[str] | None:
    entry = spec.entry_point
    try:
        if isinstance(entry, str):
            mod, name = entry.split(":")
            entry = getattr(__import__(mod, fromlist=[name]), name)
        params = inspect.signature(entry).parameters
    except (ImportError, AttributeError, ValueError, TypeError):
        return None
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return None
    # gymnasium.make's own kwargs
    return set(params) - {"self"} | {"max_episode_steps", "disable_env_checker"}


def _policy(name: Any, where: str) -> Any:
    from policies.extractors import POLICY_CLASSES

    sb3_names = ("MlpPolicy", "MultiInputPolicy", "CnnPolicy")
    if name in sb3_names:
        return name
    if isinstance(name, str) and POLICY_CLASSES.get(name) is not None:
        return POLICY_CLASSES[name]
    known = [*sb3_names, *(k for k, v in POLICY_CLASSES.items() if v is not None)]
    raise ConfigError(f"{where}: key 'policy' must be one of {known}, got {name!r}")


_ACTIVATIONS = ("relu", "tanh", "elu", "leaky_relu")


def _policy_kwargs(raw: dict[str, Any], where: str) -> dict[str, Any]:
    """YAML policy_kwargs -> SB3 policy_kwargs (names of classes resolved)."""
    from torch import nn

    from policies import extractors

    out = dict(raw)
    if "activation_fn" in out:
        act = out["activation_fn"]
        table = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}
        if act not in table:
            raise ConfigError(
                f"{where}: key policy_kwargs.activation_fn must be one of {_ACTIVATIONS}, "
                f"got {act!r}"
            )
        out["activation_fn"] = table[act]
    if "features_extractor_class" in out:
        name = out["features_extractor_class"]
        if name != "CandidateSetExtractor":
            raise ConfigError(
                f"{where}: key policy_kwargs.features_extractor_class must be "
                f"'CandidateSetExtractor', got {name!r}"
            )
        out["features_extractor_class"] = extractors.CandidateSetExtractor
    fe_kwargs = out.get("features_extractor_kwargs", {})
    if not isinstance(fe_kwargs, dict):
        raise ConfigError(f"{where}: key policy_kwargs.features_extractor_kwargs must be a mapping")
    allowed = _constructor_args(extractors.CandidateSetExtractor) - {"observation_space"}
    for k in fe_kwargs:
        if k not in allowed:
            raise ConfigError(
                f"{where}: unknown key policy_kwargs.features_extractor_kwargs.{k}; "
                f"allowed: {sorted(allowed)}"
            )
    return out


def _schedule(value: Any, what: str) -> float | Callable[[float], float]:
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            v0 = float(value[4:])
        except ValueError:
            raise ConfigError(f"{what} must be a number or 'lin_<number>', got {value!r}") from None
        return functools.partial(_linear, v0)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{what} must be a number or 'lin_<number>', got {value!r}")
    return float(value)


def _linear(v0: float, progress_remaining: float) -> float:
    return progress_remaining * v0


# ---------------------------------------------------------------------- envs
class ScaleReward(gym.RewardWrapper):
    """Multiply the reward by a constant (the error decrease per touch is ~1e-3)."""

    def __init__(self, env: gym.Env, scale: float) -> None:
        super().__init__(env)
        self.scale = float(scale)

    def reward(self, reward: float) -> float:
        return float(reward) * self.scale

    def action_masks(self) -> np.ndarray:
        return np.asarray(self.env.unwrapped.action_masks(), dtype=bool)


class EndOnTouchError(gym.Wrapper):
    """End the episode (truncated) when the env raises on an unexecutable approach line.

    A guard for training only: ``TactileExploration-v0`` currently raises ``ValueError("need 0 <
    standoff < max_travel ...")`` when a candidate lies on the far boundary of the region of
    interest (zero travel left beyond the target). Such a step changes no state, so the episode
    is cut there (``info["touch_error"]``) instead of killing a long training run. Any other
    exception propagates. ``self.errors`` counts the cut episodes.
    """

    _MESSAGE = "need 0 < standoff < max_travel"

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.errors = 0
        self._last_obs: Any = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        try:
            obs, reward, terminated, truncated, info = self.env.step(action)
        except ValueError as e:
            if self._MESSAGE not in str(e):
                raise
            self.errors += 1
            return self._last_obs, 0.0, False, True, {"touch_error": str(e)}
        self._last_obs = obs
        return obs, reward, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        return np.asarray(self.env.unwrapped.action_masks(), dtype=bool)


def _training_wrappers(env: gym.Env, scale: float = 1.0) -> gym.Env:
    return ScaleReward(EndOnTouchError(env), scale)


def _make_env(env_id: str, **kwargs: Any) -> gym.Env:
    import torch

    import tactile_envs  # noqa: F401

    torch.set_num_threads(1)  # workers (SubprocVecEnv) share 2 cores with the learner
    return gym.make(env_id, **kwargs)


def make_env(
    env_id: str,
    env_kwargs: dict[str, Any],
    *,
    n_envs: int = 1,
    seed: int = 0,
    reward_scale: float = 1.0,
    vec_env: str = "dummy",
    monitor_dir: str | None = None,
) -> Any:
    """A monitored, seeded SB3 ``VecEnv`` (``make_vec_env``), reward scaled, touch errors cut."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    return make_vec_env(
        functools.partial(_make_env, env_id),
        n_envs=n_envs,
        seed=seed,
        env_kwargs=env_kwargs,
        monitor_dir=monitor_dir,
        wrapper_class=_training_wrappers,
        wrapper_kwargs={"scale": reward_scale},
        vec_env_cls=cls,
    )


# ---------------------------------------------------------------------- callbacks
def _progress_callback(total: int) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class TqdmProgress(BaseCallback):
        """A plain tqdm bar (SB3's own needs the ``rich`` package)."""

        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, desc="timesteps", unit="step", dynamic_ncols=True)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return TqdmProgress()


def _time_limit_callback(seconds: float) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class WallClockLimit(BaseCallback):
        """Stop training after ``seconds`` of wall time (the model is then saved as usual)."""

        def _on_training_start(self) -> None:
            self.t0 = time.perf_counter()
            self.stopped = False

        def _on_step(self) -> bool:
            if time.perf_counter() - self.t0 > seconds:
                self.stopped = True
                return False
            return True

    return WallClockLimit()


# ---------------------------------------------------------------------- training
class TrainResult(dict):
    """The manifest written next to the model (a dict), with ``model_path``/``manifest_path``."""

    @property
    def model_path(self) -> Path:
        return Path(self["model_path"])

    @property
    def manifest_path(self) -> Path:
        return Path(self["manifest_path"])


def train(
    config_path: str | os.PathLike,
    *,
    env_id: str | None = None,
    seed: int = 0,
    n_timesteps: int | None = None,
    out: str | os.PathLike | None = None,
    name: str | None = None,
    log_dir: str | os.PathLike | None = None,
    progress: bool = True,
    device: str = "cpu",
    verbose: int = 0,
    command: str | None = None,
    time_limit_s: float | None = None,
    init_from: str | os.PathLike | None = None,
    verify: bool = True,
) -> TrainResult:
    """Train from a config; returns the manifest (also written to ``OUT/NAME.json``).

    ``time_limit_s`` stops training after that much wall time (a shared machine's budget); the
    manifest then records ``stopped_by_time_limit`` and the timesteps actually done.
    ``init_from`` is a saved model (``.zip``) of the same algorithm and policy architecture to
    continue from (see the module docstring); ``verify=False`` (``--no-verify``) skips checking
    it against its manifest's SHA-256.
    """
    import torch

    env_id, cfg = load_config(config_path, env_id)
    if n_timesteps is not None:
        if isinstance(n_timesteps, bool) or not isinstance(n_timesteps, int) or n_timesteps < 1:
            raise ValueError(f"n_timesteps must be an integer >= 1, got {n_timesteps!r}")
        cfg["n_timesteps"] = n_timesteps
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    stem = Path(config_path).stem
    name = name or stem
    out = Path(out) if out is not None else Path("outputs/train") / name
    log_dir = Path(log_dir) if log_dir is not None else Path("outputs/train") / name / "logs"
    out.mkdir(parents=True, exist_ok=True)
    log_dir.mkdir(parents=True, exist_ok=True)
    if time_limit_s is not None and not (np.isfinite(time_limit_s) and time_limit_s > 0):
        raise ValueError(f"time_limit_s must be a finite number > 0, got {time_limit_s!r}")
    torch.set_num_threads(1)
    parent = None
    if init_from is not None:
        if not verify:
            print(
                f"train.py: WARNING: --no-verify: {str(init_from)!r} is NOT checked against its "
                "manifest's SHA-256",
                file=sys.stderr,
            )
        parent = _parent_model(init_from, cfg["algo"], verify=verify)

    algo_cls = ALGOS[cfg["algo"]]
    env_kwargs = dict(cfg["env_kwargs"])
    eval_kwargs = {**env_kwargs, **cfg["eval_env_kwargs"]}
    env = make_env(
        env_id,
        env_kwargs,
        n_envs=cfg["n_envs"],
        seed=seed,
        reward_scale=cfg["reward_scale"],
        vec_env=cfg["vec_env"],
        monitor_dir=str(log_dir / "monitor"),
    )
    eval_env = None
    try:
        tb_dir = str(log_dir / "tb") if _has_tensorboard() else None
        if tb_dir is None:
            print("train.py: tensorboard is not installed; no TensorBoard logs", file=sys.stderr)
        model = build_model(
            cfg, env, seed=seed, device=device, verbose=verbose, tensorboard_log=tb_dir
        )
        if parent is not None:
            _load_parent(model, parent)
        callbacks = []
        limit = _time_limit_callback(time_limit_s) if time_limit_s is not None else None
        if limit is not None:
            callbacks.append(limit)
        if progress:
            callbacks.append(_progress_callback(cfg["n_timesteps"]))
        if cfg["save_freq"]:
            from stable_baselines3.common.callbacks import CheckpointCallback

            callbacks.append(
                CheckpointCallback(
                    max(cfg["save_freq"] // cfg["n_envs"], 1),
                    str(log_dir / "checkpoints"),
                    name_prefix=name,
                )
            )
        if cfg["eval_freq"]:
            eval_env = make_env(
                env_id, eval_kwargs, seed=seed + 10_000, reward_scale=cfg["reward_scale"]
            )
            if cfg["algo"] == "maskable_ppo":
                from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback as Eval
            else:
                from stable_baselines3.common.callbacks import EvalCallback as Eval
            callbacks.append(
                Eval(
                    eval_env,
                    n_eval_episodes=cfg["n_eval_episodes"],
                    eval_freq=max(cfg["eval_freq"] // cfg["n_envs"], 1),
                    best_model_save_path=str(log_dir / "best"),
                    log_path=str(log_dir / "eval"),
                    deterministic=True,
                    verbose=verbose,
                )
            )
        t0 = time.perf_counter()
        model.learn(cfg["n_timesteps"], callback=callbacks, tb_log_name=name)
        wall = time.perf_counter() - t0
        touch_errors = int(sum(env.get_attr("errors")))
    finally:
        env.close()
        if eval_env is not None:
            eval_env.close()

    model_path = out / f"{name}.zip"
    manifest_path = out / f"{name}.json"
    manifest = TrainResult(
        format="tactile-envs/sb3-model",
        format_version=1,
        algo=cfg["algo"],
        algo_class=f"{algo_cls.__module__}.{algo_cls.__name__}",
        env_id=env_id,
        env_kwargs=env_kwargs,
        eval_env_kwargs=eval_kwargs,
        seed=seed,
        n_timesteps=cfg["n_timesteps"],
        num_timesteps_done=int(model.num_timesteps),
        init_from=parent,
        total_timesteps=int(model.num_timesteps) + (parent["num_timesteps"] if parent else 0),
        time_limit_s=time_limit_s,
        stopped_by_time_limit=bool(limit is not None and limit.stopped),
        episodes_cut_by_touch_errors=touch_errors,
        wall_time_s=round(wall, 1),
        command=command
        or _equivalent_command(
            config_path, env_id, seed, n_timesteps, out, name, log_dir, time_limit_s, init_from
        ),
        config_path=str(config_path),
        config=_jsonable(cfg),
        versions=_versions(),
        created_utc=datetime.now(UTC).isoformat(timespec="seconds"),
        log_dir=str(log_dir),
        tensorboard_log=tb_dir,
        final_eval=None,
    )
    # The model and its manifest as one pair (a kill leaves the old pair or the new one); the
    # final evaluation is added to the manifest afterwards (same model, same SHA-256).
    manifest.update(atomic_save_pair(model_path, model.save, dict(manifest), manifest_path))
    if cfg["final_eval_episodes"]:
        manifest["final_eval"] = evaluate_against_random(
            model, env_id, eval_kwargs, seeds=range(cfg["final_eval_episodes"])
        )
        atomic_write_json(manifest_path, dict(manifest), indent=1)
    manifest["model_path"] = str(model_path)
    manifest["manifest_path"] = str(manifest_path)
    return manifest


def _parent_model(path: str | os.PathLike, algo: str, *, verify: bool = True) -> dict[str, Any]:
    """Facts of the model ``--init-from`` names; clear errors for a missing or foreign file.

    With ``verify`` the model must match its manifest's SHA-256 (when it has a manifest).
    """
    import zipfile

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--init-from: no model file at {str(p)!r}")
    try:
        with zipfile.ZipFile(p) as zf:
            data = json.loads(zf.read("data").decode())
    except (zipfile.BadZipFile, KeyError, ValueError, UnicodeDecodeError):
        raise ValueError(
            f"--init-from: {str(p)!r} is not a stable-baselines3 model file (a .zip with 'data')"
        ) from None
    done = data.get("num_timesteps", 0)
    info: dict[str, Any] = {
        "path": str(p),
        "sha256": sha256_file(p),
        "num_timesteps": int(done) if isinstance(done, int) else 0,
    }
    m = read_pair_manifest(p, verify=verify)  # ValueError naming the file: bad JSON, bad SHA
    if m is not None:
        try:
            info["num_timesteps"] = int(m.get("total_timesteps", m["num_timesteps_done"]))
            info["command"] = m.get("command")  # how the parent itself was made
            if m.get("init_from"):
                info["parent"] = m["init_from"]  # the whole lineage
        except (KeyError, TypeError, ValueError):
            pass  # the model file itself is what counts
        if m.get("algo") not in (None, algo):
            raise ValueError(
                f"--init-from: {str(p)!r} is a {m['algo']!r} model, the config trains {algo!r}"
            )
    return info


def _load_parent(model: Any, parent: dict[str, Any]) -> None:
    """Copy the parent's policy (and optimizer) parameters into ``model``; shapes must match."""
    try:
        model.set_parameters(parent["path"], exact_match=True, device=model.device)
    except (RuntimeError, ValueError, KeyError) as exc:
        raise ValueError(
            f"--init-from: {parent['path']!r} does not match the config's algorithm and policy "
            f"architecture ({type(exc).__name__}: {str(exc).splitlines()[0][:300]})"
        ) from None


def _has_tensorboard() -> bool:
    import importlib.util

    return importlib.util.find_spec("tensorboard") is not None


def build_model(
    cfg: dict[str, Any],
    env: Any,
    *,
    seed: int = 0,
    device: str = "cpu",
    verbose: int = 0,
    tensorboard_log: str | None = None,
) -> Any:
    """The SB3 model of a validated config (from :func:`load_config`) on ``env``."""
    hyper = {k: v for k, v in cfg.items() if k not in CONFIG_KEYS}
    for key in ("learning_rate", "clip_range"):
        if key in hyper:
            hyper[key] = _schedule(hyper[key], key)
    return ALGOS[cfg["algo"]](
        _policy(cfg["policy"], "config"),
        env,
        seed=seed,
        device=device,
        verbose=verbose,
        tensorboard_log=tensorboard_log,
        policy_kwargs=_policy_kwargs(cfg["policy_kwargs"], "config"),
        **hyper,
    )


def evaluate_against_random(
    model: Any, env_id: str, env_kwargs: dict[str, Any], seeds: Any
) -> dict[str, Any]:
    """Seeded episodes of the trained model and of :class:`policies.RandomTouch` (same seeds).

    Reports the env's unscaled metrics: mean final normalised Chamfer and Hausdorff distance,
    mean return (sum of error decreases), and the learned-minus-random differences.
    """
    from policies import RandomTouch, run_episode
    from policies.learned import LearnedPolicy

    if env_id != "TactileExploration-v0":
        return _returns_against_random(model, env_id, env_kwargs, seeds)
    env = _make_env(env_id, **env_kwargs)
    seeds = [int(s) for s in seeds]
    out: dict[str, Any] = {"seeds": seeds}
    try:
        for label, pol in (
            ("learned", LearnedPolicy(model, action_space=env.action_space)),
            ("random", RandomTouch.for_env(env)),
        ):
            finals, returns, hd = [], [], []
            for s in seeds:
                rows = run_episode(env, pol, seed=s)
                finals.append(rows[-1]["chamfer_norm"])
                hd.append(rows[-1]["hausdorff_norm"])
                returns.append(sum(r.get("reward", 0.0) for r in rows))
            out[label] = {
                "final_chamfer_norm": float(np.mean(finals)),
                "final_hausdorff_norm": float(np.mean(hd)),
                "return": float(np.mean(returns)),
                "per_seed_final_chamfer_norm": [float(v) for v in finals],
            }
    finally:
        env.close()
    out["chamfer_norm_learned_minus_random"] = (
        out["learned"]["final_chamfer_norm"] - out["random"]["final_chamfer_norm"]
    )
    return out


def _returns_against_random(
    model: Any, env_id: str, env_kwargs: dict[str, Any], seeds: Any
) -> dict[str, Any]:
    """Mean return of the model (deterministic) and of uniform random actions, same seeds."""
    env = _make_env(env_id, **env_kwargs)
    seeds = [int(s) for s in seeds]
    out: dict[str, Any] = {"seeds": seeds}
    try:
        for label in ("learned", "random"):
            returns = []
            for s in seeds:
                obs, _ = env.reset(seed=s)
                env.action_space.seed(s)
                total, done = 0.0, False
                while not done:
                    if label == "learned":
                        action, _ = model.predict(obs, deterministic=True)
                    else:
                        action = env.action_space.sample()
                    obs, reward, terminated, truncated, _ = env.step(action)
                    total += float(reward)
                    done = terminated or truncated
                returns.append(total)
            out[label] = {"return": float(np.mean(returns)), "per_seed_return": returns}
    finally:
        env.close()
    return out


# ---------------------------------------------------------------------- files
def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, str | int | float | bool) or v is None:
        return v
    return repr(v)


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in (
        "tactile-envs",
        "stable-baselines3",
        "sb3-contrib",
        "torch",
        "gymnasium",
        "numpy",
        "mujoco",
    ):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _equivalent_command(
    config_path: Any,
    env_id: str,
    seed: int,
    n_timesteps: int | None,
    out: Path,
    name: str,
    log_dir: Path,
    time_limit_s: float | None,
    init_from: Any = None,
) -> str:
    """The ``scripts/train.py`` command line that repeats a :func:`train` call."""
    args = ["python", "scripts/train.py", "--config", str(config_path), "--env", env_id]
    args += ["--seed", str(seed)]
    if n_timesteps is not None:
        args += ["--n-timesteps", str(n_timesteps)]
    args += ["--out", str(out), "--name", name, "--log-dir", str(log_dir)]
    if time_limit_s is not None:
        args += ["--time-limit-min", f"{time_limit_s / 60.0:g}"]
    if init_from is not None:
        args += ["--init-from", str(init_from)]
    return shlex.join(args)


def _command_line() -> str:
    argv = [Path(sys.argv[0]).as_posix(), *sys.argv[1:]]
    if argv[0].endswith("train.py"):
        argv[0] = "scripts/train.py"
    return shlex.join(["python", *argv])


# ---------------------------------------------------------------------- CLI
def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", required=True, help="YAML hyperparameter file")
    p.add_argument("--env", default=None, help="env id in the config (if it has several)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-timesteps", type=int, default=None, help="override n_timesteps")
    p.add_argument("--out", default=None, help="folder of NAME.zip and NAME.json")
    p.add_argument("--name", default=None, help="model name (default: the config's stem)")
    p.add_argument("--log-dir", default=None, help="TensorBoard, checkpoints, eval logs")
    p.add_argument("--device", default="cpu")
    p.add_argument(
        "--time-limit-min", type=float, default=None, help="stop after this many minutes"
    )
    p.add_argument(
        "--init-from",
        default=None,
        help="saved model (.zip) of the same algorithm and architecture to continue training",
    )
    p.add_argument(
        "--no-verify",
        action="store_true",
        help="do not check the --init-from model against its manifest's SHA-256 (warns)",
    )
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--verbose", type=int, default=0)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    command = (
        _command_line()
        if argv is None
        else shlex.join(["python", "scripts/train.py", *[str(a) for a in argv]])
    )
    result = train(
        args.config,
        env_id=args.env,
        seed=args.seed,
        n_timesteps=args.n_timesteps,
        out=args.out,
        name=args.name,
        log_dir=args.log_dir,
        progress=not args.no_progress,
        device=args.device,
        verbose=args.verbose,
        command=command,
        time_limit_s=None if args.time_limit_min is None else 60.0 * args.time_limit_min,
        init_from=args.init_from,
        verify=not args.no_verify,
    )
    fe = result["final_eval"]
    print(f"model: {result.model_path} ({result['model_bytes'] / 1024:.0f} KiB)")
    print(
        f"manifest: {result.manifest_path}; trained {result['num_timesteps_done']} steps in "
        f"{result['wall_time_s']:.0f} s"
    )
    if fe and "final_chamfer_norm" in fe["learned"]:
        print(
            f"final normalised Chamfer over seeds {fe['seeds']}: learned "
            f"{fe['learned']['final_chamfer_norm']:.4f}, random "
            f"{fe['random']['final_chamfer_norm']:.4f}"
        )
    elif fe:
        print(
            f"mean return over seeds {fe['seeds']}: learned {fe['learned']['return']:.4f}, "
            f"random {fe['random']['return']:.4f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
