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
``--oracle-decisions N`` also times N :class:`policies.GreedyOracle` decisions on the duck (median
ms per decision; with ``--compare-with``, the other checkout's figure and whether it chose the same
candidates).

    python scripts/bench_env.py --quick --oracle-decisions 4 --compare-with ../old-checkout
    python scripts/bench_env.py --quick --steps 0 --oracle-decisions 8 --oracle-shortlist 3 \\
        --compare-with ../old-checkout      # fast look-ahead vs the exact one, same choices?
    python scripts/bench_env.py --quick --steps 0 --oracle-agreement 6   # shortlist agreement
    python scripts/bench_env.py --quick --R 24 --K 64 --metric-points 1000 --compare-with DIR

``--vector N ...`` measures the training setting instead (``object="suite:train"``, a new object
and random placement every 40-touch episode, ``metric_points=1000``, R = 24, K = 64 unless
given): env steps/s of one env (with its step and reset ms), of ``gymnasium.vector.
AsyncVectorEnv`` of N single envs (one process each) and of the batched env of N
(``vectorization_mode="vector_entry_point"``, each of ``--workers`` thread counts), side by side
in one run, with their ratios to the first row; ``--compare-with DIR`` puts DIR's single env
(e.g. a worktree of an older commit) first, measured in a fresh process:

    python scripts/bench_env.py --vector 16 --K 64 --compare-with ../old-checkout

``--policies NAME ...`` times each policy's decisions (``act(obs)``, median ms over
``--policy-decisions`` states of one duck episode at ``--K`` and the first ``--R``, each policy on
the same states, the thesis sampler first as the baseline) and prints the ratio to the thesis
sampler's time:

    python scripts/bench_env.py --steps 0 --R 24 --K 64 \
        --policies learned:assets/checkpoints/exploration_ppo.zip

``--priors sphere learned`` times the single env's step in the training setting with each GPIS
prior mean (alternating runs, best of ``--repeats``), with the ratio to the first:

    python scripts/bench_env.py --priors sphere learned --vector-steps 400
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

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
    action_type: str,
    touch_model: str,
    r: int,
    k: int,
    steps: int,
    metric_points: int | None = None,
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
        # passed only when set: a checkout from before metric_points has no such argument
        **({} if metric_points is None else {"metric_points": metric_points}),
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
# Runs one of this file's benchmark functions in a fresh process that imports the project from
# another checkout: the measuring code is the same on both sides, only the library differs.
_CHILD = r"""
import importlib.util, json, sys
root, bench, name = sys.argv[1:4]
sys.path[:0] = [root]
spec = importlib.util.spec_from_file_location("bench_env_under_test", bench)
module = importlib.util.module_from_spec(spec)
spec.loader.exec_module(module)
print(json.dumps(getattr(module, name)(*json.loads(sys.argv[4]))))
"""


#: The training setting of ``--vector``: a new suite object and placement every episode.
TRAINING_KWARGS = dict(
    object="suite:train",
    touch_budget=40,
    randomize_pose=True,
    metric_points=1000,
)


def _random_valid(rng: np.random.Generator, masks: np.ndarray) -> np.ndarray:
    return np.array([rng.choice(np.flatnonzero(m)) for m in np.atleast_2d(masks)])


def bench_training(mode: str, n: int, steps: int, r: int, k: int, workers: int = 1) -> dict:
    """Env steps/s in the training setting (:data:`TRAINING_KWARGS`, random valid actions,
    episodes restarting): ``mode`` "single" (one env; also step and reset ms), "async"
    (``gymnasium.vector.AsyncVectorEnv`` of ``n`` single envs, one process each) or "batched"
    (the batched env of ``n``, ``workers`` threads). ``steps`` counts env steps in all. The same
    episodes run twice, untimed then timed: the timed pass reads every object from the warm
    disk cache (a first visit builds the object's mesh, ~0.3 s, once per machine)."""
    import gymnasium as gym

    import tactile_envs  # noqa: F401

    kw = {**TRAINING_KWARGS, "R": r, "K": k}

    def run(timed: bool) -> dict:
        rng = np.random.default_rng(0)
        if mode == "single":
            env = gym.make("TactileExploration-v0", **kw)
            obs, _ = env.reset(seed=0)
            t_step = t_reset = 0.0
            resets = 0
            start = time.perf_counter()
            for _ in range(steps):
                a = int(_random_valid(rng, obs["candidate_mask"])[0])
                t = time.perf_counter()
                obs, _, term, trunc, _ = env.step(a)
                t_step += time.perf_counter() - t
                if term or trunc:
                    t = time.perf_counter()
                    obs, _ = env.reset()
                    t_reset += time.perf_counter() - t
                    resets += 1
            total = time.perf_counter() - start
            env.close()
            return {
                "steps_per_s": steps / total,
                "step_ms": 1e3 * t_step / steps,
                "reset_ms": 1e3 * t_reset / max(resets, 1),
            }
        if mode == "async":
            env = gym.make_vec(
                "TactileExploration-v0", num_envs=n, vectorization_mode="async", **kw
            )
        else:
            env = gym.make_vec(
                "TactileExploration-v0",
                num_envs=n,
                vectorization_mode="vector_entry_point",
                workers=workers,
                **kw,
            )
        obs, _ = env.reset(seed=0)
        batches = max(1, steps // n)
        start = time.perf_counter()
        for _ in range(batches):
            obs, *_ = env.step(_random_valid(rng, obs["candidate_mask"]))
        total = time.perf_counter() - start
        env.close()
        return {"steps_per_s": batches * n / total}

    run(timed=False)
    return run(timed=True)


def _training_header(args: Any, per_row: str) -> tuple[int, int, int]:
    """Print what the training-setting tables measure; return their (R, K, steps)."""
    r, k = (args.R or [24])[0], args.K
    steps = args.vector_steps
    print(
        f"training setting: TactileExploration-v1, object='suite:train', R={r}, K={k}, "
        f"touch_budget=40, randomize_pose=True, metric_points=1000, random valid actions, "
        f"{steps} {per_row}"
    )
    return r, k, steps


def print_vector_table(args: Any) -> None:
    """``--vector``: single env, AsyncVectorEnv and the batched env side by side (one run)."""
    r, k, steps = _training_header(args, "env steps per row (warm disk cache)")
    rows: list[tuple[str, dict]] = []
    if args.compare_with is not None:
        rows.append(
            (
                f"single env, {args.compare_with} (before)",
                run_in(args.compare_with.resolve(), "bench_training", "single", 1, steps, r, k),
            )
        )
    rows.append(("single env (this checkout)", bench_training("single", 1, steps, r, k)))
    for n in args.vector:
        rows.append((f"AsyncVectorEnv, N={n}", bench_training("async", n, steps, r, k)))
        for w in args.workers:
            rows.append(
                (f"batched env, N={n}, workers={w}", bench_training("batched", n, steps, r, k, w))
            )
    base = rows[0][1]["steps_per_s"]
    print(f"{'':>46s} {'steps/s':>9s} {'ratio':>7s} {'step ms':>8s} {'reset ms':>9s}")
    for name, row in rows:
        extra = ""
        if "step_ms" in row:
            extra = f" {row['step_ms']:8.2f} {row['reset_ms']:9.1f}"
        print(f"{name:>46s} {row['steps_per_s']:9.1f} {row['steps_per_s'] / base:6.1f}x{extra}")
    print(f"(ratio: to '{rows[0][0]}')")


def bench_priors(priors: list[str], steps: int, r: int, k: int) -> dict[str, dict]:
    """Step and reset ms of one single env per prior mean in the training setting, stepped in
    turn in one process: each round steps every env once (the same random valid-action stream
    per env), so that the machine's speed, which drifts by tens of percent over a minute on a
    shared host, is the same for every prior. Each env runs its episodes once untimed (a warm
    disk cache), then again timed."""
    import gymnasium as gym

    import tactile_envs  # noqa: F401

    envs = {
        prior: gym.make(
            "TactileExploration-v0", **{**TRAINING_KWARGS, "R": r, "K": k, "prior_mean": prior}
        )
        for prior in priors
    }
    out: dict[str, dict] = {}
    for timed in (False, True):
        rngs = {prior: np.random.default_rng(0) for prior in priors}
        obs = {prior: env.reset(seed=0)[0] for prior, env in envs.items()}
        acc = {prior: {"step": 0.0, "reset": 0.0, "resets": 0} for prior in priors}
        for _ in range(steps):
            for prior, env in envs.items():
                a = int(_random_valid(rngs[prior], obs[prior]["candidate_mask"])[0])
                t = time.perf_counter()
                obs[prior], _, term, trunc, _ = env.step(a)
                acc[prior]["step"] += time.perf_counter() - t
                if term or trunc:
                    t = time.perf_counter()
                    obs[prior], _ = env.reset()
                    acc[prior]["reset"] += time.perf_counter() - t
                    acc[prior]["resets"] += 1
        if timed:
            for prior, row in acc.items():
                busy = row["step"] + row["reset"]
                out[prior] = {
                    "step_ms": 1e3 * row["step"] / steps,
                    "reset_ms": 1e3 * row["reset"] / max(row["resets"], 1),
                    "steps_per_s": steps / busy,
                }
    for env in envs.values():
        env.close()
    return out


def print_prior_table(args: Any) -> None:
    """``--priors``: the single env's step in the training setting with each GPIS prior mean,
    the envs stepped in turn in one process (:func:`bench_priors`), ``--repeats`` times (best of
    each), with the ratio to the first prior."""
    r, k, steps = _training_header(
        args, f"env steps per prior, the envs stepped in turn, best of {args.repeats} runs"
    )
    best: dict[str, dict] = {}
    for _ in range(args.repeats):
        for prior, res in bench_priors(list(args.priors), steps, r, k).items():
            if prior not in best or res["step_ms"] < best[prior]["step_ms"]:
                best[prior] = res
    base = best[args.priors[0]]["step_ms"]
    print(f"{'prior_mean':>40s} {'step ms':>8s} {'ratio':>6s} {'steps/s':>8s} {'reset ms':>9s}")
    for prior in args.priors:
        row = best[prior]
        print(
            f"{prior:>40s} {row['step_ms']:8.2f} {row['step_ms'] / base:5.2f}x "
            f"{row['steps_per_s']:8.1f} {row['reset_ms']:9.1f}"
        )
    print(f"(ratio: step time to prior_mean={args.priors[0]!r}; steps/s: of the time in the env)")


def run_in(root: Path, name: str, *args: object) -> object:
    """This file's function ``name(*args)`` in a fresh process importing the checkout ``root``."""
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(root), __file__, name, json.dumps(args)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def compare(other: Path, args: tuple, repeats: int, here_args: tuple = ()) -> tuple[float, float]:
    """Best steps/s of this checkout and of ``other``, measured alternately ``repeats`` times;
    ``here_args`` are passed to this checkout's runs only (e.g. ``metric_points``)."""
    here, there = [], []
    for _ in range(repeats):
        here.append(run_in(_ROOT, "bench_steps", *args, *here_args)[0])
        there.append(run_in(other, "bench_steps", *args)[0])
    return max(here), max(there)


def bench_oracle(
    r: int, k: int, decisions: int, shortlist: int | None = None, margin: float | None = None
) -> tuple[float, list[int]]:
    """Median ms per :class:`policies.GreedyOracle` decision over ``decisions`` steps on the duck
    (seed 0), and the chosen candidates; ``shortlist`` is passed on only when set (a checkout
    from before the fast look-ahead has no such argument)."""
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies import GreedyOracle

    env = gym.make("TactileExploration-v0", object="duck", R=r, K=k)
    kwargs = {} if shortlist is None else {"shortlist": shortlist}
    if margin is not None:
        kwargs["shortlist_margin"] = margin
    oracle = GreedyOracle(env, **kwargs)
    obs, _ = env.reset(seed=0)
    times, choices = [], []
    for _ in range(decisions):
        t0 = time.perf_counter()
        action = oracle.act(obs)
        times.append(time.perf_counter() - t0)
        choices.append(int(action))
        obs, *_ = env.step(action)
    env.close()
    return 1000.0 * float(sorted(times)[len(times) // 2]), choices


def bench_policies(names: list[str], r: int, k: int, decisions: int) -> dict[str, float]:
    """Median ms per decision of each policy (``act(obs)``) on the same ``decisions`` states of
    one duck episode (seed 0, walked by the thesis sampler), one BLAS and torch thread."""
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies import make_policy
    from tactile_envs.threads import blas_limit

    env = gym.make("TactileExploration-v0", object="duck", R=r, K=k, touch_budget=decisions)
    try:
        policies = {name: make_policy(name, env, seed=0) for name in names}
        walker = make_policy("multi_fidelity", env, seed=0)
        times: dict[str, list[float]] = {name: [] for name in names}
        obs, _ = env.reset(seed=0)
        with blas_limit(1):
            for _ in range(decisions):
                for name, policy in policies.items():
                    t0 = time.perf_counter()
                    policy.act(obs)
                    times[name].append(time.perf_counter() - t0)
                obs, _, terminated, truncated, _ = env.step(walker.act(obs))
                if terminated or truncated:
                    break
    finally:
        env.close()
    return {name: 1000.0 * float(sorted(t)[len(t) // 2]) for name, t in times.items()}


def oracle_agreement(
    objects: list[str], seeds: list[int], steps: int, r: int, k: int
) -> dict[str, object]:
    """Where the exact best candidate ranks in :meth:`policies.GreedyOracle.screen`'s order.

    For each object and seed, ``steps`` states (alternately after the exact oracle's touch and a
    random one); at each the exact look-ahead error of every evaluated candidate and the screen's
    proxy. A shortlist of ``s`` makes the exact choice whenever that rank is below ``s`` (for
    exactly tied candidates, one of equal error); also the size of the adaptive shortlist
    (``shortlist=4, shortlist_margin=0.2``) at each state.
    """
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies import GreedyOracle
    from tactile_envs.threads import blas_limit

    ranks, names, adaptive, screen_s, exact_s = [], [], [], [], []
    for name in objects:
        for seed in seeds:
            env = gym.make("TactileExploration-v0", object=name, R=r, K=k)
            oracle = GreedyOracle(env, shortlist=1)
            margin = GreedyOracle(env, shortlist=4, shortlist_margin=0.2)
            env.reset(seed=seed)
            env.action_space.seed(seed)
            for step in range(steps):
                valid = oracle.evaluated_candidates()
                with blas_limit(1):
                    t0 = time.perf_counter()
                    proxy = oracle.screen(valid)
                    t1 = time.perf_counter()
                    exact = np.array([oracle.lookahead(int(c)) for c in valid])
                    exact_s.append((time.perf_counter() - t1) / len(valid))
                screen_s.append(t1 - t0)
                best = int(np.argmin(exact))
                # a tie (the sphere's symmetric candidates) counts for its best-screened member
                rank = np.argsort(np.argsort(proxy, kind="stable"))
                ranks.append(int(rank[exact == exact[best]].min()))
                names.append(name)
                adaptive.append(margin.shortlist_size(proxy))
                action = int(valid[best]) if step % 2 == 0 else env.action_space.sample()
                env.step(action)
            env.close()
    return {
        "ranks": ranks,
        "objects": names,
        "adaptive": adaptive,
        "screen_ms": 1000.0 * float(np.median(screen_s)),
        "exact_ms": 1000.0 * float(np.median(exact_s)),
    }


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument(
        "--steps", type=int, default=100, help="env steps timed per ray setting (0: none)"
    )
    p.add_argument(
        "--physics-steps", type=int, default=5, help="env steps timed per physics setting"
    )
    p.add_argument("--K", type=int, default=128, help="candidate touch points per step")
    p.add_argument(
        "--memory-touches", type=int, default=300, help="touches of the memory measurement"
    )
    p.add_argument("--quick", action="store_true", help="ray touches only, R in {16, 32}")
    p.add_argument(
        "--R", type=int, nargs="+", default=None, help="grid resolutions of the ray rows"
    )
    p.add_argument(
        "--metric-points",
        type=int,
        default=None,
        help="metric_points of this checkout's envs (the --compare-with side keeps its default)",
    )
    p.add_argument(
        "--compare-with",
        type=Path,
        default=None,
        metavar="DIR",
        help="another checkout of the project to measure side by side (before/after)",
    )
    p.add_argument("--repeats", type=int, default=3, help="alternations for --compare-with")
    p.add_argument(
        "--oracle-decisions",
        type=int,
        default=0,
        help="also time this many GreedyOracle decisions on the duck at R=32 (ms per decision)",
    )
    p.add_argument(
        "--oracle-shortlist",
        type=int,
        default=None,
        help="GreedyOracle(shortlist=S) on this checkout for --oracle-decisions (default exact)",
    )
    p.add_argument(
        "--oracle-margin",
        type=float,
        default=None,
        help="GreedyOracle(shortlist_margin=M) with --oracle-shortlist (adaptive shortlist)",
    )
    p.add_argument(
        "--oracle-agreement",
        type=int,
        default=0,
        metavar="STEPS",
        help="also measure how often a shortlist keeps the exact best candidate: STEPS states "
        "per object and seed",
    )
    p.add_argument(
        "--oracle-objects",
        nargs="+",
        default=["duck", "sphere", "teapot"],
        help="objects of --oracle-agreement",
    )
    p.add_argument(
        "--oracle-seeds", type=int, nargs="+", default=[0, 1, 2], help="seeds of --oracle-agreement"
    )
    p.add_argument(
        "--policies",
        nargs="+",
        default=[],
        help="also time these policies' decisions (names or learned:PATH) beside the sampler",
    )
    p.add_argument("--policy-decisions", type=int, default=20, help="states timed by --policies")
    p.add_argument(
        "--vector",
        type=int,
        nargs="+",
        default=None,
        metavar="N",
        help="training-setting throughput: single env, AsyncVectorEnv and the batched env of N "
        "(with --compare-with DIR, DIR's single env first); R from --R (default 24), --K",
    )
    p.add_argument(
        "--vector-steps", type=int, default=640, help="env steps per --vector row (all envs)"
    )
    p.add_argument(
        "--workers", type=int, nargs="+", default=[1, 2], help="batched env threads (--vector)"
    )
    p.add_argument(
        "--priors",
        nargs="+",
        default=None,
        metavar="PRIOR",
        help="step cost per GPIS prior mean in the training setting (e.g. sphere learned); the "
        "first is the baseline",
    )
    args = p.parse_args(argv)
    if args.priors:
        print_prior_table(args)
        return 0
    if args.compare_with is not None and not (args.compare_with / "tactile_envs").is_dir():
        p.error(f"--compare-with {str(args.compare_with)!r} is not a tactile-envs checkout")
    if args.vector:
        print_vector_table(args)
        return 0
    rs = (16, 32) if args.quick else (16, 32, 41)
    if args.R is not None:
        rs = tuple(args.R)
    models = ("ray",) if args.quick else ("ray", "physics")
    print(
        f"TactileExploration-v0 on 'duck', K={args.K}, random actions, "
        f"metric_points={args.metric_points}"
    )
    head = f"{'action':>10s} {'touch':>8s} {'R':>4s} {'steps/s':>9s} {'reset s':>8s}"
    if args.compare_with is not None:
        head += f" {'this':>8s} {'other':>8s} {'ratio':>6s}"
    print(head)
    for touch_model in models if args.steps > 0 else ():
        for action_type in ("candidate", "point"):
            for r in rs if touch_model == "ray" else (32,):
                n = args.steps if touch_model == "ray" else args.physics_steps
                sps, t_reset = bench_steps(
                    action_type, touch_model, r, args.K, n, args.metric_points
                )
                row = f"{action_type:>10s} {touch_model:>8s} {r:>4d} {sps:>9.1f} {t_reset:>8.2f}"
                if args.compare_with is not None:
                    job = (action_type, touch_model, r, args.K, n)
                    here, there = compare(
                        args.compare_with.resolve(), job, args.repeats, (args.metric_points,)
                    )
                    row += f" {here:>8.1f} {there:>8.1f} {here / there:>6.2f}"
                print(row, flush=True)
    if args.oracle_decisions > 0:
        ms, choices = bench_oracle(
            32, args.K, args.oracle_decisions, args.oracle_shortlist, args.oracle_margin
        )
        row = (
            f"GreedyOracle(shortlist={args.oracle_shortlist}, shortlist_margin="
            f"{args.oracle_margin}), R=32, K={args.K}: {ms:.1f} ms per decision"
        )
        if args.compare_with is not None:
            # Alternating fresh processes, best median of each side (as the steps/s rows).
            job = (32, args.K, args.oracle_decisions)
            here_ms, there_ms = [], []
            for _ in range(args.repeats):
                mine = (args.oracle_shortlist, args.oracle_margin)
                here_ms.append(run_in(_ROOT, "bench_oracle", *job, *mine)[0])
                there, their_choices = run_in(args.compare_with.resolve(), "bench_oracle", *job)
                there_ms.append(there)
            ms, there = min(here_ms), min(there_ms)
            same = sum(a == b for a, b in zip(choices, their_choices))
            same = f"same choice at {same} of {len(choices)} decisions" + (
                "" if choices == their_choices else f" (this {choices}, other {their_choices})"
            )
            row += (
                f"; side by side (best of {args.repeats}): this {ms:.1f} ms, other checkout "
                f"{there:.0f} ms ({there / ms:.1f}x this), {same}"
            )
        print(row, flush=True)
    if args.oracle_agreement > 0:
        res = oracle_agreement(
            args.oracle_objects, args.oracle_seeds, args.oracle_agreement, 32, args.K
        )
        ranks = np.asarray(res["ranks"])
        print(
            f"GreedyOracle.screen over {len(ranks)} states: {res['screen_ms']:.1f} ms per screen, "
            f"{res['exact_ms']:.1f} ms per exact look-ahead; the exact best is kept by"
        )
        print("  " + ", ".join(f"shortlist {s}: {np.mean(ranks < s):.1%}" for s in (1, 2, 3, 4, 8)))
        size = np.asarray(res["adaptive"])
        print(
            f"  shortlist 4, shortlist_margin 0.2: {np.mean(ranks < size):.1%}, "
            f"{size.mean():.2f} exact look-aheads per decision"
        )
        names = np.asarray(res["objects"])
        for name in args.oracle_objects:
            r = ranks[names == name]
            kept = ", ".join(f"{s}: {np.mean(r < s):.0%}" for s in (1, 2, 3, 4))
            print(f"  {name} ({len(r)} states), shortlist {kept}; ranks {r.tolist()}")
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
    if args.policies:
        names = ["multi_fidelity", *[n for n in args.policies if n != "multi_fidelity"]]
        ms = bench_policies(names, rs[0], args.K, args.policy_decisions)
        print(f"policy decisions on the duck, R={rs[0]}, K={args.K} (median ms, ratio to MF)")
        for name in names:
            print(f"{name:>50s} {ms[name]:8.2f} ms {ms[name] / ms['multi_fidelity']:6.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
