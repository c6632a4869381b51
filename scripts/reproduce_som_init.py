"""Reproduce thesis Figs. 4.5-4.7: initial neurons on data with outliers (Section 4.7.1).

Methods: Kaufman (KA, Table 2.2), the Euclidean-distance approach (EA, Eq. 4.14) and the proposed
Gaussian-kernel method (Eq. 4.6-4.8, Table 4.1). The measure is the number of outlier regions that
receive an initial neuron, averaged over ``--runs`` random draws of each dataset (the thesis shows
one draw). The thesis does not give the outlier positions or K; ours are in
``policies.som.synthetic`` and below. Writes ``som_init.png`` to ``--out``.

    python scripts/reproduce_som_init.py --out /tmp/som_init [--runs 20]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from policies.som import (
    batch_som_update,
    euclidean_init_indices,
    gaussian_kernel_init_indices,
    kaufman_init_indices,
    sigma_h_schedule,
)
from policies.som.synthetic import outlier_dataset_1, outlier_dataset_2, outlier_dataset_3
from tactile_envs.io import atomic_savefig
from tactile_scripts.cli import script_parser

# (figure, dataset, K, number of outlier regions, first outlier region label)
CASES = (
    ("4.5", outlier_dataset_1, 4, 2, 1),
    ("4.6", outlier_dataset_2, 5, 2, 3),
    ("4.7", outlier_dataset_3, 6, 4, 1),
)
# thesis: outlier regions captured (text of Section 4.7.1); None where the thesis does not say
THESIS = {
    ("4.5", "KA"): "0 of 2",
    ("4.5", "EA"): "1 of 2",
    ("4.5", "GK s_k=1"): "2 of 2",
    ("4.6", "GK s_k=1"): "2 of 2",
    ("4.7", "GK s_k=0.3"): "4 of 4",
    ("4.7", "GK s_k=0.5"): "2 of 4",
}


def methods_for(fig: str) -> list[tuple[str, object]]:
    if fig == "4.7":
        return [
            ("GK s_k=0.3", lambda X, k: gaussian_kernel_init_indices(X, k, 0.3)),
            ("GK s_k=0.5", lambda X, k: gaussian_kernel_init_indices(X, k, 0.5)),
            ("KA", kaufman_init_indices),
            ("EA", euclidean_init_indices),
        ]
    return [
        ("KA", kaufman_init_indices),
        ("EA", euclidean_init_indices),
        ("GK s_k=1", lambda X, k: gaussian_kernel_init_indices(X, k, 1.0)),
    ]


def captured(region: np.ndarray, idx: np.ndarray, first: int) -> int:
    return len({int(r) for r in region[idx] if r >= first})


def two_batch_iterations(X: np.ndarray, W: np.ndarray, sigma_h0: float = 0.05) -> np.ndarray:
    """Fig. 4.5b: the selected centroids after 2 batch-learning iterations (Eq. 4.1-4.4)."""
    for t in (1, 2):
        W, _ = batch_som_update(X, W, sigma_h_schedule(sigma_h0, t, 2))
    return W


def main(argv: list[str] | None = None) -> None:
    ap = script_parser(__doc__)
    ap.add_argument(
        "--out", type=Path, default=Path("som_init_out"), help="output folder (tables, PNGs)"
    )
    ap.add_argument("--runs", type=int, default=20, help="random draws of each dataset")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random draws")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error(f"--runs must be >= 1, got {args.runs}")
    args.out.mkdir(parents=True, exist_ok=True)

    rows = []
    for fig, make, k, n_regions, first in CASES:
        for name, method in methods_for(fig):
            counts = []
            for run in range(args.runs):
                X, region = make(np.random.default_rng(args.seed + run))
                counts.append(captured(region, np.asarray(method(X, k)), first))
            counts = np.asarray(counts)
            rows.append(
                (
                    f"Fig. {fig}",
                    k,
                    name,
                    THESIS.get((fig, name), "-"),
                    f"{counts[0]} of {n_regions}",
                    f"{counts.mean():.2f} of {n_regions}",
                    f"{np.mean(counts == n_regions):.0%}",
                )
            )
    head = ("figure", "K", "method", "thesis", "ours seed 0", f"ours mean/{args.runs}", "all")
    widths = [max(len(str(r[i])) for r in [*rows, head]) for i in range(len(head))]
    print("Outlier regions holding an initial neuron (thesis Section 4.7.1 vs ours)")
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths)))
    plot(args.out / "som_init.png", args.seed)
    print(f"wrote {args.out / 'som_init.png'}")


def plot(path: Path, seed: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(18, 4.6))
    X1, _ = outlier_dataset_1(np.random.default_rng(seed))
    sel = {
        "KA": kaufman_init_indices(X1, 4),
        "EA": euclidean_init_indices(X1, 4),
        "GK": gaussian_kernel_init_indices(X1, 4, 1.0),
    }
    style = {"KA": ("*", "tab:red", 220), "EA": ("P", "tab:green", 160), "GK": ("o", "none", 160)}

    def draw(ax, X, picks, title):
        ax.scatter(X[:, 0], X[:, 1], marker="x", c="0.55", s=18, label="data")
        for name, W in picks.items():
            m, c, s = style[name.split()[0]]
            kw = {"edgecolors": "tab:blue", "linewidths": 2} if c == "none" else {}
            ax.scatter(W[:, 0], W[:, 1], marker=m, c=c, s=s, label=name, **kw)
        ax.set_title(title)
        ax.set_xlim(-0.05, 1.05)
        ax.set_ylim(-0.05, 1.05)
        ax.set_aspect("equal")
        ax.legend(loc="lower right", fontsize=8)

    draw(axes[0], X1, {k: X1[v] for k, v in sel.items()}, "Fig. 4.5a: initial neurons (K=4)")
    draw(
        axes[1],
        X1,
        {k: two_batch_iterations(X1, X1[v]) for k, v in sel.items()},
        "Fig. 4.5b: after 2 batch iterations",
    )
    X2, _ = outlier_dataset_2(np.random.default_rng(seed))
    X3, _ = outlier_dataset_3(np.random.default_rng(seed))
    panels = (
        (
            X2,
            {
                "KA": kaufman_init_indices(X2, 5),
                "EA": euclidean_init_indices(X2, 5),
                "GK": gaussian_kernel_init_indices(X2, 5, 1.0),
            },
            "Fig. 4.6: dataset 2 (K=5)",
        ),
        (
            X3,
            {
                "KA": kaufman_init_indices(X3, 6),
                "GK s_k=0.3": gaussian_kernel_init_indices(X3, 6, 0.3),
            },
            "Fig. 4.7: dataset 3 (K=6)",
        ),
    )
    for ax, (X, picks, title) in zip(axes[2:], panels, strict=True):
        draw(ax, X, {k: X[v] for k, v in picks.items()}, title)
    g5 = X3[gaussian_kernel_init_indices(X3, 6, 0.5)]
    axes[3].scatter(
        g5[:, 0],
        g5[:, 1],
        marker="s",
        facecolors="none",
        edgecolors="tab:orange",
        s=260,
        linewidths=1.5,
        label="GK s_k=0.5",
    )
    axes[3].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
