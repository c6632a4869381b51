"""Reproduce thesis Section 4.7.2: proposed auto-growing (Table 4.2) vs density-based growing.

Datasets (``policies.som.synthetic``): seven concentric circles of 100 points (thresholds
iota_low/iota_high = 0.2/0.3) and a 600-point flower (0.1/0.2); 3 batch iterations per growing
iteration, one starting neuron from the Gaussian-kernel method. The thesis gives no sizes; the
circle spacing (0.45) and flower radius (1.5) were calibrated once so that the proposed growing
ends near the thesis's final neuron counts; every other number is a prediction.

1. One run per dataset: the proposed growing until it converges, then the density-based method for
   the same number of iterations (thesis: 126 centroids in 128 iterations vs 78; 51 in 57 vs 47).
2. Tables 4.3/4.4: ``--runs`` Monte Carlo draws (100 in the thesis), both methods 50 iterations:
   the mean over runs of the mean distortion ``J_j`` (Eq. 4.12) and of the maximum distance.

Writes ``som_growing.png`` (Figs. 4.8/4.11 and the box plots of 4.10/4.12) to ``--out``.

    python scripts/reproduce_som_growing.py --out /tmp/som_growing [--runs 100] [--iters 50]
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from policies.som import AutoGrowingSOM, DensityGrowingSOM
from policies.som.synthetic import concentric_circles, flower
from tactile_envs.io import atomic_savefig
from tactile_scripts.cli import script_parser

DATASETS = {
    "circles": {
        "make": concentric_circles,
        "iota": (0.2, 0.3),
        "thesis_single": (126, 128, 78),
        "thesis_table": "4.3",
        "thesis_mc": {"density": (0.4627, 0.8513), "proposed": (0.2851, 0.3919)},
    },
    "flower": {
        "make": flower,
        "iota": (0.1, 0.2),
        "thesis_single": (51, 57, 47),
        "thesis_table": "4.4",
        "thesis_mc": {"density": (0.1982, 0.4065), "proposed": (0.1218, 0.1866)},
    },
}


def _table(head: tuple[str, ...], rows: list[tuple]) -> str:
    widths = [max(len(str(r[i])) for r in [*rows, head]) for i in range(len(head))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths))]
    lines += ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = script_parser(__doc__)
    ap.add_argument(
        "--out", type=Path, default=Path("som_growing_out"), help="output folder (tables, PNGs)"
    )
    ap.add_argument("--runs", type=int, default=100, help="Monte Carlo runs (thesis: 100)")
    ap.add_argument("--iters", type=int, default=50, help="growing iterations per MC run")
    ap.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo runs")
    ap.add_argument(
        "--density-sigma-h0",
        type=float,
        default=None,
        help="sigma_h(0) of the density-based method (unset: the proposed method's, iota_high/4)",
    )
    args = ap.parse_args(argv)
    if args.runs < 1 or args.iters < 1:
        ap.error("--runs and --iters must be >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    single_rows, mc_rows, fits, mc_data = [], [], {}, {}
    for name, cfg in DATASETS.items():
        lo, hi = cfg["iota"]
        X = cfg["make"](np.random.default_rng(args.seed))
        prop = AutoGrowingSOM(lo, hi, max_iter=1000).fit(X)
        # the same neighbourhood width for both methods (the proposed default, iota_high / 4)
        d_sigma = prop.sigma_h0_ if args.density_sigma_h0 is None else args.density_sigma_h0
        dens = DensityGrowingSOM(prop.n_iter_, sigma_h0=d_sigma).fit(X)
        fits[name] = (X, prop, dens)
        tn, ti, td = cfg["thesis_single"]
        single_rows.append(
            (
                name,
                f"{lo}/{hi}",
                f"{tn} in {ti}",
                f"{prop.n_neurons_} in {prop.n_iter_}",
                f"{prop.max_distance_:.3f}",
                td,
                dens.n_neurons_,
                f"{dens.max_distance_:.3f}",
            )
        )
        res = {"proposed": [], "density": []}
        for run in range(args.runs):
            Xr = cfg["make"](np.random.default_rng(args.seed + 1000 + run))
            for key, est in (
                ("proposed", AutoGrowingSOM(lo, hi, max_iter=args.iters)),
                ("density", DensityGrowingSOM(args.iters, sigma_h0=d_sigma)),
            ):
                est.fit(Xr)
                res[key].append((np.mean(est.distortions_), est.max_distance_, est.n_neurons_))
        mc_data[name] = {k: np.asarray(v) for k, v in res.items()}
        for key in ("density", "proposed"):
            arr = mc_data[name][key]
            tj, tm = cfg["thesis_mc"][key]
            mc_rows.append(
                (
                    f"Table {cfg['thesis_table']} ({name})",
                    key,
                    f"{tj:.4f}",
                    f"{arr[:, 0].mean():.4f} +- {arr[:, 0].std():.4f}",
                    f"{tm:.4f}",
                    f"{arr[:, 1].mean():.4f} +- {arr[:, 1].std():.4f}",
                    f"{arr[:, 2].mean():.1f}",
                )
            )

    print("Single run: proposed growing until convergence; density-based for as many iterations")
    print(
        _table(
            (
                "dataset",
                "iota",
                "thesis prop.",
                "ours prop.",
                "ours max d",
                "thesis dens.",
                "ours dens.",
                "ours dens. max d",
            ),
            single_rows,
        )
    )
    print()
    print(
        f"Monte Carlo: {args.runs} runs x {args.iters} iterations (mean +- std over runs); "
        f"density sigma_h0 = {args.density_sigma_h0 or 'iota_high/4 (as proposed)'}"
    )
    print(
        _table(
            (
                "table",
                "method",
                "thesis mean J",
                "ours mean J",
                "thesis max d",
                "ours max d",
                "ours neurons",
            ),
            mc_rows,
        )
    )
    plot(args.out / "som_growing.png", fits, mc_data)
    print(f"\nwrote {args.out / 'som_growing.png'}  ({time.perf_counter() - t0:.1f} s)")


def plot(path: Path, fits: dict, mc: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(18, 9))
    for row, name in enumerate(fits):
        X, prop, dens = fits[name]
        for col, (est, label) in enumerate(((prop, "proposed"), (dens, "density-based"))):
            ax = axes[row, col]
            ax.scatter(X[:, 0], X[:, 1], marker="x", c="0.6", s=8)
            ax.scatter(est.weights_[:, 0], est.weights_[:, 1], c="tab:red", s=22)
            ax.set_title(f"{name}: {label}, {est.n_neurons_} neurons, {est.n_iter_} it.")
            ax.set_aspect("equal")
        for col, (k, label) in enumerate(((0, "mean distortion J"), (1, "max distance"))):
            ax = axes[row, 2 + col]
            ax.boxplot([mc[name]["density"][:, k], mc[name]["proposed"][:, k]])
            ax.set_xticks([1, 2], ["density-based", "proposed"])
            ax.set_title(f"{name}: {label} (MC)")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=80)
    plt.close(fig)


if __name__ == "__main__":
    main()
