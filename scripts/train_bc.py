"""Behaviour cloning from an exploration dataset (Minari), then the clone against random touches.

    python scripts/make_datasets.py --datasets multi_fidelity
    python scripts/train_bc.py --dataset tactile-envs/exploration/multi_fidelity-v0

Loads the dataset offline, fits the project's candidate scorer (a PPO model with
``policies.extractors.CandidateActorCriticPolicy``) to the recorded touches by
``policies.imitation.clone`` on all episodes but the last ``--holdout`` (printing the loss per
epoch), reports the held-out agreement with the expert, then runs the clone, uniformly random
touches and the dataset's own expert on ``--eval-episodes`` fresh episodes of the recovered env
(seeds disjoint from the dataset's) and prints each one's final normalised Chamfer distance and
return. ``--out PATH.zip`` saves the model (stable-baselines3 PPO).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "egl")

DEFAULT_DATASET = "tactile-envs/exploration/multi_fidelity-v0"
EVAL_SEED_OFFSET = 1_000_000  # evaluation episodes: seeds no dataset build uses by default


def _parser():
    p = script_parser(__doc__, "train_bc.py", whole_doc=True)
    p.add_argument("--dataset", default=DEFAULT_DATASET, help="Minari dataset id (exploration)")
    p.add_argument("--root", default=None, help="Minari root (sets MINARI_DATASETS_PATH)")
    p.add_argument("--holdout", type=int, default=5, help="episodes held out of training")
    p.add_argument("--epochs", type=int, default=30, help="passes over the training states")
    p.add_argument("--batch-size", type=int, default=64, help="states per gradient step")
    p.add_argument("--lr", type=float, default=3e-3, help="Adam learning rate")
    p.add_argument("--seed", type=int, default=0, help="seed of the network and the batches")
    p.add_argument(
        "--eval-episodes", type=int, default=10, help="fresh episodes per policy (0: none)"
    )
    p.add_argument("--out", type=Path, default=None, help="save the model here (.zip)")
    return p


def _evaluate(env, policy, seeds: list[int]) -> dict[str, float]:
    import numpy as np

    from policies.rollout import run_episode

    finals, returns = [], []
    for s in seeds:
        rows = run_episode(env, policy, seed=s)
        finals.append(rows[-1]["chamfer_norm"])
        returns.append(sum(r.get("reward", 0.0) for r in rows))
    return {"chamfer_norm": float(np.mean(finals)), "return": float(np.mean(returns))}


def main(argv: list[str] | None = None) -> int:
    p = _parser()
    a = p.parse_args(argv)
    if a.root is not None:
        os.environ["MINARI_DATASETS_PATH"] = os.path.abspath(a.root)
    if a.epochs < 1 or a.batch_size < 1 or a.holdout < 0 or a.eval_episodes < 0:
        p.error("--epochs and --batch-size must be >= 1, --holdout and --eval-episodes >= 0")
    from policies import LearnedPolicy, RandomTouch
    from policies.datasets import behaviour_clone, load_dataset
    from policies.rollout import POLICIES, make_policy

    try:
        dataset = load_dataset(a.dataset)
    except ValueError as exc:
        p.error(str(exc))
    meta = dataset.storage.metadata
    print(
        f"{a.dataset}: {dataset.total_episodes} episodes, {dataset.total_steps} steps, "
        f"expert {meta.get('algorithm_name')}",
        flush=True,
    )
    env_id = dataset.env_spec.id if dataset.env_spec is not None else ""
    if not env_id.startswith("TactileExploration-"):
        p.error(f"{a.dataset} is not an exploration dataset (candidate-index actions)")
    if a.holdout >= len(dataset):
        p.error(f"--holdout must be below the dataset's {len(dataset)} episodes")
    env = dataset.recover_environment()
    t0 = time.perf_counter()
    model, log = behaviour_clone(
        dataset,
        holdout=a.holdout,
        epochs=a.epochs,
        batch_size=a.batch_size,
        learning_rate=a.lr,
        seed=a.seed,
        env=env,
    )
    for epoch, loss in enumerate(log["losses"], 1):
        print(f"epoch {epoch}: loss {loss:.4f}")
    print(
        f"trained on {log['train_states']} states in {time.perf_counter() - t0:.0f} s; "
        f"agreement with the expert: train {log['train_agreement']:.3f}"
        + (
            f", held-out {log['heldout_agreement']:.3f} on {log['heldout_states']} states "
            f"(chance {log['chance_agreement']:.3f})"
            if "heldout_agreement" in log
            else ""
        ),
        flush=True,
    )
    if a.out is not None:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        model.save(a.out)
        print(f"model: {a.out}")
    if a.eval_episodes:
        seeds = [EVAL_SEED_OFFSET + a.seed + i for i in range(a.eval_episodes)]
        contenders = {
            "bc": LearnedPolicy(model, env.action_space),
            "random": RandomTouch(env.action_space, seed=a.seed),
        }
        expert = meta.get("algorithm_name")
        if expert in POLICIES:
            expert_kwargs = meta.get("tactile_envs", {}).get("policy_kwargs", {})
            contenders[f"expert ({expert})"] = make_policy(
                expert, env, seed=a.seed, **expert_kwargs
            )
        print(f"evaluation on {len(seeds)} fresh episodes (seeds {seeds[0]}..{seeds[-1]}):")
        for name, policy in contenders.items():
            got = _evaluate(env, policy, seeds)
            print(
                f"  {name:<24} final chamfer_norm {got['chamfer_norm']:.4f}, "
                f"return {got['return']:.4f}",
                flush=True,
            )
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
