"""Reproduce thesis Tables 3.4 and 3.5: Hausdorff distance of the multi-fidelity sampler vs MI only.

Table 3.4: the rubber duck (here the built-in duck-like object), 41^3 grid; Table 3.5: the Stanford
bunny (``bunny.obj`` in the folder ``$TACTILE_ENVS_MESHES``; skipped with a message when absent),
51^3 grid. For each of the thesis's hyperparameter sets {sigma_0, sigma_l, sigma_eps^2}, both
samplers take 50 touches after the six true extreme points (Section 3.5.3), choosing among *all*
estimated-surface points (Tables 3.1/3.2; thinned to ``--max-candidates`` by farthest-point sampling
to bound the O(m^3) MI denominators) and touching along the estimated normal. Monte Carlo runs
differ by the measurement noise (variance ``--noise-var`` in the thesis's units, 0.01 as for the
bunny) drawn per seed. Whole-shape Hausdorff (Eq. 3.35) and featured-area Hausdorff (directed, to
the 20% of reference points of highest surface variation, Eq. 3.18) are averaged over the runs.

Units: the thesis reports distances in its scalar-field units; both are printed here relative to
the longest side of the region of interest (thesis duck region 1.6 units, bunny 1.75), so they
compare directly.

    python scripts/reproduce_tables3_4_3_5.py --runs 20 --workers 2
    python scripts/reproduce_tables3_4_3_5.py --runs 3 --sets 2 --objects duck     # quick look
"""

from __future__ import annotations

import itertools
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from tactile_envs.objects.benchmark import benchmark_mesh

REPO = Path(__file__).resolve().parent.parent
BUNNY = benchmark_mesh("bunny")

#: (sigma_0, sigma_l, sigma_eps^2) -> (whole MF, whole MI, featured MF, featured MI)
TABLE_3_4 = {
    (1, 0.3, 0.05): (0.2076, 0.1973, 0.1506, 0.1973),
    (1, 0.3, 0.01): (0.2118, 0.1990, 0.1693, 0.1990),
    (1, 0.25, 0.05): (0.1754, 0.1714, 0.1383, 0.1709),
    (1, 0.25, 0.01): (0.1846, 0.1898, 0.1549, 0.1886),
    (1, 0.2, 0.05): (0.1543, 0.1611, 0.1054, 0.1611),
    (1, 0.2, 0.01): (0.1732, 0.1705, 0.1469, 0.1705),
}
TABLE_3_5 = {
    (1, 0.25, 0.05): (0.2732, 0.3206, 0.1866, 0.2653),
    (1, 0.25, 0.01): (0.2798, 0.3448, 0.2105, 0.2990),
    (1, 0.2, 0.05): (0.2726, 0.3475, 0.2095, 0.3208),
    (1, 0.2, 0.01): (0.2887, 0.3615, 0.2231, 0.3389),
}
THESIS_REGION_SIDE = {"duck": 1.6, "bunny": 1.75}


def run_one(job: tuple) -> tuple:
    """One Monte Carlo run: (object, hyper, policy, seed, R, budget, noise_var, max_cand, prior)."""
    obj, hyper, policy_name, seed, resolution, budget, noise_var, max_cand, prior = job
    import gymnasium as gym
    from threadpoolctl import threadpool_limits

    # Many small factorisations: a threaded BLAS on a loaded machine is 10-100x slower here.
    threadpool_limits(1)

    import tactile_envs  # noqa: F401
    from policies import MultiFidelity, MutualInformation, thesis_candidates
    from tactile_envs.objects import make_object

    spec = str(BUNNY) if obj == "bunny" else obj
    s0, sl, nv = hyper
    margin = 0.2
    # The region's longest side is 2 normalised units: noise variance noise_var there -> metres.
    obj_kw = {"up_axis": "y"} if obj == "bunny" else {}  # the Stanford bunny is y-up
    side = float(np.max(make_object(spec, **obj_kw).extent)) * (1 + 2 * margin)
    noise_m = float(np.sqrt(noise_var)) * side / 2.0
    env = gym.make(
        "TactileExploration-v0",
        object=spec,
        object_kwargs=obj_kw,
        R=resolution,
        K=16,
        action_type="point",
        initial_touches="extremes",
        touch_budget=budget,
        max_episode_steps=budget,
        sigma_0=s0,
        sigma_l=sl,
        noise_var=nv,
        prior_mean=prior,
        contact_noise=noise_m,
        region_margin=margin,
    )
    base = env.unwrapped
    env.reset(seed=seed)
    if policy_name == "multi_fidelity":
        policy = MultiFidelity(env.action_space, seed=seed, sigma_0=s0)
    else:
        policy = MutualInformation(env.action_space, seed=seed)
    terminated = truncated = False
    while not (terminated or truncated):
        est = base.estimator
        pts, _ = thesis_candidates(est, max_cand)
        k = policy.select(est, pts)
        action = np.clip(base.task.region.to_normalised(pts[k]), -1, 1).astype(np.float32)
        obs, _, terminated, truncated, info = env.step(action)
    side = float(np.max(base.task.region.hi - base.task.region.lo))
    env.close()
    return (
        obj,
        hyper,
        policy_name,
        seed,
        info["hausdorff"] / side,
        info["featured_hausdorff"] / side,
    )


def main(argv: list[str] | None = None) -> int:
    ap = script_parser(__doc__)
    ap.add_argument(
        "--objects",
        nargs="+",
        default=["duck", "bunny"],
        choices=["duck", "bunny"],
        help="objects (the bunny needs TACTILE_ENVS_MESHES)",
    )
    ap.add_argument("--runs", type=int, default=20, help="Monte Carlo runs per setting")
    ap.add_argument("--sets", type=int, default=None, help="only the first N hyperparameter sets")
    ap.add_argument("--budget", type=int, default=50, help="touches per run")
    ap.add_argument(
        "--noise-var", type=float, default=0.01, help="GPIS noise variance of the contacts"
    )
    ap.add_argument(
        "--max-candidates", type=int, default=600, help="estimated-surface points scored per touch"
    )
    ap.add_argument("--prior-mean", default="sphere", help="'sphere' or a number (thesis: 0)")
    ap.add_argument(
        "--workers", type=int, default=min(2, os.cpu_count() or 1), help="parallel processes"
    )
    args = ap.parse_args(argv)
    from tqdm import tqdm

    prior = args.prior_mean if args.prior_mean == "sphere" else float(args.prior_mean)
    tables = {"duck": (TABLE_3_4, 41, "Table 3.4"), "bunny": (TABLE_3_5, 51, "Table 3.5")}
    objects = []
    for obj in args.objects:
        if obj == "bunny" and BUNNY is None:
            print(
                "skipping Table 3.5: the Stanford bunny was not found (set TACTILE_ENVS_MESHES "
                "to a folder holding it as bunny.obj)"
            )
            continue
        objects.append(obj)
    jobs = []
    for obj in objects:
        table, res, _ = tables[obj]
        sets = list(table)[: args.sets]
        for hyper, pol, seed in itertools.product(
            sets, ("multi_fidelity", "mutual_information"), range(args.runs)
        ):
            jobs.append(
                (
                    obj,
                    hyper,
                    pol,
                    seed,
                    res,
                    args.budget,
                    args.noise_var,
                    args.max_candidates,
                    prior,
                )
            )
    results = []
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            results = list(tqdm(pool.map(run_one, jobs), total=len(jobs), desc="runs"))
    else:
        results = [run_one(j) for j in tqdm(jobs, desc="runs")]
    for obj in objects:
        table, res, title = tables[obj]
        side = THESIS_REGION_SIDE[obj]
        print(
            f"\n{title}: {obj}, {res}^3 grid, {args.budget} touches, {args.runs} runs; "
            "Hausdorff / region's longest side (ours | thesis)"
        )
        print(
            f"{'{s0, sl, se2}':>16s} | {'whole MF':>15s} | {'whole MI':>15s} | "
            f"{'featured MF':>15s} | {'featured MI':>15s}"
        )
        for hyper, thesis in table.items():
            sel = [r for r in results if r[0] == obj and r[1] == hyper]
            if not sel:
                continue
            cells = []
            for i, (pol, col) in enumerate(
                [
                    ("multi_fidelity", 4),
                    ("mutual_information", 4),
                    ("multi_fidelity", 5),
                    ("mutual_information", 5),
                ]
            ):
                ours = np.mean([r[col] for r in sel if r[2] == pol])
                cells.append(f"{ours:.4f} | {thesis[i] / side:.4f}")
            print(f"{str(hyper):>16s} | " + " | ".join(f"{c:>15s}" for c in cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
