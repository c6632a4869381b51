"""Reproduce thesis Table 3.3: conventional vs sequential GPR for greedy MI point selection.

Monte Carlo (Section 3.5.2): the reference points are N random numbers uniform in (-2, 2); two of
them are drawn as the first samples, then n_s - 2 more are selected one at a time by the maximum
mutual-information gain (Eq. 3.14) over the remaining reference points, with hyperparameters
[sigma_0, sigma_l, sigma_eps] = [1, 1, 1]. Both methods must pick the same points; only the cost
differs:

* conventional GPR: at every step the numerator V(x | X_sn) by a fresh solve with Sigma_XsXs
  (Eq. 3.25), and each denominator V(x | X_bar) by its own solve with Sigma_XbarXbar minus the
  candidate's row and column (Eq. 3.33/3.34), as the thesis describes;
* sequential GPR: the numerator by the rank-one update of Eq. (3.29) (the denominator of the update
  is the previous step's conditional variance), and all denominators at once as 1/(K^-1)_ii from
  one Cholesky of the remaining candidates (GPML 5.4.2).

The thesis's MATLAB times (2.7 GHz Core i5) are printed beside ours with the ratio.

    python scripts/reproduce_table3_3.py                      # 100 runs (conventional: 10 runs)
    python scripts/reproduce_table3_3.py --runs 20 --conventional-runs 3
"""

from __future__ import annotations

import sys
import time

import numpy as np

from tactile_envs.gpis import SquaredExponentialKernel, mi_denominators
from tactile_scripts.cli import script_parser

#: Table 3.3 (seconds, mean of 100 runs): (select, out of) -> (conventional, sequential)
THESIS = {
    (10, 100): (0.32, 0.27),
    (20, 100): (0.63, 0.52),
    (10, 200): (2.05, 1.69),
    (20, 200): (3.17, 2.76),
}


def _points_and_gram(x: np.ndarray, kernel: SquaredExponentialKernel) -> tuple[np.ndarray, ...]:
    """The 1-D inputs as points on the x axis, and their kernel matrix."""
    p = np.column_stack([x, np.zeros((len(x), 2))])
    return p, kernel(p)


def select_conventional(
    x: np.ndarray, n_select: int, first: np.ndarray, kernel: SquaredExponentialKernel
) -> list[int]:
    """Greedy MI selection with a fresh solve for every variance (the thesis's baseline)."""
    nv = kernel.noise_var
    _, full = _points_and_gram(x, kernel)
    chosen = [int(i) for i in first]
    while len(chosen) < n_select:
        rest = [i for i in range(len(x)) if i not in chosen]
        k_ss = full[np.ix_(chosen, chosen)] + nv * np.eye(len(chosen))
        best, best_phi = -1, -np.inf
        for i in rest:
            k_is = full[i, chosen]
            num = full[i, i] + nv - k_is @ np.linalg.solve(k_ss, k_is)
            others = [j for j in rest if j != i]
            k_bb = full[np.ix_(others, others)] + nv * np.eye(len(others))
            k_ib = full[i, others]
            den = full[i, i] + nv - k_ib @ np.linalg.solve(k_bb, k_ib)
            phi = 0.5 * np.log(num / den)
            if phi > best_phi:
                best, best_phi = i, phi
        chosen.append(best)
    return chosen


def select_sequential(
    x: np.ndarray, n_select: int, first: np.ndarray, kernel: SquaredExponentialKernel
) -> list[int]:
    """Greedy MI selection with Eq. (3.29) updates and precision-diagonal denominators."""
    p, full = _points_and_gram(x, kernel)
    n = len(x)
    var = np.full(n, kernel.signal_var + kernel.noise_var)  # V(x | X_s), noisy measurement
    # conditional cross-covariances Sigma(q, x_s | previous samples), one row per sample
    rows: list[np.ndarray] = []
    dens: list[float] = []

    def condition_on(j: int) -> None:
        c = full[:, j].copy()
        for r, d in zip(rows, dens):
            c -= r * (r[j] / d)
        v = var[j]  # V(x_j | previous) incl. noise: the denominator "computed on the last step"
        rows.append(c)
        dens.append(v)
        var[:] -= c * c / v  # Eq. (3.29)

    taken = np.zeros(n, bool)
    chosen = [int(j) for j in first]
    for j in chosen:
        condition_on(j)
        taken[j] = True
    while len(chosen) < n_select:
        rest = np.flatnonzero(~taken)
        den = mi_denominators(p[rest], kernel)
        phi = 0.5 * np.log(var[rest] / den)
        j = int(rest[int(np.argmax(phi))])
        condition_on(j)
        taken[j] = True
        chosen.append(j)
    return chosen


def run(n_ref: int, n_select: int, runs: int, method: str, seed: int = 0) -> tuple[float, list]:
    kernel = SquaredExponentialKernel(sigma_0=1.0, sigma_l=1.0, noise_var=1.0)
    rng = np.random.default_rng(seed)
    times, picks = [], []
    fn = select_conventional if method == "conventional" else select_sequential
    for _ in range(runs):
        x = rng.uniform(-2, 2, size=n_ref)
        first = rng.choice(n_ref, size=2, replace=False)
        t0 = time.perf_counter()
        sel = fn(x, n_select, first, kernel)
        times.append(time.perf_counter() - t0)
        picks.append(sorted(sel))
    return float(np.mean(times)), picks


def main(argv: list[str] | None = None) -> int:
    ap = script_parser(__doc__)
    ap.add_argument("--runs", type=int, default=100, help="Monte Carlo runs (sequential)")
    ap.add_argument(
        "--conventional-runs",
        type=int,
        default=10,
        help="runs timed for the (slow) conventional method; its first runs use the "
        "same random draws as the sequential ones, so the picks are compared",
    )
    args = ap.parse_args(argv)
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # small matrices: one BLAS thread is fastest (and timings stable)
    print(
        "Table 3.3: mean computation time of greedy MI selection (s); thesis = MATLAB, 2.7 GHz i5"
    )
    print(
        f"{'select':>12s} | {'conv. ours':>10s} {'thesis':>7s} {'ratio':>7s} | "
        f"{'seq. ours':>10s} {'thesis':>7s} {'ratio':>7s} | {'seq/conv':>8s} | same picks"
    )
    for (ns, n), (t_conv_th, t_seq_th) in THESIS.items():
        t_seq, p_seq = run(n, ns, args.runs, "sequential")
        t_conv, p_conv = run(n, ns, args.conventional_runs, "conventional")
        same = all(a == b for a, b in zip(p_conv, p_seq))
        print(
            f"{ns:>3d} of {n:<5d} | {t_conv:>10.4f} {t_conv_th:>7.2f} {t_conv_th / t_conv:>6.2f}x |"
            f" {t_seq:>10.5f} {t_seq_th:>7.2f} {t_seq_th / t_seq:>6.1f}x |"
            f" {t_conv / t_seq:>7.0f}x | {'yes' if same else 'NO'}",
            flush=True,
        )
    print("ratio = thesis time / our time (higher is faster); seq/conv = our speed-up")
    return 0


if __name__ == "__main__":
    sys.exit(main())
