"""Benchmark ``TactileExploration-v0``: steps per second and peak memory per env.

For each action type, touch model and grid resolution R, one env runs ``--steps`` random steps
(episodes restart when the budget is spent; resets are timed separately) and the script prints
steps/s. Memory per env is measured in a fresh subprocess that makes one env at R = 41 and takes
``--memory-touches`` touches: the growth of the resident set over the interpreter with the
libraries imported and the object mesh built (shared by all envs of a process), and the
process's peak resident set.

Targets on the project's 2-core reference machine: >= 30 steps/s with ray touches at R = 32,
K = 128; < 300 MB per env at R = 41 after 300 touches.

    python scripts/bench_env.py                 # full table
    python scripts/bench_env.py --quick         # ray only, R in {16, 32}
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

os.environ.setdefault("MUJOCO_GL", "egl")

_MEMORY_CHILD = r"""
import sys
import numpy as np, gymnasium as gym
import tactile_envs
from tactile_envs.objects import make_object

def rss_mb(field="VmRSS"):
    for line in open("/proc/self/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024.0

make_object("duck")  # the object library's mesh cache is shared by every env of a process
import mujoco, scipy, skimage.measure  # noqa: F401
base = rss_mb()
touches = int(sys.argv[1])
env = gym.make("TactileExploration-v0", object="duck", R=41, K=128, touch_budget=touches,
               max_episode_steps=touches)
env.reset(seed=0)
env.action_space.seed(0)
for _ in range(touches):
    env.step(env.action_space.sample())
print(rss_mb() - base, rss_mb("VmHWM"))
"""


def bench_steps(
    action_type: str, touch_model: str, r: int, k: int, steps: int
) -> tuple[float, float]:
    import gymnasium as gym

    import tactile_envs  # noqa: F401

    budget = 50 if touch_model == "ray" else 5
    env = gym.make(
        "TactileExploration-v0",
        object="duck",
        R=r,
        K=k,
        action_type=action_type,
        touch_model=touch_model,
        touch_budget=budget,
        max_episode_steps=budget,
    )
    env.reset(seed=0)  # warm-up: builds the mesh and scene caches
    env.action_space.seed(0)
    t_reset = 0.0
    t0 = time.perf_counter()
    n_reset = 0
    done = False
    for i in range(steps):
        if done:
            t1 = time.perf_counter()
            env.reset(seed=i)
            t_reset += time.perf_counter() - t1
            n_reset += 1
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    total = time.perf_counter() - t0 - t_reset
    env.close()
    return steps / total, (t_reset / n_reset if n_reset else float("nan"))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--physics-steps", type=int, default=5)
    p.add_argument("--K", type=int, default=128)
    p.add_argument("--memory-touches", type=int, default=300)
    p.add_argument("--quick", action="store_true")
    args = p.parse_args(argv)
    rs = (16, 32) if args.quick else (16, 32, 41)
    models = ("ray",) if args.quick else ("ray", "physics")
    print(f"TactileExploration-v0 on 'duck', K={args.K}, random actions")
    print(f"{'action':>10s} {'touch':>8s} {'R':>4s} {'steps/s':>9s} {'reset s':>8s}")
    for touch_model in models:
        for action_type in ("candidate", "point"):
            for r in rs if touch_model == "ray" else (32,):
                n = args.steps if touch_model == "ray" else args.physics_steps
                sps, t_reset = bench_steps(action_type, touch_model, r, args.K, n)
                print(
                    f"{action_type:>10s} {touch_model:>8s} {r:>4d} {sps:>9.1f} {t_reset:>8.2f}",
                    flush=True,
                )
    if not args.quick:
        out = subprocess.run(
            [sys.executable, "-c", _MEMORY_CHILD, str(args.memory_touches)],
            capture_output=True,
            text=True,
            check=True,
        )
        env_mb, peak_mb = (float(v) for v in out.stdout.strip().splitlines()[-1].split())
        print(
            f"memory per env, R=41, {args.memory_touches} touches: {env_mb:.0f} MB resident "
            f"(target < 300 MB); whole process peak {peak_mb:.0f} MB"
        )
    print("target: >= 30 steps/s with ray touches at R = 32, K = 128")
    return 0


if __name__ == "__main__":
    sys.exit(main())
