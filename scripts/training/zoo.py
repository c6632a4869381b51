"""rl-zoo3 (``rl_zoo3==2.9.2``, the ``train`` extra) as the training front end.

:func:`run_zoo` runs ``python -m rl_zoo3.train`` in this process (same arguments, same log
folder layout ``LOG/ALGO/ENV_N/``) and returns where the model and the saved hyperparameters
are; :func:`build_zoo_model` builds a model from a hyperparameter file exactly as rl-zoo3 does,
without training (for tests and checks).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "MISSING_ZOO",
    "ZooRun",
    "build_zoo_model",
    "eval_env_args",
    "import_zoo",
    "kwargs_args",
    "read_hyperparams",
    "run_zoo",
    "zoo_argv",
]

MISSING_ZOO = (
    "rl-zoo3 is not installed; install the 'train' extra: pip install 'tactile-envs[train]' "
    "(or pip install rl_zoo3==2.9.2 tensorboard)"
)


def import_zoo() -> Any:
    """The ``rl_zoo3.train`` module; ``ImportError`` with the extra to install if it is missing."""
    try:
        import rl_zoo3.train as zoo_train
    except ImportError as exc:
        raise ImportError(f"{MISSING_ZOO} ({exc})") from None
    return zoo_train


@dataclass
class ZooRun:
    """One finished ``rl_zoo3.train`` run."""

    log_path: Path  #: LOG/ALGO/ENV_N
    model_path: Path  #: LOG/ALGO/ENV_N/ENV.zip
    hyperparams: dict[str, Any]  #: the hyperparameters as rl-zoo3 used them (config.yml)
    args: dict[str, Any]  #: rl-zoo3's parsed command line (args.yml)
    argv: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0

    @property
    def command(self) -> str:
        import shlex

        return shlex.join(["python", "-m", "rl_zoo3.train", *self.argv])

    @property
    def env_kwargs(self) -> dict[str, Any]:
        if self.hyperparams.get("env_kwargs") is not None:
            return dict(self.hyperparams["env_kwargs"])
        return dict(self.args.get("env_kwargs") or {})

    @property
    def eval_env_kwargs(self) -> dict[str, Any]:
        return dict(self.args.get("eval_env_kwargs") or self.env_kwargs)


def kwargs_args(kwargs: dict[str, Any]) -> list[str]:
    """``{"R": 16, "object": "duck"}`` -> ``["R:16", "object:'duck'"]`` (rl-zoo3's StoreDict)."""
    return [f"{k}:{v!r}" for k, v in kwargs.items()]


def eval_env_args(conf_file: str | Path, env_id: str, extra: Sequence[str]) -> list[str]:
    """``--eval-env-kwargs`` with the file's ``env_kwargs`` unless ``extra`` sets either kwargs.

    rl-zoo3 2.9.2 builds its evaluation env (``--eval-freq``) with ``--eval-env-kwargs``, else
    ``--env-kwargs``, else *no* kwargs: the file's ``env_kwargs`` reach the training envs only,
    and an evaluation env of other sizes (R, K) breaks the model's observation check.
    """
    if "--env-kwargs" in extra or "--eval-env-kwargs" in extra:
        return []
    with open(conf_file) as f:
        settings = (yaml.safe_load(f) or {}).get(env_id) or {}
    kwargs = settings.get("env_kwargs") or {}
    return ["--eval-env-kwargs", *kwargs_args(kwargs)] if kwargs else []


def zoo_argv(
    algo: str,
    env_id: str,
    conf_file: str | Path,
    *,
    seed: int,
    log_folder: str | Path,
    trained_agent: str | Path | None = None,
    extra: Sequence[str] = (),
) -> list[str]:
    """The ``rl_zoo3.train`` arguments of one run (``--gym-packages tactile_envs`` included)."""
    argv = ["--algo", algo, "--env", env_id, "--gym-packages", "tactile_envs"]
    argv += ["--conf-file", str(conf_file), "--seed", str(seed), "--log-folder", str(log_folder)]
    if trained_agent is not None:
        argv += ["--trained-agent", str(trained_agent)]
    extra = [str(a) for a in extra]
    return [*argv, *extra, *eval_env_args(conf_file, env_id, extra)]


@contextlib.contextmanager
def _argv(argv: list[str]) -> Iterator[None]:
    old = sys.argv
    sys.argv = ["rl_zoo3.train", *argv]
    try:
        yield
    finally:
        sys.argv = old


def _runs(folder: Path, env_id: str) -> set[Path]:
    return {p for p in folder.glob(f"{env_id}_*") if p.is_dir()}


def _read_yaml(path: Path) -> dict[str, Any]:
    # rl-zoo3 writes OrderedDicts with python tags (and reads them back with the unsafe loader)
    with open(path) as f:
        data = yaml.load(f, Loader=yaml.UnsafeLoader)
    return dict(data or {})


def read_hyperparams(conf_file: Path, env_id: str) -> dict[str, Any]:
    """The hyperparameters of ``env_id`` in an rl-zoo3 hyperparameter file (``ValueError`` or
    ``FileNotFoundError`` naming the file)."""
    if not Path(conf_file).is_file():
        raise FileNotFoundError(f"no hyperparameter file at {str(conf_file)!r}")
    try:
        with open(conf_file) as f:
            data = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        problem = str(exc).splitlines()[0]
        raise ValueError(f"{str(conf_file)!r} is not valid YAML: {problem}") from None
    if not isinstance(data, dict) or not isinstance(data.get(env_id), dict):
        has = sorted(data) if isinstance(data, dict) else []
        raise ValueError(f"{env_id!r} is not in {str(conf_file)!r}; it has {has}")
    return dict(data[env_id])


def run_zoo(algo: str, env_id: str, conf_file: str | Path, **kwargs: Any) -> ZooRun:
    """Run ``rl_zoo3.train`` with :func:`zoo_argv`'s arguments (``seed``, ``log_folder``,
    ``trained_agent``, ``extra`` as keywords); returns the new run's files."""
    zoo_train = import_zoo()
    argv = zoo_argv(algo, env_id, conf_file, **kwargs)
    log_folder = kwargs["log_folder"]
    folder = Path(log_folder) / algo
    before = _runs(folder, env_id)
    t0 = time.perf_counter()
    with _argv(argv):
        zoo_train.train()
    wall = time.perf_counter() - t0
    new = sorted(_runs(folder, env_id) - before, key=lambda p: p.stat().st_mtime)
    if not new:
        raise RuntimeError(f"rl_zoo3.train wrote no run folder {env_id}_N under {str(folder)!r}")
    log_path = new[-1]
    model_path = log_path / f"{env_id}.zip"
    if not model_path.is_file():
        raise RuntimeError(f"rl_zoo3.train saved no model at {str(model_path)!r}")
    params = log_path / env_id
    return ZooRun(
        log_path=log_path,
        model_path=model_path,
        hyperparams=_read_yaml(params / "config.yml"),
        args=_read_yaml(params / "args.yml"),
        argv=argv,
        wall_time_s=wall,
    )


def build_zoo_model(
    algo: str,
    env_id: str,
    conf_file: str | Path,
    *,
    log_folder: str | Path,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    hyperparams: dict[str, Any] | None = None,
) -> tuple[Any, dict[str, Any]]:
    """``(model, saved_hyperparams)`` as ``rl_zoo3.train`` builds them, untrained.

    ``env_kwargs`` replaces the file's (as rl-zoo3's ``--env-kwargs`` does), ``hyperparams``
    overrides single keys (``--hyperparams``). The model's env is open: close it when done.
    """
    import_zoo()
    from rl_zoo3.exp_manager import ExperimentManager

    import tactile_envs  # noqa: F401 - registers the env ids

    args = argparse.Namespace(algo=algo, env=env_id, conf_file=str(conf_file), seed=seed)
    manager = ExperimentManager(
        args,
        algo,
        env_id,
        str(log_folder),
        n_timesteps=0,
        eval_freq=-1,
        hyperparams=hyperparams,
        env_kwargs=env_kwargs,
        seed=seed,
        verbose=0,
        device="cpu",
        config=str(conf_file),
    )
    result = manager.setup_experiment()
    if result is None:  # pragma: no cover - only with hyperparameter optimisation
        raise RuntimeError("rl-zoo3 built no model")
    return result
