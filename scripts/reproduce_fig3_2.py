"""Reproduce thesis Fig. 3.2: variance vs mutual information on the circle x^2 + y^2 = 1.

Five random points of the region -1.1 <= x, y <= 1.1 are observed (values of the implicit function
f = x^2 + y^2 - 1), then five more are selected one at a time from the whole region (not from the
estimated surface: this example needs the former) by

* the highest posterior variance (Eq. 3.8), and
* the highest mutual-information gain (Eq. 3.14, the denominator conditioned on every other
  candidate of the region grid),

with hyperparameters [sigma_0, sigma_l, sigma_eps] = [1, 1, 1]. The thesis's finding: variance
picks points on the region's boundary, MI spreads them over the region, and the MI estimate of the
circle (zero level set of the posterior mean) is the better one.

Reading taken (the figure is not reproducible under the literal one): with sigma_eps^2 = 1 on the
diagonal of both variances in Eq. (3.14), phi is a monotone function of the posterior variance
alone and MI picks exactly what variance picks. The figure's behaviour appears when the
denominator V(x | X_bar) is the *latent* conditional variance (``--mi-noise 1e-6``, a jitter;
Krause et al.'s noise-free sensor model) and the candidates form a coarse grid (``--candidates
11`` per axis, spacing 0.22): then MI spreads its picks over the region. Both are options.

    python scripts/reproduce_fig3_2.py --runs 20 --out outputs/fig3_2
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from policies import MaxVariance, MutualInformation
from tactile_envs.gpis import (
    GPISPosterior,
    SquaredExponentialKernel,
    hausdorff,
    mi_denominators,
)
from tactile_scripts.cli import script_parser

HALF = 1.1


def _implicit(p: np.ndarray) -> np.ndarray:
    return p[:, 0] ** 2 + p[:, 1] ** 2 - 1.0


def _embed(p2: np.ndarray) -> np.ndarray:
    """2-D points as 3-D points with z = 0 (the isotropic SE kernel only sees distances)."""
    return np.column_stack([p2, np.zeros(len(p2))])


def circle_selection(
    criterion: str,
    seed: int,
    *,
    n_init: int = 5,
    n_select: int = 5,
    resolution: int = 11,
    hyper: tuple[float, float, float] = (1.0, 1.0, 1.0),
    mi_noise: float = 1e-6,
    eval_resolution: int = 111,
) -> dict[str, np.ndarray | float]:
    """Run the Fig. 3.2 experiment for one criterion (``"variance"`` or ``"mi"``) and seed.

    Candidates (initial and selected) come from a ``resolution``^2 grid of the region; the
    estimated circle is the zero contour of the posterior mean on a finer ``eval_resolution``^2
    grid. Returns the initial points, the selected points, the candidate grid spacing and the
    Hausdorff distance between the estimated and the true unit circle.
    """
    if criterion not in ("variance", "mi"):
        raise ValueError(f"criterion must be 'variance' or 'mi', got {criterion!r}")
    rng = np.random.default_rng(seed)
    axis = np.linspace(-HALF, HALF, resolution)
    gx, gy = np.meshgrid(axis, axis, indexing="ij")
    grid2 = np.column_stack([gx.ravel(), gy.ravel()])
    grid = _embed(grid2)
    s0, sl, se = hyper
    kernel = SquaredExponentialKernel(sigma_0=s0, sigma_l=sl, noise_var=se**2)
    post = GPISPosterior(kernel, None, anchors=None)
    init = rng.choice(len(grid2), size=n_init, replace=False)
    for i in init:
        post.add_observation(grid[i], float(_implicit(grid2[i : i + 1])[0]))
    taken = np.zeros(len(grid2), bool)
    taken[init] = True
    den = mi_denominators(grid, kernel, noise_var=mi_noise)
    # The project's policies make the picks, over the whole region (X \ X_sn, not X_o_hat).
    policy = MaxVariance() if criterion == "variance" else MutualInformation()
    picks = []
    for _ in range(n_select):
        _, var = post.predict(grid)
        phi = 0.5 * np.log((var + mi_noise) / den)  # Eq. 3.14
        j = policy.choose(
            variance=var, mi_gain=phi, surface_variation=np.zeros(len(var)), valid=~taken, nu=0.0
        )
        taken[j] = True
        picks.append(j)
        post.add_observation(grid[j], float(_implicit(grid2[j : j + 1])[0]))
    fine = np.linspace(-HALF, HALF, eval_resolution)
    fx, fy = np.meshgrid(fine, fine, indexing="ij")
    mean, _ = post.predict(_embed(np.column_stack([fx.ravel(), fy.ravel()])))
    mean = mean.reshape(eval_resolution, eval_resolution)
    contour = _zero_contour(fine, mean)
    theta = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    circle = np.column_stack([np.cos(theta), np.sin(theta)])
    err = hausdorff(_embed(circle), _embed(contour)) if len(contour) else float("inf")
    return {
        "initial": grid2[init],
        "selected": grid2[np.array(picks)],
        "spacing": float(axis[1] - axis[0]),
        "hausdorff": float(err),
        "mean": mean,
        "axis": fine,
    }


def _zero_contour(axis: np.ndarray, field: np.ndarray) -> np.ndarray:
    from skimage.measure import find_contours

    step = axis[1] - axis[0]
    pieces = find_contours(field, 0.0)
    if not pieces:
        return np.zeros((0, 2))
    return np.concatenate(pieces) * step + axis[0]


def on_boundary(points: np.ndarray, spacing: float) -> np.ndarray:
    """True where a point lies on the outermost ring of the region grid."""
    return np.max(np.abs(points), axis=1) >= HALF - 0.5 * spacing


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument("--runs", type=int, default=20, help="random initial sets (seeds 0..runs-1)")
    p.add_argument("--candidates", type=int, default=11, help="candidate grid points per axis")
    p.add_argument("--mi-noise", type=float, default=1e-6, help="noise in the MI variances")
    p.add_argument("--out", default="outputs/fig3_2", help="output folder (JSON, PNGs)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    args = p.parse_args(argv)
    stats = {}
    for crit in ("variance", "mi"):
        res = [
            circle_selection(crit, s, resolution=args.candidates, mi_noise=args.mi_noise)
            for s in range(args.runs)
        ]
        frac = np.mean([on_boundary(r["selected"], r["spacing"]).mean() for r in res])
        err = np.array([r["hausdorff"] for r in res])
        stats[crit] = (frac, err, res[0])
    print("Fig. 3.2: circle x^2 + y^2 = 1, hyperparameters [1, 1, 1], 5 random + 5 selected points")
    print(
        f"{'criterion':>10s} | {'picks on region boundary':>25s} | {'Hausdorff (mean +- std)':>24s}"
        f" | thesis"
    )
    for crit, label, thesis in (
        ("variance", "variance", "all 5 on the boundary, poor contour"),
        ("mi", "MI", "spread over the region, good contour"),
    ):
        frac, err, _ = stats[crit]
        fin = err[np.isfinite(err)]
        print(
            f"{label:>10s} | {100 * frac:>24.0f}% | {fin.mean():>11.3f} +- {fin.std():<9.3f}"
            f" | {thesis}  ({len(fin)}/{len(err)} runs with a contour)"
        )
    if not args.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from tactile_envs.viz import atomic_savefig

        fig, ax = plt.subplots(figsize=(5.2, 5.2))
        theta = np.linspace(0, 2 * np.pi, 200)
        ax.plot(np.cos(theta), np.sin(theta), "r-", lw=2, label="true circle")
        for crit, color, marker in (("variance", "tab:blue", "o"), ("mi", "k", "x")):
            r = stats[crit][2]
            ax.contour(r["axis"], r["axis"], r["mean"].T, levels=[0.0], colors=color)
            s = r["selected"]
            ax.scatter(s[:, 0], s[:, 1], color=color, marker=marker, s=60, label=f"{crit} picks")
        i = stats["mi"][2]["initial"]
        ax.scatter(i[:, 0], i[:, 1], c="g", marker="*", s=90, label="initial")
        ax.set_xlim(-HALF, HALF)
        ax.set_ylim(-HALF, HALF)
        ax.set_aspect("equal")
        ax.legend(loc="lower left", fontsize=8)
        ax.set_title("Fig. 3.2: variance (blue) vs MI (black), seed 0")
        out = Path(args.out)
        print(f"wrote {atomic_savefig(fig, out / 'fig3_2.png', dpi=120)}")
        plt.close(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main())
