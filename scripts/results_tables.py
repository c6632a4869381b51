"""Markdown tables of exploration results from one or more ``scripts/evaluate.py`` runs.

Reads the ``runs.csv`` of each evaluation folder (one row per run and touch) and prints, per
metric, mean +- std over seeds at the chosen touch counts (after the initial touches), one row per
object x policy, and a table of how many touches each policy needs to reach a reference policy's
error at its last touch count (the question a learned agent must answer: does it reach the
multi-fidelity sampler's 50-touch error in fewer touches?). Several folders can be combined, e.g.
a 50-touch run of most policies and a 20-touch run of the slow oracle with the same seeds: the
same seeds give the same placements, so their rows line up. A (policy, object, seed) found in two
folders is an error (the tables would otherwise silently mix runs).

    python scripts/results_tables.py outputs/eval_learned/budget50 outputs/eval_learned/oracle20 \\
        --steps 0 10 20 50 --reference multi_fidelity --out docs/results_learned_tables.md

The touch counts are policy touches: step 0 is the state after the initial touches (the first
row of each run in ``runs.csv``). Distances are the env's normalised ones (divided by the object's
bounding-box diagonal).

Across many objects (e.g. the object suite's test split, ``evaluate.py --objects suite:test``),
``--iqm`` reports what the field reports for a distribution of tasks (Agarwal et al. 2021,
``rliable``): per policy and touch count the interquartile mean over all (object, seed) episodes
with a stratified-bootstrap 95% confidence interval (runs resampled within each object), the worst
object beside it, and the touches needed to reach the reference's error at its last touch count,
per episode against the same placement. A step whose estimate has no surface at all (every touch
missed and the zero level set vanished) counts as an error of one bounding-box diagonal.
``--curves PNG`` draws the IQM curves with their CI bands. Needs the ``eval`` extra
(``pip install "tactile-envs[eval]"``).

    python scripts/results_tables.py outputs/eval_suite --iqm --reference multi_fidelity \
        --curves docs/suite_test_curves.png
"""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tactile_scripts.cli import script_parser

__all__ = [
    "calibration_table",
    "iqm_curves",
    "iqm_table",
    "load_runs",
    "main",
    "metric_table",
    "prior_label",
    "reach_table",
]

METRIC_TITLES = {
    "chamfer_norm": "Normalised Chamfer distance (lower is better)",
    "hausdorff_norm": "Normalised Hausdorff distance (Eq. 3.35; lower is better)",
    "featured_hausdorff_norm": "Normalised featured-area Hausdorff distance (lower is better)",
    "fscore": "F-score (higher is better)",
    "iou": "Volumetric IoU (higher is better)",
}

#: The normalised distance given to a step whose estimate has no surface (one bounding-box
#: diagonal) in the interquartile-mean tables.
NO_SURFACE_ERROR = 1.0

#: runs[(policy, object)][seed] = {metric: curve (steps,)}
Runs = dict[tuple[str, str], dict[int, dict[str, np.ndarray]]]


def _object_label(obj: str) -> str:
    """A mesh path's stem (``../meshes/bunny.obj`` -> ``bunny``); a built-in name as it is."""
    p = Path(obj)
    return p.stem if p.suffix else obj


def prior_label(prior: Any) -> str:
    """Short name of an ``evaluate.py --prior-mean`` setting (``learned:PATH`` -> its stem)."""
    text = str(prior)
    if text.startswith("learned:"):
        return "learned:" + Path(text[len("learned:") :]).stem
    return text


def _folder_prior(csv_path: Path) -> str:
    """The ``prior_mean`` of the run whose ``runs.csv`` this is (``"sphere"`` if not recorded)."""
    import json

    results = csv_path.parent / "results.jsonl"
    try:
        with open(results) as f:
            header = json.loads(f.readline())
        return str(header.get("config", {}).get("prior_mean", "sphere"))
    except (OSError, ValueError, AttributeError):
        return "sphere"


def load_runs(folders: Sequence[str | Path], noise: float = 0.0) -> Runs:
    """Curves per (policy, object) and seed from the ``runs.csv`` of each folder.

    A run with another GPIS prior than the sphere (``evaluate.py --prior-mean``) names its
    policies ``"POLICY [PRIOR]"``, so runs of one policy with several priors form several rows.

    Raises ``FileNotFoundError`` for a folder without ``runs.csv`` and ``ValueError`` naming the
    file and the problem for a malformed one or a run present in two folders.
    """
    runs: Runs = {}
    origin: dict[tuple[str, str, int], Path] = {}
    for folder in folders:
        path = Path(folder)
        path = path if path.suffix == ".csv" else path / "runs.csv"
        if not path.is_file():
            raise FileNotFoundError(f"no evaluate.py output at {str(path)!r}")
        rows: dict[tuple[str, str, int], list[dict[str, str]]] = {}
        prior = _folder_prior(path)
        suffix = "" if prior == "sphere" else f" [{prior_label(prior)}]"
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            need = {"policy", "object", "seed", "noise", "step"}
            missing = need - set(reader.fieldnames or ())
            if missing:
                raise ValueError(f"{path}: not an evaluate.py runs.csv (lacks {sorted(missing)})")
            for row in reader:
                try:
                    if not math.isclose(float(row["noise"]), noise, abs_tol=1e-12):
                        continue
                    key = (row["policy"] + suffix, _object_label(row["object"]), int(row["seed"]))
                except ValueError:
                    raise ValueError(f"{path}: bad seed or noise in row {row}") from None
                rows.setdefault(key, []).append(row)
        for key, rs in rows.items():
            if key in origin:
                raise ValueError(
                    f"run {key} is in both {str(origin[key])!r} and {str(path)!r}; give each "
                    "(policy, object, seed) once"
                )
            origin[key] = path
            rs.sort(key=lambda r: int(r["step"]))
            curves = {}
            for metric in (*METRIC_TITLES, "calibration"):
                if metric in rs[0]:
                    curves[metric] = np.array(
                        [float(r[metric]) if r[metric] != "" else np.nan for r in rs]
                    )
            runs.setdefault(key[:2], {})[key[2]] = curves
    if not runs:
        raise ValueError(f"no runs with noise {noise} in {[str(f) for f in folders]}")
    return runs


def _stack(per_seed: dict[int, dict[str, np.ndarray]], metric: str) -> tuple[list[int], list]:
    seeds = sorted(per_seed)
    return seeds, [per_seed[s][metric] for s in seeds]


def _cell(curves: list[np.ndarray], step: int) -> tuple[float, float] | None:
    if any(len(c) <= step for c in curves):
        return None
    vals = np.array([c[step] for c in curves])
    return float(vals.mean()), float(vals.std())


def _ordered(runs: Runs, policies: Sequence[str] | None) -> list[tuple[str, str]]:
    objects = list(dict.fromkeys(o for _, o in runs))
    pols = list(policies) if policies else list(dict.fromkeys(p for p, _ in runs))
    return [(p, o) for o in objects for p in pols if (p, o) in runs]


def metric_table(
    runs: Runs,
    metric: str,
    steps: Sequence[int],
    policies: Sequence[str] | None = None,
    labels: dict[str, str] | None = None,
) -> str:
    """Markdown table: object | policy | mean +- std at each step ("—" past a run's budget).

    The best mean per object and step is in bold.
    """
    labels = labels or {}
    keys = _ordered(runs, policies)
    cells = {k: [_cell(_stack(runs[k], metric)[1], s) for s in steps] for k in keys}
    lower_better = metric not in ("fscore", "iou")
    best: dict[tuple[str, int], float] = {}
    for (_, obj), row in cells.items():
        for j, c in enumerate(row):
            if c is not None:
                cur = best.get((obj, j))
                better = cur is None or (c[0] < cur if lower_better else c[0] > cur)
                best[(obj, j)] = c[0] if better else cur
    lines = [
        "| object | policy | " + " | ".join(str(s) for s in steps) + " |",
        "|---|---|" + "---|" * len(steps),
    ]
    for (pol, obj), row in cells.items():
        out = []
        for j, c in enumerate(row):
            if c is None:
                out.append("—")
                continue
            txt = f"{c[0]:.4f} ± {c[1]:.4f}"
            if j > 0 and math.isclose(c[0], best[(obj, j)]) and len(keys) > 1:
                txt = f"**{txt}**"
            out.append(txt)
        lines.append(f"| {obj} | {labels.get(pol, pol)} | " + " | ".join(out) + " |")
    return "\n".join(lines)


def first_reach(curve: np.ndarray, target: float) -> int | None:
    """The first step at which ``curve <= target`` (None if never)."""
    hit = np.flatnonzero(np.asarray(curve) <= target)
    return int(hit[0]) if hit.size else None


def reach_table(
    runs: Runs,
    reference: str,
    policies: Sequence[str] | None = None,
    metric: str = "chamfer_norm",
    labels: dict[str, str] | None = None,
) -> str:
    """Touches each policy needs to reach ``reference``'s error at the reference's last step.

    Two ways: on the mean curve over seeds against the reference's mean, and per seed against
    that seed's own reference value (same placement): the list of touch counts for fewer than 5
    seeds, else how many seeds got there and their median. "—" means never within the budget.
    """
    labels = labels or {}
    objects = list(dict.fromkeys(o for _, o in runs))
    pols = [
        p
        for p in (policies or dict.fromkeys(p for p, _ in runs))
        if any((p, o) in runs for o in objects)
    ]
    fmt = lambda v: "—" if v is None else str(v)  # noqa: E731
    head = f"| object | {reference} at last step |"
    sep = "|---|---|"
    for p in pols:
        head += f" {labels.get(p, p)}: mean curve | per seed |"
        sep += "---|---|"
    lines = [head, sep]
    for obj in objects:
        if (reference, obj) not in runs:
            raise ValueError(f"reference policy {reference!r} has no runs on {obj!r}")
        ref = runs[(reference, obj)]
        ref_seeds, ref_curves = _stack(ref, metric)
        last = min(len(c) for c in ref_curves) - 1
        ref_mean = float(np.mean([c[last] for c in ref_curves]))
        row = f"| {obj} | {ref_mean:.4f} (step {last}) |"
        for p in pols:
            if (p, obj) not in runs:
                row += " | |"
                continue
            seeds, curves = _stack(runs[(p, obj)], metric)
            n = min(len(c) for c in curves)
            mean_curve = np.mean([c[:n] for c in curves], axis=0)
            per_seed = [
                first_reach(runs[(p, obj)][s][metric], ref[s][metric][last])
                for s in seeds
                if s in ref
            ]
            row += f" {fmt(first_reach(mean_curve, ref_mean))} | {_per_seed_text(per_seed)} |"
        lines.append(row)
    return "\n".join(lines)


def score_array(runs: Runs, policy: str, metric: str) -> tuple[np.ndarray, list[str]]:
    """``(seeds, objects, steps)`` curves of ``policy`` (rliable's runs x tasks layout) and the
    object names; the seeds must be the same on every object, the steps are cut to the shortest.
    """
    objects = [o for p, o in runs if p == policy]
    if not objects:
        raise ValueError(f"policy {policy!r} has no runs")
    seed_sets = {o: sorted(runs[(policy, o)]) for o in objects}
    seeds = seed_sets[objects[0]]
    bad = [o for o in objects if seed_sets[o] != seeds]
    if bad:
        raise ValueError(
            f"{policy!r}: objects {bad} have seeds {seed_sets[bad[0]]}, not {seeds} as "
            f"{objects[0]!r}: the interquartile mean needs the same seeds on every object"
        )
    n = min(len(runs[(policy, o)][s][metric]) for o in objects for s in seeds)
    arr = np.array([[runs[(policy, o)][s][metric][:n] for o in objects] for s in seeds])
    # A step whose estimate has no surface (every touch missed, the zero level set vanished) has
    # no distance: it counts as the worst, one bounding-box diagonal (F-score and IoU: 0).
    arr[np.isnan(arr)] = 0.0 if metric in ("fscore", "iou") else NO_SURFACE_ERROR
    return arr, objects


def _rliable() -> Any:
    try:
        from rliable import library, metrics
    except ImportError:
        raise ImportError(
            "the interquartile-mean tables need rliable: pip install 'tactile-envs[eval]'"
        ) from None
    return library, metrics


def iqm_intervals(
    scores: dict[str, np.ndarray], reps: int = 2000, seed: int = 0
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """IQM per step (last axis) of ``(runs, tasks, steps)`` score arrays and their stratified-
    bootstrap 95% CIs (rliable): ``(point[policy] (steps,), ci[policy] (2, steps))``."""
    library, metrics = _rliable()

    def iqm(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x[..., k]) for k in range(x.shape[-1])])

    # rliable's stratified bootstrap draws its indices from NumPy's global generator: seed it
    # for reproducible CIs and give the caller's global state back afterwards
    state = np.random.get_state()  # noqa: NPY002
    np.random.seed(seed)  # noqa: NPY002
    try:
        return library.get_interval_estimates(scores, iqm, reps=reps)
    finally:
        np.random.set_state(state)  # noqa: NPY002


def reach_steps(runs: Runs, policy: str, reference: str, metric: str) -> np.ndarray:
    """Touches each (seed, object) episode of ``policy`` needs to reach the same placement's
    ``reference`` error at the reference's last step; ``inf`` where it never gets there."""
    arr, objects = score_array(runs, policy, metric)
    ref, ref_objects = score_array(runs, reference, metric)
    if ref_objects != objects or ref.shape[0] != arr.shape[0]:
        raise ValueError(f"{policy!r} and {reference!r} were not run on the same objects/seeds")
    target = ref[:, :, -1]
    out = np.full(target.shape, np.inf)
    for i, j in np.ndindex(target.shape):
        hit = first_reach(arr[i, j], target[i, j])
        if hit is not None:
            out[i, j] = hit
    return out


def iqm_table(
    runs: Runs,
    metric: str,
    steps: Sequence[int],
    policies: Sequence[str] | None = None,
    reference: str | None = None,
    reps: int = 2000,
    labels: dict[str, str] | None = None,
) -> str:
    """Markdown: per policy the IQM [95% CI] over (object, seed) at each step, the worst object
    (highest mean over seeds at the last step) and, with ``reference``, the share of episodes
    that reach the reference's last-step error and the median touches they need."""
    labels = labels or {}
    pols = list(policies) if policies else list(dict.fromkeys(p for p, _ in runs))
    scores, objects = {}, {}
    for pol in pols:
        scores[pol], objects[pol] = score_array(runs, pol, metric)
    n = min(a.shape[-1] for a in scores.values())
    steps = [s for s in steps if s < n]
    point, ci = iqm_intervals({p: a[..., steps] for p, a in scores.items()}, reps=reps)
    head = "| policy | " + " | ".join(f"{s} touches" for s in steps) + " | worst object |"
    sep = "|---|" + "---|" * (len(steps) + 1)
    if reference:
        head += f" reach {reference}@{n - 1} | median touches |"
        sep += "---|---|"
    lines = [head, sep]
    for pol in pols:
        cells = [
            f"{point[pol][k]:.4f} [{ci[pol][0, k]:.4f}, {ci[pol][1, k]:.4f}]"
            for k in range(len(steps))
        ]
        per_object = scores[pol][:, :, n - 1].mean(axis=0)
        worst = int(np.argmax(per_object))
        row = f"| {labels.get(pol, pol)} | " + " | ".join(cells)
        row += f" | {_object_label(objects[pol][worst])}: {per_object[worst]:.4f} |"
        if reference and pol == reference:
            row += " | |"
        elif reference:
            hits = reach_steps(runs, pol, reference, metric).ravel()
            got = hits[np.isfinite(hits)]
            med = f"{float(np.median(got)):g}" if got.size else "—"
            row += f" {got.size}/{hits.size} | {med} |"
        lines.append(row)
    return "\n".join(lines)


def calibration_table(
    runs: Runs,
    steps: Sequence[int],
    policies: Sequence[str] | None = None,
    labels: dict[str, str] | None = None,
) -> str:
    """Markdown: per policy and touch count, the mean over episodes of the share of true-surface
    points whose posterior mean is within two posterior standard deviations of zero, and the
    lowest episode's share (``evaluate.py`` records it at 10, 20 and 50 touches)."""
    labels = labels or {}
    pols = list(policies) if policies else list(dict.fromkeys(p for p, _ in runs))
    lines = [
        "| policy | " + " | ".join(f"{s} touches" for s in steps) + " |",
        "|---|" + "---|" * len(steps),
    ]
    for pol in pols:
        cells = []
        for step in steps:
            vals = [
                c["calibration"][step]
                for (q, _), seeds in runs.items()
                if q == pol
                for c in seeds.values()
                if "calibration" in c
                and len(c["calibration"]) > step
                and np.isfinite(c["calibration"][step])
            ]
            cells.append(f"{np.mean(vals):.3f} (min {np.min(vals):.3f})" if vals else "—")
        lines.append(f"| {labels.get(pol, pol)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def iqm_curves(
    runs: Runs,
    path: Path,
    policies: Sequence[str] | None = None,
    metrics: Sequence[str] = ("chamfer_norm", "hausdorff_norm"),
    reps: int = 500,
    labels: dict[str, str] | None = None,
) -> None:
    """PNG: IQM vs touches with stratified-bootstrap 95% CI bands, one panel per metric."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tactile_envs.io import atomic_savefig

    labels = labels or {}
    pols = list(policies) if policies else list(dict.fromkeys(p for p, _ in runs))
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.2 * len(metrics), 3.8), squeeze=False)
    for ax, metric in zip(axes[0], metrics):
        scores = {p: score_array(runs, p, metric)[0] for p in pols}
        point, ci = iqm_intervals(scores, reps=reps)
        n_obj = next(iter(scores.values())).shape[1]
        for pol in pols:
            x = np.arange(len(point[pol]))
            ax.plot(x, point[pol], label=labels.get(pol, pol))
            ax.fill_between(x, ci[pol][0], ci[pol][1], alpha=0.2)
        ax.set_xlabel("touches (after the initial ones)")
        ax.set_ylabel(f"IQM {metric} ({n_obj} objects)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0][-1].legend(fontsize=8)
    fig.suptitle("Interquartile mean over objects and seeds, 95% stratified-bootstrap CIs")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_savefig(fig, path, dpi=90)
    plt.close(fig)


def _per_seed_text(hits: list[int | None]) -> str:
    """``"k/N, median m"`` (runs that got there, median touches among them) or the list if N < 5."""
    if len(hits) < 5:
        return ", ".join("—" if h is None else str(h) for h in hits)
    got = [h for h in hits if h is not None]
    if not got:
        return f"0/{len(hits)}"
    return f"{len(got)}/{len(hits)}, median {float(np.median(got)):g}"


def _labels(pairs: Sequence[str]) -> dict[str, str]:
    out = {}
    for item in pairs:
        if "=" not in item:
            raise ValueError(f"--label must be POLICY=TEXT, got {item!r}")
        k, v = item.split("=", 1)
        out[k] = v
    return out


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__, whole_doc=True)
    p.add_argument("folders", nargs="+", help="evaluate.py output folders (or runs.csv files)")
    p.add_argument(
        "--steps",
        type=int,
        nargs="+",
        default=[0, 10, 20, 50],
        help="touch counts of the columns (0: after the initial touches)",
    )
    p.add_argument(
        "--metrics",
        nargs="+",
        default=["chamfer_norm", "hausdorff_norm"],
        choices=sorted(METRIC_TITLES),
        help="one table per metric",
    )
    p.add_argument("--policies", nargs="+", default=None, help="row order (default: as found)")
    p.add_argument("--reference", default=None, help="policy for the touches-to-reach table")
    p.add_argument("--label", nargs="*", default=[], help="POLICY=TEXT row labels")
    p.add_argument("--noise", type=float, default=0.0, help="contact noise level of the rows")
    p.add_argument("--out", type=Path, default=None, help="also write the tables here (atomic)")
    p.add_argument(
        "--iqm",
        action="store_true",
        help="interquartile mean over (object, seed) with 95%% stratified-bootstrap CIs "
        "instead of per-object rows (rliable)",
    )
    p.add_argument("--curves", type=Path, default=None, help="PNG of the IQM curves with CI bands")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap resamples of the CIs")
    p.add_argument(
        "--calibration",
        action="store_true",
        help="also the share of true-surface points within 2 posterior std of the estimate",
    )
    a = p.parse_args(argv)
    if any(s < 0 for s in a.steps):
        p.error(f"--steps must be >= 0, got {a.steps}")
    try:
        runs = load_runs(a.folders, a.noise)
        labels = _labels(a.label)
        parts = []
        if a.iqm:
            for metric in a.metrics:
                parts.append(f"### {METRIC_TITLES[metric]}: IQM over objects and seeds\n\n")
                parts.append(
                    iqm_table(runs, metric, a.steps, a.policies, a.reference, a.reps, labels)
                    + "\n\n"
                )
        if a.calibration:
            parts.append(
                "### Calibration: share of true-surface points with |mean| <= 2 std\n\n"
                + calibration_table(runs, [s for s in a.steps if s > 0], a.policies, labels)
                + "\n\n"
            )
        if a.curves is not None:
            iqm_curves(runs, a.curves, a.policies, a.metrics, min(a.reps, 1000), labels)
        for metric in a.metrics if not a.iqm else ():
            parts.append(f"### {METRIC_TITLES[metric]}\n\n")
            parts.append(metric_table(runs, metric, a.steps, a.policies, labels) + "\n\n")
        if a.reference and not a.iqm:
            parts.append(
                f"### Touches to reach {a.reference}'s error at its last touch count "
                "(normalised Chamfer)\n\n"
            )
            order = a.policies or list(dict.fromkeys(q for q, _ in runs))
            others = [pol for pol in order if pol != a.reference]
            parts.append(reach_table(runs, a.reference, others, labels=labels) + "\n")
    except (FileNotFoundError, ValueError, ImportError) as exc:
        print(f"results_tables.py: {exc}", file=sys.stderr)
        return 2
    text = "".join(parts)
    print(text, end="")
    if a.out is not None:
        from tactile_envs.io import atomic_write_text

        atomic_write_text(a.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
