"""Train an agent with rl-zoo3 and write it with a manifest: SHA-256, command, versions, lineage.

Training itself is rl-zoo3's (``python -m rl_zoo3.train``, hyperparameter files in
``scripts/configs/``: ``ppo.yml`` for the shipped checkpoints, ``ppo_smoke.yml`` for a 2-minute
run). This script runs that same training in-process and adds what rl-zoo3 does not keep:

* ``OUT/NAME.zip`` (a copy of the model rl-zoo3 saved) and ``OUT/NAME.json``, its manifest,
  written as one consistent pair (:func:`tactile_envs.io.atomic_save_pair`: a kill at any moment
  leaves the old pair or the new one; ``model_sha256`` is checked when the model is loaded);
* ``--init-from PARENT.zip``: continue a saved model (rl-zoo3's ``--trained-agent``: weights,
  optimizer state and policy of the parent), after checking it against its manifest's SHA-256;
  the manifest records the parent's file, SHA-256, timesteps and command and the parent's own
  lineage (``init_from``), and the total timesteps;
* ``final_eval``: the trained model against random actions on the same seeds (final normalised
  Chamfer/Hausdorff on ``TactileExploration-v0``, mean return on ``TaskGrasp-v0``);
* ``--checkpoint-freq STEPS`` (default 10,000) and ``--resume``: checkpoints that survive a kill
  in ``OUT/NAME.run/`` (model with its optimizer state, ``VecNormalize`` statistics, replay
  buffer, random states, step count; :mod:`tactile_scripts.training.checkpoint`), and the
  continuation of a killed run from the newest one to the same total steps;
* ``--batched [MODE]``: train ``TactileExploration-v0`` on the batched env (one Gymnasium
  ``VectorEnv`` of ``n_envs`` envs; ``sync``: a ``SyncVectorEnv`` of single envs) through
  :class:`tactile_envs.envs.sb3_vec_env.BatchedTactileExplorationVecEnv` (rl-zoo3's
  ``ExperimentManager.default_vec_env_cls``). ``scripts/configs/ppo_batched.yml`` chooses the
  batched env by itself (its ``vec_env_wrapper``), also under ``python -m rl_zoo3.train``.

Any argument this script does not know is passed on to ``rl_zoo3.train`` unchanged
(``-n 20000``, ``--eval-freq 4096``, ``--save-freq 4096``, ``--env-kwargs``, ``--device``,
``--vec-env subproc``, ``-tb DIR``, ...; see ``python -m rl_zoo3.train --help``).

    python scripts/train.py --env TactileExploration-v0 --conf-file scripts/configs/ppo_smoke.yml
    python scripts/train.py --env TaskGrasp-v0 --out assets/checkpoints --name taskgrasp_ppo \\
        --vec-env subproc --eval-env-kwargs mugs:"'novel'"
    python scripts/train.py --env TactileExploration-v0 \\
        --init-from assets/checkpoints/exploration_ppo.zip -n 60000 --name more
    python scripts/train.py --env TactileExploration-v0 --conf-file scripts/configs/ppo_batched.yml
    python scripts/train.py --env TactileExploration-v0 --batched sync -n 4096
    python scripts/train.py --env TactileExploration-v0 --out runs/ppo --resume   # after a kill
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import shlex
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from tactile_scripts.cli import HelpFormatter

os.environ.setdefault("MUJOCO_GL", "egl")

from tactile_envs.io import atomic_write_json, sha256_file
from tactile_scripts.training.checkpoint import (
    RunCheckpoint,
    checkpointing,
    finish_run,
    start_run,
)
from tactile_scripts.training.evaluation import evaluate_against_random
from tactile_scripts.training.lineage import parent_model
from tactile_scripts.training.manifest import jsonable, model_timesteps, write_pair
from tactile_scripts.training.zoo import ZooRun, import_zoo, read_hyperparams, run_zoo

__all__ = ["ALGOS", "BATCHED_MODES", "CONFIG_DIR", "TrainResult", "main", "parse_args", "train"]

#: The hyperparameter files shipped with the project.
CONFIG_DIR = Path(__file__).resolve().parent / "configs"
#: Algorithms that rl-zoo3 trains and :class:`policies.learned.LearnedPolicy` loads.
ALGOS = ("ppo", "a2c", "dqn", "sac", "td3")
#: ``--batched`` modes (:data:`tactile_envs.envs.sb3_vec_env.VECTORIZATION_MODES`).
BATCHED_MODES = ("vector_entry_point", "sync")
#: The env family ``--batched`` has a batched env for (``TactileExploration-vN``).
BATCHED_ENV = "TactileExploration-"


class TrainResult(dict):
    """The manifest written next to the model (a dict), with ``model_path``/``manifest_path``."""

    @property
    def model_path(self) -> Path:
        return Path(self["model_path"])

    @property
    def manifest_path(self) -> Path:
        return Path(self["manifest_path"])


def _check_conf(conf_file: Path, env_id: str) -> None:
    try:
        read_hyperparams(conf_file, env_id)
    except FileNotFoundError as exc:
        raise FileNotFoundError(f"--conf-file: {exc}") from None
    except ValueError as exc:
        flag = "--env" if "is not in" in str(exc) else "--conf-file"
        raise ValueError(f"{flag}: {exc}") from None


def _check_batched(batched: str | None, env_id: str, zoo_args: list[str]) -> None:
    if batched is None:
        return
    if batched not in BATCHED_MODES:
        raise ValueError(f"--batched must be one of {list(BATCHED_MODES)}, got {batched!r}")
    if not env_id.startswith(BATCHED_ENV):
        raise ValueError(f"--batched: only {BATCHED_ENV}vN has a batched env, got --env {env_id!r}")
    if "--vec-env" in zoo_args:
        raise ValueError("--batched replaces rl-zoo3's --vec-env; give one of them, not both")
    if batched == "vector_entry_point":
        import gymnasium as gym

        import tactile_envs  # noqa: F401 - registers the env ids

        if gym.spec(env_id).vector_entry_point is None:
            raise ValueError(
                f"--batched: {env_id!r} has no vector_entry_point registered (the batched env is "
                "not available); allowed: --batched sync"
            )


@contextlib.contextmanager
def _batched_vec_env(batched: str | None) -> Iterator[None]:
    """rl-zoo3 builds its vec envs (training and evaluation) as the batched env meanwhile."""
    if batched is None:
        yield
        return
    from rl_zoo3.exp_manager import ExperimentManager

    from tactile_envs.envs.sb3_vec_env import BatchedTactileExplorationVecEnv

    old = ExperimentManager.default_vec_env_cls
    ExperimentManager.default_vec_env_cls = functools.partial(
        BatchedTactileExplorationVecEnv, vectorization_mode=batched
    )
    try:
        yield
    finally:
        ExperimentManager.default_vec_env_cls = old


def train(
    env_id: str,
    *,
    algo: str = "ppo",
    conf_file: str | os.PathLike | None = None,
    seed: int = 0,
    out: str | os.PathLike = "outputs/train",
    name: str | None = None,
    log_folder: str | os.PathLike = "logs",
    init_from: str | os.PathLike | None = None,
    verify: bool = True,
    final_eval_episodes: int = 5,
    zoo_args: list[str] | tuple[str, ...] = (),
    command: str | None = None,
    batched: str | None = None,
    checkpoint_freq: int = 10_000,
    resume: bool = False,
) -> TrainResult:
    """Train with rl-zoo3, then write ``OUT/NAME.zip`` + ``OUT/NAME.json``; returns the manifest.

    ``zoo_args`` are extra ``rl_zoo3.train`` arguments. ``verify=False`` (``--no-verify``) skips
    checking ``init_from`` against its manifest's SHA-256 (with a loud warning). ``batched``
    (``--batched``: one of :data:`BATCHED_MODES`) trains on the batched env; the manifest then
    records it (``"batched"``). ``checkpoint_freq`` (``--checkpoint-freq``; 0: none) writes a
    checkpoint to ``OUT/NAME.run/`` every that many env steps; ``resume`` (``--resume``)
    continues the unfinished run there to its total steps
    (:mod:`tactile_scripts.training.checkpoint`).
    """
    if algo not in ALGOS:
        raise ValueError(f"--algo must be one of {list(ALGOS)}, got {algo!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {seed!r}")
    if final_eval_episodes < 0:
        raise ValueError(f"--final-eval-episodes must be >= 0, got {final_eval_episodes!r}")
    if (
        isinstance(checkpoint_freq, bool)
        or not isinstance(checkpoint_freq, int)
        or checkpoint_freq < 0
    ):
        raise ValueError(f"--checkpoint-freq must be an integer >= 0, got {checkpoint_freq!r}")
    if resume and not checkpoint_freq:
        raise ValueError("--resume needs checkpoints: --checkpoint-freq must be > 0")
    conf = Path(conf_file) if conf_file is not None else CONFIG_DIR / f"{algo}.yml"
    _check_conf(conf, env_id)
    _check_batched(batched, env_id, [str(a) for a in zoo_args])
    parent = None
    if init_from is not None:
        if not verify:
            print(
                f"train.py: WARNING: --no-verify: {str(init_from)!r} is NOT checked against its "
                "manifest's SHA-256",
                file=sys.stderr,
            )
        parent = parent_model(init_from, algo, verify=verify)
    import_zoo()  # the one-line ImportError naming the extra, before anything runs
    name = name or f"{conf.stem}_{env_id}"
    out = Path(out)
    run_dir = out / f"{name}.run"
    callback, trained_agent = None, init_from
    if checkpoint_freq:
        config = {
            "env_id": env_id,
            "algo": algo,
            "conf_file": str(conf),
            "conf_sha256": sha256_file(conf),
            "seed": seed,
            "batched": batched,
            "init_from": None if init_from is None else str(init_from),
            "zoo_args": [str(a) for a in zoo_args],
        }
        ckpt = start_run(run_dir, config, resume=resume)
        if ckpt is not None:
            trained_agent = ckpt.model_path
            print(f"train.py: resuming {str(run_dir)!r} at {ckpt.num_timesteps} steps")
        callback = RunCheckpoint(
            run_dir, checkpoint_freq, env_name=env_id, seed=seed, resume_from=ckpt
        )

    with _batched_vec_env(batched), checkpointing(callback):
        run: ZooRun = run_zoo(
            algo,
            env_id,
            conf,
            seed=seed,
            log_folder=log_folder,
            trained_agent=trained_agent,
            extra=list(zoo_args),
        )
    done = model_timesteps(run.model_path)
    requested = int(run.args.get("n_timesteps") or -1)
    if requested <= 0:
        requested = int(run.hyperparams["n_timesteps"])
    from policies.learned import sb3_algorithms

    algo_cls = sb3_algorithms()[algo]
    manifest: dict[str, Any] = {
        "trainer": "rl_zoo3",
        "algo": algo,
        "algo_class": f"{algo_cls.__module__}.{algo_cls.__name__}",
        "env_id": env_id,
        "env_kwargs": jsonable(run.env_kwargs),
        "eval_env_kwargs": jsonable(run.eval_env_kwargs),
        "seed": seed,
        "n_timesteps": requested,
        "num_timesteps_done": done,
        "init_from": parent,
        "total_timesteps": done + (parent["num_timesteps"] if parent else 0),
        "wall_time_s": round(run.wall_time_s, 1),
        "command": command or _command_line(),
        "zoo_command": run.command,
        "zoo_log_path": str(run.log_path),
        "conf_file": str(conf),
        "config": jsonable(run.hyperparams),
        "final_eval": None,
    }
    if batched is not None:
        manifest["batched"] = batched
    model_path = out / f"{name}.zip"
    manifest = write_pair(run.model_path, manifest, model_path)
    if checkpoint_freq:
        manifest["checkpoints"] = {
            "run_dir": str(run_dir),
            "every": checkpoint_freq,
            "resumed_at": finish_run(run_dir),
        }
        atomic_write_json(model_path.with_suffix(".json"), manifest, indent=1)
    if final_eval_episodes:
        from policies.learned import load_sb3_model

        model, _ = load_sb3_model(model_path, algo=algo)
        manifest["final_eval"] = evaluate_against_random(
            model, env_id, run.eval_env_kwargs, seeds=range(final_eval_episodes)
        )
        atomic_write_json(model_path.with_suffix(".json"), manifest, indent=1)
    result = TrainResult(manifest)
    result["model_path"] = str(model_path)
    result["manifest_path"] = str(model_path.with_suffix(".json"))
    return result


def _command_line() -> str:
    argv = [Path(sys.argv[0]).as_posix(), *sys.argv[1:]]
    if argv[0].endswith("train.py"):
        argv[0] = "scripts/train.py"
    return shlex.join(["python", *argv])


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="train.py",
        description=__doc__.split("\n\n")[0],
        epilog="Other arguments go to rl_zoo3.train (python -m rl_zoo3.train --help).",
        formatter_class=HelpFormatter,
        allow_abbrev=False,  # an abbreviation must not swallow an rl-zoo3 argument
    )
    p.add_argument("--env", required=True, help="env id: TactileExploration-v0 or TaskGrasp-v0")
    p.add_argument("--algo", default="ppo", choices=ALGOS, help="rl-zoo3 algorithm")
    p.add_argument(
        "--conf-file",
        default=None,
        help="rl-zoo3 hyperparameter file (default: scripts/configs/ALGO.yml)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed of the training run")
    p.add_argument("--out", default="outputs/train", help="folder of NAME.zip and NAME.json")
    p.add_argument(
        "--name",
        default=None,
        help="model name (default: CONF-FILE-STEM_ENV, e.g. ppo_TaskGrasp-v0)",
    )
    p.add_argument(
        "--log-folder", default="logs", help="rl-zoo3's log folder (LOG/ALGO/ENV_N per run)"
    )
    p.add_argument(
        "--init-from",
        default=None,
        help="saved model (.zip) of the same algorithm and env to continue training",
    )
    p.add_argument(
        "--no-verify",
        action="store_true",
        help="do not check the --init-from model against its manifest's SHA-256 (warns)",
    )
    p.add_argument(
        "--final-eval-episodes",
        type=int,
        default=5,
        help="seeded episodes of the final learned-vs-random comparison (0: none)",
    )
    p.add_argument(
        "--batched",
        nargs="?",
        const="vector_entry_point",
        default=None,
        choices=BATCHED_MODES,
        metavar="MODE",
        help=f"train {BATCHED_ENV}vN on the batched env (MODE vector_entry_point, the default) or "
        "on a SAME_STEP SyncVectorEnv of single envs (sync), through the SB3 adapter",
    )
    p.add_argument(
        "--checkpoint-freq",
        type=int,
        default=10_000,
        metavar="STEPS",
        help="write a checkpoint (model, optimizer, normalisation statistics, replay buffer, "
        "random states) to OUT/NAME.run/ every STEPS env steps (0: none)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the unfinished run in OUT/NAME.run/ from its newest checkpoint to the same "
        "total steps (the same settings are required; the differing ones are named)",
    )
    return p


def parse_args(argv: list[str] | None = None) -> tuple[argparse.Namespace, list[str]]:
    """Known arguments, and the rest (for rl-zoo3)."""
    return _parser().parse_known_args(argv)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args, zoo_args = parser.parse_known_args(argv)
    command = (
        _command_line()
        if argv is None
        else shlex.join(["python", "scripts/train.py", *[str(a) for a in argv]])
    )
    try:
        result = train(
            args.env,
            algo=args.algo,
            conf_file=args.conf_file,
            seed=args.seed,
            out=args.out,
            name=args.name,
            log_folder=args.log_folder,
            init_from=args.init_from,
            verify=not args.no_verify,
            final_eval_episodes=args.final_eval_episodes,
            zoo_args=zoo_args,
            command=command,
            batched=args.batched,
            checkpoint_freq=args.checkpoint_freq,
            resume=args.resume,
        )
    except (ValueError, FileNotFoundError, ImportError) as exc:
        parser.error(str(exc).splitlines()[0])
    fe = result["final_eval"]
    print(f"model: {result.model_path} ({result['model_bytes'] / 1024:.0f} KiB)")
    print(
        f"manifest: {result.manifest_path}; trained {result['num_timesteps_done']} steps in "
        f"{result['wall_time_s']:.0f} s (rl-zoo3 run {result['zoo_log_path']})"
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
