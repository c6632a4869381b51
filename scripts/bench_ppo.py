"""Benchmark PPO end to end on the SB3 adapter: env steps/s and where the time goes.

Trains PPO with the candidate policy (``policies.extractors.CandidateActorCriticPolicy``) for
``--steps`` env steps on :class:`tactile_envs.envs.sb3_vec_env.BatchedTactileExplorationVecEnv`
of ``--num-envs`` ``TactileExploration-v0`` envs, vectorised as a ``SyncVectorEnv(SAME_STEP)`` of
single envs (``sync``) or as the batched env (``batched``, ``vectorization_mode=
"vector_entry_point"``), and prints env steps/s of ``model.learn`` and its split: the env
(``step_wait`` and ``reset`` of the adapter), the policy's rollout forward passes (the rest of
``collect_rollouts``), the PPO update (``train``) and the remainder (setup, logging).

The policy, its kwargs, the PPO hyperparameters, the env kwargs, the number of envs and the
reward scale are those of ``--conf-file`` (default ``scripts/configs/ppo_batched.yml``: 16 envs,
``suite:train``, R 24, K 64, 40 touches, random poses, 1000 metric points; 16 x 128 = 2048 steps
per rollout); the flags below override them.

    python scripts/bench_ppo.py                                  # sync, the batched yml
    python scripts/bench_ppo.py --vector-mode sync batched       # side by side, one run
    python scripts/bench_ppo.py --vector-mode batched --workers 2 --device cuda
    python scripts/bench_ppo.py --num-envs 4 --steps 512 --R 16 --K 32 --object duck --json
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

from tactile_scripts.cli import script_parser

__all__ = ["PPO_KEYS", "VECTOR_MODES", "bench", "load_conf", "main"]

#: ``--vector-mode`` -> ``BatchedTactileExplorationVecEnv(vectorization_mode=...)``
VECTOR_MODES = {"sync": "sync", "batched": "vector_entry_point"}
#: Hyperparameters of the conf file passed to ``PPO`` as they are.
PPO_KEYS = (
    "n_steps",
    "batch_size",
    "n_epochs",
    "gamma",
    "gae_lambda",
    "ent_coef",
    "clip_range",
    "max_grad_norm",
    "policy_kwargs",
)
ENV_ID = "TactileExploration-v0"
DEFAULT_CONF = Path(__file__).resolve().parent / "configs" / "ppo_batched.yml"


def load_conf(path: str | os.PathLike) -> dict[str, Any]:
    """The ``TactileExploration-v0`` entry of an rl-zoo3 hyperparameter file, with its
    ``ScaleReward`` scale and clip as ``reward_scale`` and ``reward_clip`` and a schedule's
    initial learning rate."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"--conf-file: no hyperparameter file at {str(path)!r}")
    entry = (yaml.safe_load(path.read_text()) or {}).get(ENV_ID)
    if not isinstance(entry, dict):
        raise ValueError(f"--conf-file: {str(path)!r} has no {ENV_ID!r} entry")
    conf = dict(entry)
    lr = conf.get("learning_rate", 3e-4)
    conf["learning_rate"] = float(lr.split("_")[-1]) if isinstance(lr, str) else float(lr)
    conf["reward_scale"], conf["reward_clip"] = 1.0, None
    for wrapper in conf.get("env_wrapper") or []:
        if isinstance(wrapper, dict) and "tactile_envs.wrappers.ScaleReward" in wrapper:
            scale_kwargs = wrapper["tactile_envs.wrappers.ScaleReward"]
            conf["reward_scale"] = float(scale_kwargs["scale"])
            conf["reward_clip"] = scale_kwargs.get("clip")
    return conf


def _timed(fn: Any, bucket: list[float]) -> Any:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            bucket[0] += time.perf_counter() - t0

    return wrapper


def bench(
    mode: str,
    conf: dict[str, Any],
    *,
    num_envs: int,
    steps: int,
    env_kwargs: dict[str, Any],
    n_steps: int | None = None,
    workers: int = 1,
    device: str = "cpu",
    seed: int = 0,
) -> dict[str, Any]:
    """One ``model.learn(steps)`` on ``mode`` (a key of :data:`VECTOR_MODES`): seconds of the
    whole, of the env (``step_wait``, with its autoresets, and ``reset``), of the rollout forward
    passes (``collect_rollouts`` less ``step_wait``) and of the update (``train``), env steps/s."""
    if mode not in VECTOR_MODES:
        raise ValueError(f"--vector-mode must be among {sorted(VECTOR_MODES)}, got {mode!r}")
    if mode == "sync" and workers != 1:
        raise ValueError(
            f"--workers is the batched env's thread count; sync needs 1, got {workers}"
        )
    from stable_baselines3 import PPO

    from tactile_envs.envs.sb3_vec_env import BatchedTactileExplorationVecEnv

    kwargs = dict(env_kwargs)
    if mode == "batched":
        kwargs["workers"] = workers
    t0 = time.perf_counter()
    env = BatchedTactileExplorationVecEnv(
        num_envs=num_envs,
        env_kwargs=kwargs,
        vectorization_mode=VECTOR_MODES[mode],
        reward_scale=conf["reward_scale"],
        reward_clip=conf["reward_clip"],
        end_on_touch_error=True,  # sync: EndOnTouchError per env; batched: the env's own guard
    )
    build_s = time.perf_counter() - t0
    policy = conf.get("policy", "policies.extractors.CandidateActorCriticPolicy")
    if "." in policy:
        module, _, name = policy.rpartition(".")
        policy = getattr(importlib.import_module(module), name)
    hyper = {k: conf[k] for k in PPO_KEYS if k in conf}
    if n_steps is not None:
        hyper["n_steps"] = n_steps
    model = PPO(
        policy,
        env,
        learning_rate=conf["learning_rate"],
        seed=seed,
        device=device,
        verbose=0,
        **hyper,
    )
    step_s, reset_s, collect_s, train_s = [0.0], [0.0], [0.0], [0.0]
    # instance attributes: VecEnv.step calls self.step_wait, OnPolicyAlgorithm.learn calls
    # self.collect_rollouts and self.train
    env.step_wait = _timed(env.step_wait, step_s)  # autoresets (SAME_STEP) happen in here
    env.reset = _timed(env.reset, reset_s)  # learn's first reset, outside collect_rollouts
    model.collect_rollouts = _timed(model.collect_rollouts, collect_s)
    model.train = _timed(model.train, train_s)
    try:
        t0 = time.perf_counter()
        model.learn(steps)
        total = time.perf_counter() - t0
    finally:
        env.close()
    done = int(model.num_timesteps)
    rollout_policy = max(collect_s[0] - step_s[0], 0.0)
    return {
        "mode": mode,
        "num_envs": num_envs,
        "n_steps": int(model.n_steps),
        "steps": done,
        "device": str(model.device),
        "workers": workers,
        "env_kwargs": env_kwargs,
        "build_s": round(build_s, 3),
        "total_s": round(total, 3),
        "steps_per_s": round(done / total, 2),
        "env_s": round(step_s[0] + reset_s[0], 3),
        "rollout_policy_s": round(rollout_policy, 3),
        "update_s": round(train_s[0], 3),
        "other_s": round(max(total - collect_s[0] - train_s[0] - reset_s[0], 0.0), 3),
    }


def _print(row: dict[str, Any]) -> None:
    total = row["total_s"]
    print(
        f"{row['mode']}: {row['num_envs']} envs x {row['n_steps']} steps, {row['steps']} steps in "
        f"{total:.1f} s on {row['device']}: {row['steps_per_s']:.1f} env steps/s end to end"
    )
    parts = [
        ("env (step_wait + reset)", row["env_s"]),
        ("policy rollout forward", row["rollout_policy_s"]),
        ("policy update (train)", row["update_s"]),
        ("other (setup, logging)", row["other_s"]),
    ]
    for name, sec in parts:
        print(f"  {name:<26} {sec:8.2f} s  {100 * sec / total:5.1f} %")
    policy = row["rollout_policy_s"] + row["update_s"]
    print(
        f"  env share {100 * row['env_s'] / total:.1f} %, policy share {100 * policy / total:.1f} %"
    )


def _parser() -> argparse.ArgumentParser:
    p = script_parser(__doc__, prog="bench_ppo.py")
    p.add_argument(
        "--vector-mode",
        nargs="+",
        choices=sorted(VECTOR_MODES),
        default=["sync"],
        help="vectorisation(s) to measure, in this order, in one run",
    )
    p.add_argument("--conf-file", default=str(DEFAULT_CONF), help="rl-zoo3 hyperparameter file")
    p.add_argument("--num-envs", type=int, default=None, help="envs (default: the file's n_envs)")
    p.add_argument("--steps", type=int, default=2048, help="env steps of model.learn")
    p.add_argument("--n-steps", type=int, default=None, help="PPO n_steps (default: the file's)")
    p.add_argument("--object", default=None, help="env object (default: the file's)")
    p.add_argument("--R", type=int, default=None, help="grid resolution (default: the file's)")
    p.add_argument("--K", type=int, default=None, help="candidates (default: the file's)")
    p.add_argument("--touch-budget", type=int, default=None, help="touches per episode")
    p.add_argument("--metric-points", type=int, default=None, help="reference points scored")
    p.add_argument(
        "--randomize-pose",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="random object poses (default: the file's)",
    )
    p.add_argument("--workers", type=int, default=1, help="the batched env's step threads")
    p.add_argument("--device", default="cpu", help="torch device of the policy")
    p.add_argument("--seed", type=int, default=0, help="seed of PPO and the envs")
    p.add_argument("--torch-threads", type=int, default=None, help="torch.set_num_threads")
    p.add_argument("--json", action="store_true", help="also print each result as a JSON line")
    return p


def main(argv: list[str] | None = None) -> int:
    """Parse the flags, run :func:`bench` for each ``--vector-mode`` and print the split."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        conf = load_conf(args.conf_file)
        env_kwargs = dict(conf.get("env_kwargs") or {})
        flags = {
            "object": args.object,
            "R": args.R,
            "K": args.K,
            "touch_budget": args.touch_budget,
            "metric_points": args.metric_points,
            "randomize_pose": args.randomize_pose,
        }
        env_kwargs.update({k: v for k, v in flags.items() if v is not None})
        num_envs = args.num_envs if args.num_envs is not None else int(conf.get("n_envs", 1))
        for name, value in (("--num-envs", num_envs), ("--steps", args.steps)):
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        if args.torch_threads is not None:
            import torch

            torch.set_num_threads(args.torch_threads)
        import tactile_envs  # noqa: F401 - registers the env ids

        for mode in args.vector_mode:
            row = bench(
                mode,
                conf,
                num_envs=num_envs,
                steps=args.steps,
                env_kwargs=env_kwargs,
                n_steps=args.n_steps,
                workers=args.workers,
                device=args.device,
                seed=args.seed,
            )
            _print(row)
            if args.json:
                print(json.dumps(row))
    except ValueError as exc:
        parser.error(str(exc).splitlines()[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
