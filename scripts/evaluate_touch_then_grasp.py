"""Touch N times, then grasp: the scripted baseline of ``TouchThenGrasp-v0`` for several N.

For each N the same trials (mug, task, yaw drawn from ``--seed``) are run: the env's initial
(handle-seeking) touches, N touches of the thesis's multi-fidelity sampler, then the grasp the
codebook query picks for the estimated dims and handle direction. Prints, per N, the grasp
success rate with its 95% Wilson interval, the mean return (success reward minus the touch cost)
and the median / worst handle-angle and dims errors of the estimate that was grasped with; the
row ``truth`` asks the same query with the true dims and handle direction on the same trials
(``TaskGrasp-v0``'s observation), the reference a perfect perception would reach.
``--grasp-choice predictor`` picks the grasp by the success predictor instead of the query
(``policies.grasping.PredictorChoice``: every codebook grasp of the task fitted to the estimate,
the most probable executed), in the estimate's and the truth's rows alike; it was trained on
``TouchThenGrasp-v1``'s grasps (the WAM, the mug families' codebook, fitted grasps), so use it
with ``--env TouchThenGrasp-v1``.

    python scripts/evaluate_touch_then_grasp.py --n-touches 0 5 10 20 --trials 8
    python scripts/evaluate_touch_then_grasp.py --env TouchThenGrasp-v1 --grasp-choice predictor
"""

from __future__ import annotations

import sys
import time

import numpy as np

from policies.grasping.evaluation import wilson_interval
from tactile_scripts.cli import script_parser


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument(
        "--n-touches", type=int, nargs="+", default=[0, 5, 10, 20], help="values of N to run"
    )
    p.add_argument("--trials", type=int, default=8, help="episodes per N (same trials for all N)")
    p.add_argument("--mugs", default="training", help="'training', 'novel' or a mug name")
    p.add_argument("--touch-cost", type=float, default=0.01, help="reward per touch (subtracted)")
    p.add_argument("--K", type=int, default=32, help="candidates per touch decision")
    p.add_argument("--seed", type=int, default=0, help="seed of the trials")
    p.add_argument(
        "--env",
        default="TouchThenGrasp-v0",
        choices=("TouchThenGrasp-v0", "TouchThenGrasp-v1"),
        help="env id",
    )
    p.add_argument(
        "--grasp-choice",
        default="query",
        choices=("query", "predictor"),
        help="the thesis's codebook query, or the grasp success predictor",
    )
    a = p.parse_args(argv)
    import gymnasium as gym

    import tactile_envs  # noqa: F401 - registers the envs
    from policies import touch_then_grasp_episode
    from policies.grasping import PredictorChoice
    from tactile_envs.envs.task_grasp import TaskGraspEnv

    if any(n < 0 for n in a.n_touches) or a.trials < 1:
        p.error("--n-touches must be >= 0 and --trials >= 1")
    budget = max(max(a.n_touches), 1)
    env = gym.make(
        a.env,
        mugs=a.mugs,
        K=a.K,
        touch_budget=budget,
        touch_cost=a.touch_cost,
        grasp_choice=PredictorChoice() if a.grasp_choice == "predictor" else None,
    )
    seeds = np.random.default_rng(a.seed).integers(2**31 - 1, size=a.trials).tolist()
    # each episode's grasp-env seed, as the env derives it: the truth row draws the same friction
    # and mass
    inner = [int(gym.utils.seeding.np_random(int(s))[0].integers(2**31 - 1)) for s in seeds]
    print(
        f"{'N':>3} {'success':>8} {'95% CI':>15} {'return':>7} {'angle med/max':>14} "
        f"{'|dims| med/max mm':>18} {'touches':>7} {'s/ep':>5}"
    )
    trials = []
    for n in a.n_touches:
        t0 = time.perf_counter()
        rows = [touch_then_grasp_episode(env, n, seed=int(s)) for s in seeds]
        trials = [{"mug": r["mug"], "task": r["task"], "yaw": r["yaw"]} for r in rows]
        drawn = [(r["friction"], r["mass"]) for r in rows]
        ok = sum(bool(r.get("is_success", False)) for r in rows)
        lo, hi = wilson_interval(ok, len(rows))
        ang = np.array([r["handle_angle_error_deg"] for r in rows])
        dims = np.array([np.max(np.abs(r["dims_error_mm"])) for r in rows])
        touches = np.mean([r["n_touches"] for r in rows])
        print(
            f"{n:>3} {ok / len(rows):>8.2f} [{lo:.2f}, {hi:.2f}]".ljust(29)
            + f" {np.mean([r['return'] for r in rows]):>7.3f} "
            f"{np.median(ang):>6.2f}/{ang.max():<6.2f} "
            f"{np.median(dims):>8.2f}/{dims.max():<8.2f} {touches:>7.1f} "
            f"{(time.perf_counter() - t0) / len(rows):>5.1f}",
            flush=True,
        )
    base = env.unwrapped
    grasp = base.grasp_env
    truth = TaskGraspEnv(
        mugs=a.mugs,
        codebook=base.codebook_records,
        arm=grasp.arm,
        adapt_grasps=grasp.adapt_grasps,
        grasp_config=grasp.grasp_config,
    )
    ok = 0
    for trial, seed, episode in zip(trials, inner, drawn, strict=True):
        obs, truth_info = truth.reset(seed=seed, options=trial)
        if (truth_info["friction"], truth_info["mass"]) != episode:
            raise RuntimeError("the truth row drew another friction or mass than its episode")
        k = base.choose_grasp(trial["task"], obs["object_dims"], obs["handle_direction"])
        ok += bool(truth.step(k)[4]["is_success"])
    lo, hi = wilson_interval(ok, len(trials))
    print(f"{'truth':>5} {ok / len(trials):>6.2f} [{lo:.2f}, {hi:.2f}]")
    truth.close()
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
