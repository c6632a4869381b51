"""Export one checkpoint of a ``scripts/train.py`` run as a model with its manifest.

A long run keeps only its newest checkpoint (``OUT/NAME.run/ckpt-STEPS/``); the best model of a
run is often an earlier one, chosen on a validation split while the run goes on. Copy the
checkpoint folder aside (with the run's ``checkpoint.json`` and ``run.json`` beside its files)
or point at the run folder itself, and this writes ``OUT/NAME.zip`` + ``OUT/NAME.json`` as
``scripts/train.py`` writes a finished run's: the same manifest format (the model's SHA-256,
env and hyperparameters from the run's hyperparameter file, seed, the ``--init-from`` parent
and its lineage, package versions), with ``checkpoint`` saying which run and step it is and
``run_command`` the ``scripts/train.py`` command of the run. Every checkpoint file is checked
against its SHA-256 first.

    python scripts/export_checkpoint.py runs/ppo/ppo_batched_TactileExploration-v0.run \\
        --out outputs/export --name exploration_agent
    python scripts/export_checkpoint.py archive/ckpt-262144 --out outputs/export
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from tactile_envs.io import read_json, sha256_file
from tactile_scripts.training.checkpoint import (
    CHECKPOINT_FILE,
    RUN_FILE,
    Checkpoint,
    latest_checkpoint,
)
from tactile_scripts.training.lineage import parent_model
from tactile_scripts.training.manifest import jsonable, model_timesteps, write_pair
from tactile_scripts.training.zoo import read_hyperparams

__all__ = ["export_checkpoint", "main", "run_command", "zoo_overrides"]


def _locate(path: Path) -> tuple[Checkpoint, dict[str, Any]]:
    """The checkpoint and run settings of a run folder or of a copied checkpoint folder."""
    if (path / RUN_FILE).is_file() and (path / CHECKPOINT_FILE).is_file():
        record = read_json(path / CHECKPOINT_FILE, what="checkpoint record")
        run = read_json(path / RUN_FILE, what="run settings")
        if isinstance(record, dict) and record.get("folder") == path.name:
            ckpt = Checkpoint(path.parent, record)  # a copied checkpoint folder
        else:
            ckpt = latest_checkpoint(path)  # a run folder: its newest checkpoint
    else:
        raise FileNotFoundError(
            f"{str(path)!r} is neither a run folder nor a copied checkpoint folder: it needs "
            f"{RUN_FILE} and {CHECKPOINT_FILE}"
        )
    if ckpt is None:
        raise ValueError(f"{str(path)!r} holds no checkpoint yet")
    for key in ("env_id", "algo", "conf_file", "seed"):
        if key not in run:
            raise ValueError(f"{str(path / RUN_FILE)!r} lacks {key!r}: not a scripts/train.py run")
    return ckpt, run


def zoo_overrides(zoo_args: list[str]) -> argparse.Namespace:
    """The hyperparameters, env kwargs and step count that a run's rl-zoo3 arguments override
    (``-params``, ``--env-kwargs``, ``-n``), read as rl-zoo3 reads them."""
    from rl_zoo3.utils import StoreDict

    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("-n", "--n-timesteps", type=int, default=-1)
    p.add_argument("-params", "--hyperparams", nargs="+", action=StoreDict, default={})
    p.add_argument("--env-kwargs", nargs="+", action=StoreDict, default={})
    known, _ = p.parse_known_args([str(a) for a in zoo_args])
    return known


def run_command(run: dict[str, Any]) -> str:
    """The ``scripts/train.py`` command of a run, from its ``run.json`` (as far as it says)."""
    argv = ["python", "scripts/train.py", "--env", run["env_id"], "--algo", run["algo"]]
    argv += ["--conf-file", run["conf_file"], "--seed", str(run["seed"])]
    if run.get("batched"):
        argv += ["--batched", run["batched"]]
    if run.get("init_from"):
        argv += ["--init-from", run["init_from"]]
    argv += [str(a) for a in run.get("zoo_args", [])]
    return shlex.join(argv)


def export_checkpoint(
    path: str | Path, out: str | Path, name: str, *, command: str | None = None
) -> dict[str, Any]:
    """Write the checkpoint at ``path`` (see the module docstring) as ``out/name.zip`` with its
    manifest; returns the manifest."""
    ckpt, run = _locate(Path(path))
    ckpt.verify()  # ValueError naming a file that is missing or differs
    hyper = read_hyperparams(Path(run["conf_file"]), run["env_id"])
    if run.get("conf_sha256"):
        if Path(run["conf_file"]).is_file() and sha256_file(run["conf_file"]) != run["conf_sha256"]:
            raise ValueError(
                f"{run['conf_file']!r} changed since the run started (its SHA-256 differs from "
                "run.json's): the manifest would record other hyperparameters"
            )
    overrides = zoo_overrides(run.get("zoo_args", []))
    env_kwargs = jsonable({**hyper.get("env_kwargs", {}), **overrides.env_kwargs})
    hyper = {**hyper, **overrides.hyperparams, "env_kwargs": env_kwargs}
    requested = overrides.n_timesteps if overrides.n_timesteps > 0 else hyper.get("n_timesteps")
    done = model_timesteps(ckpt.model_path)
    parent = parent_model(run["init_from"], run["algo"]) if run.get("init_from") else None
    from policies.learned import sb3_algorithms

    algo_cls = sb3_algorithms()[run["algo"]]
    manifest: dict[str, Any] = {
        "trainer": "rl_zoo3",
        "algo": run["algo"],
        "algo_class": f"{algo_cls.__module__}.{algo_cls.__name__}",
        "env_id": run["env_id"],
        "env_kwargs": env_kwargs,
        "eval_env_kwargs": env_kwargs,
        "seed": run["seed"],
        "n_timesteps": int(requested or -1),
        "num_timesteps_done": done,
        "init_from": parent,
        "total_timesteps": done + (parent["num_timesteps"] if parent else 0),
        "command": command or shlex.join(["python", "scripts/export_checkpoint.py", str(path)]),
        "run_command": run_command(run),
        "checkpoint": {
            "run_settings": run,
            "folder": ckpt.record["folder"],
            "num_timesteps": ckpt.num_timesteps,
            "files": ckpt.record["files"],
        },
        "conf_file": run["conf_file"],
        "config": jsonable(hyper),
        "final_eval": None,
    }
    if run.get("batched"):
        manifest["batched"] = run["batched"]
    return write_pair(ckpt.model_path, manifest, Path(out) / f"{name}.zip")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="export_checkpoint.py",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "path",
        help="a run folder (OUT/NAME.run: its newest checkpoint) or a copied checkpoint folder "
        "(ckpt-STEPS with the run's checkpoint.json and run.json beside its files)",
    )
    p.add_argument("--out", default="outputs/export", help="folder of NAME.zip and NAME.json")
    p.add_argument("--name", default="exploration_agent", help="file name of the model (no .zip)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    raw = sys.argv[1:] if argv is None else [str(a) for a in argv]
    command = shlex.join(["python", "scripts/export_checkpoint.py", *raw])
    try:
        manifest = export_checkpoint(args.path, args.out, args.name, command=command)
    except (OSError, ValueError) as exc:
        print(f"export_checkpoint.py: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"wrote {Path(args.out) / (args.name + '.zip')} ({manifest['num_timesteps_done']} steps "
        f"of {manifest['n_timesteps']}; sha256 {manifest['model_sha256'][:12]})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
