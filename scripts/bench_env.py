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
    python scripts/bench_env.py --quick --compare-with ../old-checkout   # before/after

``--compare-with DIR`` measures every row twice more in fresh processes, once importing this
checkout and once the checkout at ``DIR`` (e.g. a ``git worktree`` of an older commit),
alternating ``--repeats`` times, and prints the best steps/s of each side and their ratio: a
before/after figure measured side by side in one run on the same (possibly loaded) machine.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from tactile_scripts.cli import script_parser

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


_ROOT = Path(__file__).resolve().parent.parent
_STEPS_CHILD = r"""
import sys
root = sys.argv[1]
sys.path[:0] = [root, root + "/scripts"]
import bench_env
sps, _ = bench_env.bench_steps(sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]),
                               int(sys.argv[6]))
print(sps)
"""


def steps_in(root: Path, *args: object) -> float:
    """:func:`bench_steps` (steps/s) run in a fresh process importing the checkout at ``root``."""
    out = subprocess.run(
        [sys.executable, "-c", _STEPS_CHILD, str(root), *map(str, args)],
        capture_output=True,
        text=True,
        check=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def compare(other: Path, args: tuple, repeats: int) -> tuple[float, float]:
    """Best steps/s of this checkout and of ``other``, measured alternately ``repeats`` times."""
    here, there = [], []
    for _ in range(repeats):
        here.append(steps_in(_ROOT, *args))
        there.append(steps_in(other, *args))
    return max(here), max(there)


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument("--steps", type=int, default=100, help="env steps timed per ray setting")
    p.add_argument(
        "--physics-steps", type=int, default=5, help="env steps timed per physics setting"
    )
    p.add_argument("--K", type=int, default=128, help="candidate touch points per step")
    p.add_argument(
        "--memory-touches", type=int, default=300, help="touches of the memory measurement"
    )
    p.add_argument("--quick", action="store_true", help="ray touches only, R in {16, 32}")
    p.add_argument(
        "--compare-with",
        type=Path,
        default=None,
        metavar="DIR",
        help="another checkout of the project to measure side by side (before/after)",
    )
    p.add_argument("--repeats", type=int, default=3, help="alternations for --compare-with")
    args = p.parse_args(argv)
    if args.compare_with is not None and not (args.compare_with / "tactile_envs").is_dir():
        p.error(f"--compare-with {str(args.compare_with)!r} is not a tactile-envs checkout")
    rs = (16, 32) if args.quick else (16, 32, 41)
    models = ("ray",) if args.quick else ("ray", "physics")
    print(f"TactileExploration-v0 on 'duck', K={args.K}, random actions")
    head = f"{'action':>10s} {'touch':>8s} {'R':>4s} {'steps/s':>9s} {'reset s':>8s}"
    if args.compare_with is not None:
        head += f" {'this':>8s} {'other':>8s} {'ratio':>6s}"
    print(head)
    for touch_model in models:
        for action_type in ("candidate", "point"):
            for r in rs if touch_model == "ray" else (32,):
                n = args.steps if touch_model == "ray" else args.physics_steps
                sps, t_reset = bench_steps(action_type, touch_model, r, args.K, n)
                row = f"{action_type:>10s} {touch_model:>8s} {r:>4d} {sps:>9.1f} {t_reset:>8.2f}"
                if args.compare_with is not None:
                    job = (action_type, touch_model, r, args.K, n)
                    here, there = compare(args.compare_with.resolve(), job, args.repeats)
                    row += f" {here:>8.1f} {there:>8.1f} {here / there:>6.2f}"
                print(row, flush=True)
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
