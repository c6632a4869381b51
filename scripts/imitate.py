"""Imitate the look-ahead oracle (behaviour cloning + DAgger), then fine-tune with PPO.

Stage 1 builds the PPO model of an rl-zoo3 hyperparameter file (``ppo_conf`` of the recipe in
``scripts/configs/imitation.yml``: the permutation-equivariant candidate scorer of
:mod:`policies.extractors`), labels states with :class:`policies.exploration.GreedyOracle` and
fits the policy to them: behaviour cloning on the oracle's episodes, then DAgger rounds in which
the learner acts and the oracle labels (:mod:`policies.imitation`). It writes ``OUT/NAME.zip``
with its manifest ``OUT/NAME.json`` (one atomic pair, as ``scripts/train.py`` writes: the env
kwargs, the recipe, the per-round agreement with the oracle, the command) and, with
``--save-states``, the labelled states. Stage 2 (``--finetune-steps N``) is ``scripts/train.py
--init-from OUT/NAME.zip`` with the same ``ppo_conf`` and env kwargs: PPO continues from the
imitation weights, and the manifest's lineage records stage 1.

Both stages survive a kill: stage 1 writes a checkpoint after every DAgger round
(``OUT/NAME.run/``: the model, all labelled states, the round log), stage 2 every 10,000 env
steps (``OUT/NAME_ppo.run/``, as ``scripts/train.py --checkpoint-freq``); ``--resume`` goes on
from the newest (a round cut short by the kill is labelled again).

    python scripts/imitate.py --recipe smoke --out outputs/imitation_smoke
    python scripts/imitate.py --out outputs/imitation --finetune-steps 50000
    python scripts/imitate.py --out outputs/imitation --finetune-steps 50000 --resume  # a kill
"""

from __future__ import annotations

import os
import shlex
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "egl")

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
DEFAULT_CONFIG = CONFIG_DIR / "imitation.yml"
#: dagger() arguments that carry a run's state, not its settings (left out of the manifest)
_RUN_STATE = ("job", "start_round", "initial", "initial_log", "on_checkpoint")
RECIPE_KEYS = {"env_id", "ppo_conf", "env_kwargs", "oracle", "dagger"}
DAGGER_KEYS = {
    "rounds",
    "states_per_round",
    "validation_states",
    "beta_decay",
    "epochs",
    "batch_size",
    "learning_rate",
    "loss",
    "temperature",
    "first_walker",
    "first_beta",
    "workers",
    "chunk_states",
}


def load_recipe(path: Path, name: str) -> dict[str, Any]:
    """The recipe ``name`` of an imitation config file, checked (``ValueError`` naming it)."""
    import yaml

    try:
        conf = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read imitation config {str(path)!r}: {exc}") from None
    if not isinstance(conf, dict) or name not in conf:
        known = sorted(conf) if isinstance(conf, dict) else []
        raise ValueError(f"{str(path)!r} has no recipe {name!r}; recipes: {known}")
    recipe = dict(conf[name])
    unknown = set(recipe) - RECIPE_KEYS
    if unknown:
        raise ValueError(f"recipe {name!r}: unknown keys {sorted(unknown)}; allowed {RECIPE_KEYS}")
    recipe.setdefault("env_id", "TactileExploration-v0")
    if recipe["env_id"] != "TactileExploration-v0":
        raise ValueError(f"recipe {name!r}: only TactileExploration-v0 has an oracle")
    bad = set(recipe.get("dagger", {})) - DAGGER_KEYS
    if bad:
        raise ValueError(
            f"recipe {name!r}: unknown dagger keys {sorted(bad)}; allowed {DAGGER_KEYS}"
        )
    conf_path = Path(recipe.get("ppo_conf", "ppo.yml"))
    if not conf_path.is_absolute():
        conf_path = Path(path).resolve().parent / conf_path
    if not conf_path.is_file():
        raise ValueError(f"recipe {name!r}: no rl-zoo3 file at {str(conf_path)!r}")
    recipe["ppo_conf"] = conf_path
    return recipe


def imitate(
    recipe: dict[str, Any],
    out: Path,
    name: str,
    *,
    seed: int = 0,
    save_states: bool = False,
    command: str = "",
    progress: bool = True,
    resume: bool = False,
) -> dict[str, Any]:
    """Stage 1 (module docstring); returns the manifest written beside ``OUT/NAME.zip``.

    Every DAgger round ends with a checkpoint in ``OUT/NAME.run/`` (the fitted model, all
    labelled states so far, the round log;
    :func:`tactile_scripts.training.checkpoint.commit_checkpoint`);
    ``resume`` continues the unfinished run there after its last complete round (the same
    recipe and seed are required; the differing settings are named).
    """
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies.exploration import GreedyOracle
    from policies.imitation import LabelJob, LabelledStates, chance_agreement, dagger
    from tactile_envs.io import atomic_write_json, read_json, sha256_file
    from tactile_envs.threads import blas_limit
    from tactile_scripts.training.checkpoint import (
        MODEL_FILE,
        commit_checkpoint,
        finish_run,
        start_run,
    )
    from tactile_scripts.training.manifest import jsonable, write_pair
    from tactile_scripts.training.zoo import build_zoo_model

    env_id = recipe["env_id"]
    env_kwargs = dict(recipe.get("env_kwargs") or {})
    settings = dict(recipe.get("dagger") or {})
    run_dir = out / f"{name}.run"
    config = {
        "recipe": jsonable({**recipe, "ppo_conf": str(recipe["ppo_conf"])}),
        "ppo_conf_sha256": sha256_file(recipe["ppo_conf"]),
        "seed": seed,
    }
    ckpt = start_run(run_dir, config, resume=resume, progress="rounds_done")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as logs:
        model, _ = build_zoo_model(
            "ppo", env_id, recipe["ppo_conf"], log_folder=logs, seed=seed, env_kwargs=env_kwargs
        )
        model.get_env().close()  # rl-zoo3's vector env: stage 1 steps its own env
        if ckpt is not None:
            model.set_parameters(str(ckpt.folder / MODEL_FILE), exact_match=True)
            settings["start_round"] = int(ckpt.record["rounds_done"])
            settings["initial"] = LabelledStates.load(ckpt.folder / "states.npz")
            settings["initial_log"] = read_json(ckpt.folder / "log.json", what="round log")
            if progress:
                print(f"resuming {str(run_dir)!r} after round {settings['start_round'] - 1}")

        def checkpoint(r: int, data: Any, log: list[dict[str, Any]]) -> None:
            def fill(folder: Path) -> None:
                model.save(folder / MODEL_FILE)
                data.save(folder / "states.npz")
                atomic_write_json(folder / "log.json", log, indent=1)

            commit_checkpoint(run_dir, f"round-{r}", fill, rounds_done=r + 1)

        settings["on_checkpoint"] = checkpoint
        env = gym.make(env_id, **env_kwargs)
        oracle_kwargs = dict(recipe.get("oracle") or {})
        oracle = GreedyOracle.for_env(env, seed=seed, **oracle_kwargs)
        if int(settings.get("workers", 1)) > 1:  # label in worker processes
            settings["job"] = LabelJob(env_kwargs, 1, 0, oracle_kwargs, env_id=env_id)

        def report(entry: dict[str, Any]) -> None:
            if progress:
                held = entry.get("heldout_agreement")
                captured = entry.get("heldout_captured")
                print(
                    f"round {entry['round']}: beta {entry['beta']:.3f}, {entry['states']} states, "
                    f"loss {entry['loss']:.3f}, agreement train {entry['train_agreement']:.3f}"
                    + ("" if held is None else f", held-out {held:.3f}")
                    + ("" if captured is None else f", held-out captured gain {captured:.3f}"),
                    flush=True,
                )

        try:
            with blas_limit(1):
                data, log = dagger(env, oracle, model, seed=seed, on_round=report, **settings)
        finally:
            env.close()
        out.mkdir(parents=True, exist_ok=True)
        tmp_model = Path(logs) / "model.zip"
        model.save(tmp_model)
        manifest = {
            "trainer": "imitation",
            "algo": "ppo",
            "algo_class": "stable_baselines3.ppo.ppo.PPO",
            "env_id": env_id,
            "env_kwargs": jsonable(env_kwargs),
            "eval_env_kwargs": jsonable(env_kwargs),
            "seed": seed,
            "n_timesteps": 0,
            "num_timesteps_done": 0,
            "total_timesteps": 0,
            "init_from": None,
            "imitation": {
                "oracle": jsonable(recipe.get("oracle") or {}),
                "dagger": jsonable({k: v for k, v in settings.items() if k not in _RUN_STATE}),
                "rounds": jsonable(log),
                "labelled_states": len(data),
                "chance_agreement": chance_agreement(data),
            },
            "wall_time_s": round(time.perf_counter() - t0, 1),
            "command": command,
            "conf_file": str(recipe["ppo_conf"]),
            "final_eval": None,
        }
        model_path = out / f"{name}.zip"
        manifest = write_pair(tmp_model, manifest, model_path)
        resumed = finish_run(run_dir)
        if resumed:
            manifest["imitation"]["resumed_at_rounds"] = resumed  # the first round rerun
            atomic_write_json(model_path.with_suffix(".json"), manifest, indent=1)
    if save_states:
        data.save(out / f"{name}_states.npz")
    manifest["model_path"] = str(model_path)
    return manifest


def _parser() -> Any:
    p = script_parser(__doc__, "imitate.py", whole_doc=True)
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="imitation config file")
    p.add_argument(
        "--recipe",
        default="TactileExploration-v0",
        help="recipe of the config (TactileExploration-v0: the full run; smoke: 2 minutes)",
    )
    p.add_argument("--out", type=Path, default=Path("outputs/imitation"), help="output folder")
    p.add_argument("--name", default="exploration_dagger", help="model name (OUT/NAME.zip)")
    p.add_argument("--seed", type=int, default=0, help="seed of the episodes and the network")
    p.add_argument("--save-states", action="store_true", help="also write OUT/NAME_states.npz")
    p.add_argument(
        "--finetune-steps",
        type=int,
        default=0,
        help="then fine-tune with PPO for this many env steps (scripts/train.py --init-from)",
    )
    p.add_argument("--no-progress", action="store_true", help="print nothing per round")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue a killed run in OUT: stage 1 after its last complete DAgger round "
        "(OUT/NAME.run/), stage 2 from its newest checkpoint (OUT/NAME_ppo.run/)",
    )
    return p


def _finished(run_dir: Path) -> bool:
    from tactile_envs.io import read_json
    from tactile_scripts.training.checkpoint import RUN_FILE

    path = run_dir / RUN_FILE
    return path.is_file() and bool(read_json(path, what="run settings").get("finished"))


def main(argv: list[str] | None = None) -> int:
    p = _parser()
    a = p.parse_args(argv)
    if a.finetune_steps < 0 or a.seed < 0:
        p.error("--finetune-steps and --seed must be >= 0")
    try:
        recipe = load_recipe(a.config, a.recipe)
    except ValueError as exc:
        p.error(str(exc))
    args = sys.argv[1:] if argv is None else [str(x) for x in argv]
    command = shlex.join(["python", "scripts/imitate.py", *args])
    if a.resume and _finished(a.out / f"{a.name}.run"):
        from tactile_envs.io import read_json

        model_path = a.out / f"{a.name}.zip"
        manifest = read_json(model_path.with_suffix(".json"), what="stage-1 manifest")
        manifest["model_path"] = str(model_path)
        print(f"--resume: stage 1 has finished ({model_path})")
    else:
        try:
            manifest = imitate(
                recipe,
                a.out,
                a.name,
                seed=a.seed,
                save_states=a.save_states,
                command=command,
                progress=not a.no_progress,
                resume=a.resume,
            )
        except ValueError as exc:
            p.error(str(exc).splitlines()[0])
    last = manifest["imitation"]["rounds"][-1]
    captured = last.get("heldout_captured")
    print(
        f"imitation: {manifest['model_path']} ({manifest['imitation']['labelled_states']} "
        f"labelled states, held-out agreement with the oracle "
        f"{last.get('heldout_agreement', float('nan')):.3f}, chance "
        f"{manifest['imitation']['chance_agreement']:.3f}"
        + ("" if captured is None else f", held-out captured gain {captured:.3f}")
        + f", {manifest['wall_time_s']:.0f} s)"
    )
    if a.finetune_steps:
        from tactile_scripts.train import train
        from tactile_scripts.training.zoo import kwargs_args

        ppo_run = a.out / f"{a.name}_ppo.run"
        result = train(
            recipe["env_id"],
            conf_file=recipe["ppo_conf"],
            seed=a.seed,
            out=a.out,
            name=f"{a.name}_ppo",
            log_folder=a.out / "zoo_logs",
            init_from=manifest["model_path"],
            zoo_args=[
                "-n",
                str(a.finetune_steps),
                "--env-kwargs",
                *kwargs_args(recipe["env_kwargs"]),
                "--eval-freq",
                "-1",
            ],
            command=command,
            resume=a.resume and (ppo_run / "run.json").is_file() and not _finished(ppo_run),
        )
        print(f"PPO fine-tuning: {result.model_path}; final evaluation {result['final_eval']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
