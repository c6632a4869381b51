"""Benchmark of the GPIS core against a scikit-learn refit, measured side by side in one run.

Run from the repository root::

    python scripts/bench_gpis.py [--json results.json] [--seed 0] [--blas-threads 1]

Prints, for n in {10, 50, 100, 300} observations and 41^3 / 51^3 grids, the time of one incremental
update plus grid mean/variance read-out of :class:`GPISPosterior` beside a scikit-learn
``GaussianProcessRegressor`` refit + grid prediction with the same fixed kernel
(``ConstantKernel * RBF``, noise via ``alpha``, ``optimizer=None``), their ratio and the max
differences of mean and std; the whole 300-touch sequence on 41^3; the MI denominators of Eq. 3.14
for m in {1000, 4000} candidates beside a naive per-candidate solve (timed on a subset and
extrapolated); one env-like step at R = 32; and touches with contact normals (each a block of 4
rows: f = 0 and the 3 gradient components) at n in {10, 50, 100, 300} touches on 41^3, the
per-touch update + grid read-out beside a direct batch solve of the same joint system (dense
Cholesky, grid in chunks), with the max differences of mean and variance, and the whole 300-touch
episode with normals. Times are the best of a few repeats (the machine is
shared and noisy). Finishes in well under a minute on a 2-core machine.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path


def _early_blas_threads(argv: list[str]) -> None:
    """Set ``OPENBLAS_NUM_THREADS`` from ``--blas-threads`` before numpy loads OpenBLAS: limiting
    threads only at run time (threadpoolctl) left small triangular solves ~100x slower after a
    large GEMM on a loaded machine."""
    n = "1"
    for i, a in enumerate(argv):
        if a == "--blas-threads" and i + 1 < len(argv):
            n = argv[i + 1]
        elif a.startswith("--blas-threads="):
            n = a.split("=", 1)[1]
    if n.strip() not in ("0", ""):
        os.environ.setdefault("OPENBLAS_NUM_THREADS", n.strip())


_early_blas_threads(sys.argv[1:])

import numpy as np  # noqa: E402

try:
    import tactile_envs.gpis as gp
except ImportError:  # running from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    import tactile_envs.gpis as gp
from tactile_envs.io import atomic_write_json  # noqa: E402
from tactile_scripts.cli import script_parser  # noqa: E402

KERNEL = gp.SquaredExponentialKernel(sigma_0=1.0, sigma_l=0.25, noise_var=0.05)


def sphere_touches(rng: np.random.Generator, n: int, r: float = 0.6) -> np.ndarray:
    d = rng.normal(size=(n, 3))
    return r * d / np.linalg.norm(d, axis=1)[:, None]


def observations(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n GPIS observations: mostly surface touches (0), some interior (-1) / exterior (+1)."""
    x = sphere_touches(rng, n)
    y = np.zeros(n)
    kinds = rng.random(n)
    x[kinds < 0.1] *= 0.3
    y[kinds < 0.1] = -1.0
    x[kinds > 0.85] *= 1.5
    y[kinds > 0.85] = 1.0
    return x, y


def time_ours(x: np.ndarray, y: np.ndarray, grid: gp.RegularGrid, repeats: int, dtype) -> tuple:
    """Best time of one append (last ``repeats`` observations) + grid mean/variance read-out."""
    n = len(x)
    post = gp.GPISPosterior(KERNEL, grid, prior_mean=0.0, anchors=None, grid_dtype=dtype)
    post.add_observations(x[: n - repeats], y[: n - repeats])
    times = []
    for i in range(n - repeats, n):
        t0 = time.perf_counter()
        post.add_observation(x[i], y[i])
        mean = post.mean_grid()
        var = post.variance_grid()
        times.append(time.perf_counter() - t0)
    return float(np.min(times)), mean.reshape(-1), var.reshape(-1)


def time_sklearn(x: np.ndarray, y: np.ndarray, grid_points: np.ndarray, repeats: int) -> tuple:
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel

    kernel = ConstantKernel(KERNEL.signal_var, "fixed") * RBF(KERNEL.sigma_l, "fixed")
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        gpr = GaussianProcessRegressor(kernel, alpha=KERNEL.noise_var, optimizer=None)
        gpr.fit(x, y)
        mean, std = gpr.predict(grid_points, return_std=True)
        times.append(time.perf_counter() - t0)
    return float(np.min(times)), mean, std


def bench_update(rng: np.random.Generator) -> list[dict]:
    rows = []
    for res in (41, 51):
        grid = gp.RegularGrid([-1, -1, -1], [1, 1, 1], res)
        pts = grid.points
        for n in (10, 50, 100, 300):
            x, y = observations(rng, n)
            ours, mean, var = time_ours(x, y, grid, repeats=7, dtype=np.float64)
            ours32, mean32, _ = time_ours(x, y, grid, repeats=7, dtype=np.float32)
            sk, sk_mean, sk_std = time_sklearn(x, y, pts, repeats=2 if n <= 100 else 1)
            rows.append(
                {
                    "grid": f"{res}^3",
                    "n": n,
                    "ours_ms": 1e3 * ours,
                    "ours_f32_ms": 1e3 * ours32,
                    "sklearn_ms": 1e3 * sk,
                    "ratio": sk / ours,
                    "max_dmean": float(np.abs(mean - sk_mean).max()),
                    "max_dstd": float(np.abs(np.sqrt(var) - sk_std).max()),
                    "max_dmean_f32": float(np.abs(mean32 - sk_mean).max()),
                }
            )
            print(
                f"  {res}^3 n={n:3d}: ours {1e3 * ours:7.2f} ms (f32 {1e3 * ours32:6.2f})  "
                f"sklearn {1e3 * sk:8.1f} ms  x{sk / ours:6.1f}",
                flush=True,
            )
    return rows


def bench_sequence(rng: np.random.Generator) -> dict:
    grid = gp.RegularGrid([-1, -1, -1], [1, 1, 1], 41)
    touches = sphere_touches(rng, 300)
    out = {}
    for label, kwargs in (
        ("zero mean, W&F anchors, float64", {"prior_mean": 0.0}),
        ("zero mean, W&F anchors, float32", {"prior_mean": 0.0, "grid_dtype": np.float32}),
        ("default (sphere prior refit), float64", {}),
        ("default (sphere prior refit), float32", {"grid_dtype": np.float32}),
    ):
        t0 = time.perf_counter()
        post = gp.GPISPosterior(KERNEL, grid, **kwargs)
        for p in touches:
            post.add_surface_point(p)
            post.mean_grid()  # read the grid after every touch, as an env step does
            post.variance_grid()
        out[label] = time.perf_counter() - t0
    return out


def _batch_joint(post: gp.GPISPosterior, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Grid mean/variance of ``post``'s joint value/gradient system by one dense solve."""
    import scipy.linalg

    x, y = post.observations
    kinds = post.observation_kinds
    prior = post.prior_mean
    k = KERNEL.joint_cross(x, kinds, x, kinds)
    k[np.diag_indices_from(k)] += post.noise_variances + post.jitter
    m = prior(x).copy()
    g = kinds > 0
    m[g] = prior.gradient(x[g])[np.arange(int(g.sum())), kinds[g] - 1]
    chol = scipy.linalg.cholesky(k, lower=True)
    alpha = scipy.linalg.cho_solve((chol, True), y - m)
    q = post.grid.points
    mean = prior(q).astype(np.float64)
    var = np.full(len(q), KERNEL.signal_var)
    zeros = np.zeros(chunk, dtype=np.int8)
    for lo in range(0, len(q), chunk):
        sl = slice(lo, min(lo + chunk, len(q)))
        kq = KERNEL.joint_cross(q[sl], zeros[: sl.stop - lo], x, kinds)
        mean[sl] += kq @ alpha
        b = scipy.linalg.solve_triangular(chol, kq.T, lower=True)
        var[sl] -= np.einsum("ij,ij->j", b, b)
    return mean, np.maximum(var, 0.0)


def bench_normals(rng: np.random.Generator, repeats: int = 5) -> dict:
    """Touches with normals on 41^3: per-touch update vs a batch solve; the 300-touch episode."""
    grid = gp.RegularGrid([-1, -1, -1], [1, 1, 1], 41)
    prior = gp.SphereMean([0.0, 0.0, 0.0], 0.5)
    rows = []
    for n in (10, 50, 100, 300):
        touches = sphere_touches(rng, n)
        normals = touches / np.linalg.norm(touches, axis=1)[:, None]
        normals += 0.1 * rng.normal(size=normals.shape)  # not exactly the prior's gradient
        out = {}
        for dtype in (np.float64, np.float32):
            post = gp.GPISPosterior(KERNEL, grid, prior_mean=prior, anchors=None, grid_dtype=dtype)
            post.add_surface_normals(touches[: n - repeats], normals[: n - repeats])
            post.mean_grid()
            times = []
            for i in range(n - repeats, n):
                t0 = time.perf_counter()
                post.add_surface_normals(touches[i : i + 1], normals[i : i + 1])
                mean = post.mean_grid().reshape(-1)
                var = post.variance_grid().reshape(-1)
                times.append(time.perf_counter() - t0)
            out[dtype] = (float(np.min(times)), mean, var, post)
        t0 = time.perf_counter()
        b_mean, b_var = _batch_joint(out[np.float64][3])
        t_batch = time.perf_counter() - t0
        ours, mean, var, post = out[np.float64]
        rows.append(
            {
                "n_touches": n,
                "n_observations": post.n_observations,
                "ours_ms": 1e3 * ours,
                "ours_f32_ms": 1e3 * out[np.float32][0],
                "batch_ms": 1e3 * t_batch,
                "ratio": t_batch / ours,
                "max_dmean": float(np.abs(mean - b_mean).max()),
                "max_dvar": float(np.abs(var - b_var).max()),
                "max_dmean_f32": float(np.abs(out[np.float32][1] - b_mean).max()),
            }
        )
        print(
            f"  normals n={n:3d} ({post.n_observations} obs): ours {1e3 * ours:6.2f} ms "
            f"(f32 {1e3 * out[np.float32][0]:6.2f})  batch {1e3 * t_batch:8.1f} ms",
            flush=True,
        )
    touches = sphere_touches(rng, 300)
    normals = touches / np.linalg.norm(touches, axis=1)[:, None]
    episode = {}
    for label, kwargs in (
        ("default (W&F anchors, sphere prior refit), float64", {}),
        ("default (W&F anchors, sphere prior refit), float32", {"grid_dtype": np.float32}),
    ):
        t0 = time.perf_counter()
        post = gp.GPISPosterior(KERNEL, grid, **kwargs)
        for i in range(300):
            post.add_surface_normals(touches[i : i + 1], normals[i : i + 1])
            post.mean_grid()
            post.variance_grid()
        episode[label] = time.perf_counter() - t0
    return {"update": rows, "episode_s": episode}


def naive_denominator(c: np.ndarray, i: int) -> float:
    rest = np.delete(np.arange(len(c)), i)
    k_rr = KERNEL(c[rest]) + KERNEL.noise_var * np.eye(len(rest))
    k_ir = KERNEL(c[i : i + 1], c[rest])[0]
    return KERNEL.signal_var + KERNEL.noise_var - k_ir @ np.linalg.solve(k_rr, k_ir)


def bench_mi(rng: np.random.Generator) -> list[dict]:
    rows = []
    for m, subset in ((1000, 12), (4000, 2)):
        c = sphere_touches(rng, m) + 0.01 * rng.normal(size=(m, 3))
        times = []
        for _ in range(3 if m <= 1000 else 1):
            t0 = time.perf_counter()
            den = gp.mi_denominators(c, KERNEL)
            times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        naive = [naive_denominator(c, i) for i in range(subset)]
        t_naive = (time.perf_counter() - t0) / subset * m
        rows.append(
            {
                "m": m,
                "ours_ms": 1e3 * float(np.min(times)),
                "naive_extrapolated_s": t_naive,
                "naive_subset": subset,
                "ratio": t_naive / float(np.min(times)),
                "max_rel_diff": float(np.max(np.abs(den[:subset] - naive) / np.array(naive))),
            }
        )
    return rows


def bench_env_step(rng: np.random.Generator, steps: int = 40) -> dict:
    """One env-like step at R = 32: touch + 3 free-space points, level set, MI + gamma on 256."""
    grid = gp.RegularGrid([-1, -1, -1], [1, 1, 1], 32)
    post = gp.GPISPosterior(KERNEL, grid)
    touches = sphere_touches(rng, steps + 6)
    post.add_surface_points(touches[:6])
    times = []
    for p in touches[6:]:
        t0 = time.perf_counter()
        post.add_surface_point(p)
        post.add_exterior_points(p[None, :] * np.array([[1.2], [1.4], [1.6]]))
        surf = gp.estimate_surface(post)
        idx = surf.subsample(256, rng)
        cand = surf.vertices[idx]
        phi = gp.mutual_information_gain(post, cand)
        gamma = gp.surface_variation(surf.vertices, 16, query_points=cand)
        alpha = gp.multi_fidelity_weight(post.mean_variance(), KERNEL.sigma_0)
        score = alpha * gp.normalise_criterion(phi) + (1 - alpha) * gp.normalise_criterion(gamma)
        _ = int(np.argmax(score))
        times.append(time.perf_counter() - t0)
    return {
        "steps": steps,
        "final_n_observations": post.n_observations,
        "mean_step_ms": 1e3 * float(np.mean(times)),
        "last10_step_ms": 1e3 * float(np.mean(times[-10:])),
        "steps_per_s": 1.0 / float(np.mean(times)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--seed", type=int, default=0, help="numpy Generator seed")
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    parser.add_argument(
        "--blas-threads",
        type=int,
        default=1,
        help=(
            "BLAS threads for both sides (threadpoolctl; 1: on a shared, oversubscribed "
            "machine threaded BLAS ran 10-30x slower); 0 = leave as configured"
        ),
    )
    args = parser.parse_args(argv)
    if args.blas_threads > 0:
        from threadpoolctl import threadpool_limits

        threadpool_limits(args.blas_threads, user_api="blas")
    try:
        from threadpoolctl import threadpool_info

        blas = [f"{i['internal_api']}:{i['num_threads']}" for i in threadpool_info()]
    except ImportError:  # pragma: no cover
        blas = ["unknown"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"BLAS threads {', '.join(blas)}; {os.cpu_count()} CPUs; load average {load:.1f}")
    rng = np.random.default_rng(args.seed)
    t_start = time.perf_counter()

    print("Per-observation update + grid mean/variance (ours) vs scikit-learn refit + predict:")
    update = bench_update(rng)
    print()
    print(
        "| grid | n | ours (ms) | ours f32 (ms) | sklearn refit (ms) | ratio "
        "| max|d mean| | max|d std| | max|d mean| f32 |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in update:
        print(
            f"| {r['grid']} | {r['n']} | {r['ours_ms']:.2f} | {r['ours_f32_ms']:.2f} | "
            f"{r['sklearn_ms']:.1f} | {r['ratio']:.0f}x | {r['max_dmean']:.1e} | "
            f"{r['max_dstd']:.1e} | {r['max_dmean_f32']:.1e} |"
        )

    seq = bench_sequence(rng)
    print()
    print(
        "Whole 300-touch sequence on 41^3 (27 anchors + 300 touches, grid mean/variance read "
        "after each):"
    )
    print("| configuration | time (s) |")
    print("|---|---|")
    for label, t in seq.items():
        print(f"| {label} | {t:.2f} |")

    mi = bench_mi(rng)
    print()
    print(
        "MI denominators V(x_i | other candidates) = 1/(K^-1)_ii (Eq. 3.14) vs per-candidate "
        "solves:"
    )
    print("| m | ours (ms) | naive (s, extrapolated) | ratio | max rel. diff |")
    print("|---|---|---|---|---|")
    for r in mi:
        print(
            f"| {r['m']} | {r['ours_ms']:.1f} | {r['naive_extrapolated_s']:.1f} "
            f"(from {r['naive_subset']}) | {r['ratio']:.0f}x | {r['max_rel_diff']:.1e} |"
        )

    env = bench_env_step(rng)
    print()
    print(
        f"Env-like step at R=32 (touch + 3 free-space points, level set, MI + gamma on 256 "
        f"candidates): {env['mean_step_ms']:.1f} ms mean, {env['last10_step_ms']:.1f} ms over the "
        f"last 10 (n = {env['final_n_observations']}), {env['steps_per_s']:.0f} steps/s"
    )

    normals = bench_normals(rng)
    print()
    print(
        "Touches with contact normals (4 rows each), 41^3, fixed sphere prior: per-touch update + "
        "grid mean/variance vs a direct batch solve of the same joint system:"
    )
    print(
        "| touches | observations | ours (ms) | ours f32 (ms) | batch (ms) | ratio "
        "| max|d mean| | max|d var| | max|d mean| f32 |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in normals["update"]:
        print(
            f"| {r['n_touches']} | {r['n_observations']} | {r['ours_ms']:.2f} | "
            f"{r['ours_f32_ms']:.2f} | {r['batch_ms']:.0f} | {r['ratio']:.0f}x | "
            f"{r['max_dmean']:.1e} | {r['max_dvar']:.1e} | {r['max_dmean_f32']:.1e} |"
        )
    print("Whole 300-touch episode with normals on 41^3 (grid read after each touch):")
    print("| configuration | time (s) |")
    print("|---|---|")
    for label, t in normals["episode_s"].items():
        print(f"| {label} | {t:.2f} |")

    total = time.perf_counter() - t_start
    print(f"\nTotal benchmark time: {total:.0f} s")
    results = {
        "update": update,
        "sequence_s": seq,
        "mi": mi,
        "env_step": env,
        "normals": normals,
        "total_s": total,
        "blas": blas,
        "load_average": load,
    }
    targets = {
        "n100_41_ratio>=50": next(r for r in update if r["grid"] == "41^3" and r["n"] == 100)[
            "ratio"
        ]
        >= 50,
        "n100_41_dmean<=1e-6": next(r for r in update if r["grid"] == "41^3" and r["n"] == 100)[
            "max_dmean"
        ]
        <= 1e-6,
        "sequence300_41_zero_mean<2s": seq["zero mean, W&F anchors, float64"] < 2.0,
        "mi_m1000<150ms": mi[0]["ours_ms"] < 150,
        "normals_n100_41<10ms": normals["update"][2]["ours_ms"] < 10.0,
        "normals_n100_41_dmean<=1e-8": normals["update"][2]["max_dmean"] <= 1e-8,
        "normals_episode300_41<6s": min(normals["episode_s"].values()) < 6.0,
    }
    results["targets"] = targets
    print("Targets: " + ", ".join(f"{k}: {'met' if v else 'MISSED'}" for k, v in targets.items()))
    if args.json is not None:
        atomic_write_json(args.json, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
