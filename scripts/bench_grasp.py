"""Benchmark of a ``TaskGrasp-v0`` grasp trial (one ``step``: approach, close, lift, hold, six
disturbance pushes on the WAM) under three grasp configurations, run side by side in one run on the
same mugs, yaws, physics draws and grasps:

* ``full``: every phase runs its full time (earlier releases);
* ``default``: the hold and pushes end once their outcome is decided (``GraspConfig.early_stop``);
* ``breakaway``: early stop and the BH8's TorqueSwitch breakaway
  (``GraspConfig.breakaway_torque``).

It prints the median and mean trial time and simulated time of each, the ratios against ``full``,
and how often each agrees with ``full`` on success (early stop should change no outcome; the
breakaway changes the hand, so its outcomes may differ).

    python scripts/bench_grasp.py [--mugs suite:test] [--trials 24] [--seed 0]
"""

from __future__ import annotations

import os
import time

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "osmesa")

import numpy as np

from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.sim.grasp import BREAKAWAY_TORQUE, DEFAULT_GRASP_CONFIG, with_config

CONFIGS = {
    "full": with_config(DEFAULT_GRASP_CONFIG, early_stop=False),
    "default": DEFAULT_GRASP_CONFIG,
    "breakaway": with_config(DEFAULT_GRASP_CONFIG, breakaway_torque=BREAKAWAY_TORQUE),
}


def run(config_name: str, mugs: str, trials: int, seed: int) -> list[dict]:
    """``trials`` episodes (reset seeds ``seed + i``), each executing a codebook grasp of the
    episode's task drawn with the same generator in every configuration; the step is timed."""
    env = TaskGraspEnv(mugs=mugs, grasp_config=CONFIGS[config_name])
    rng = np.random.default_rng(seed)
    tasks = np.argmax(env.codebook_records[:, :2], axis=1)  # 0 transportation, 1 delivery
    out = []
    for i in range(trials):
        _, info = env.reset(seed=seed + i)
        task = 0 if info["task"] == "transportation" else 1
        action = int(rng.choice(np.flatnonzero(tasks == task)))
        t = time.perf_counter()
        _, _, _, _, step_info = env.step(action)
        out.append(
            {
                "time": time.perf_counter() - t,
                "sim_time": float(step_info["sim_time"]),
                "success": bool(step_info["is_success"]),
            }
        )
    env.close()
    return out


def main(argv: list[str] | None = None) -> None:
    ap = script_parser(__doc__)
    ap.add_argument("--mugs", default="suite:test", help="TaskGrasp-v0 mugs")
    ap.add_argument("--trials", type=int, default=24, help="trials per configuration")
    ap.add_argument("--seed", type=int, default=0, help="first reset seed")
    a = ap.parse_args(argv)
    res = {name: run(name, a.mugs, a.trials, a.seed) for name in CONFIGS}
    base = res["full"]
    t_base = np.median([r["time"] for r in base])
    print(f"{a.trials} trials per configuration on {a.mugs} (WAM, codebook grasps of the task)")
    print(
        f"{'config':<11} {'median s':>9} {'mean s':>8} {'sim s':>6} {'x full':>7} "
        f"{'success':>8} {'agree':>6}"
    )
    for name, rows in res.items():
        times = [r["time"] for r in rows]
        agree = np.mean([r["success"] == b["success"] for r, b in zip(rows, base, strict=True)])
        print(
            f"{name:<11} {np.median(times):9.3f} {np.mean(times):8.3f} "
            f"{np.median([r['sim_time'] for r in rows]):6.2f} {t_base / np.median(times):7.2f} "
            f"{sum(r['success'] for r in rows):>3}/{len(rows):<4} {agree:6.2f}"
        )


if __name__ == "__main__":
    main()
