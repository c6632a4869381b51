"""Contact normals, measured: the README table and the with/without-normals PNG.

    python scripts/normals_figure.py table outputs/eval_normals  # table from evaluate.py runs
    python scripts/normals_figure.py png --object duck           # docs/images/normals_duck.png

``table`` reads the ``summary.json`` of one ``scripts/evaluate.py`` run per evidence setting
(sub-folders ``point``, ``segment``, ``normals``, ``both``, ``normals_n5``, ..., and optionally
``point_teapot``, ... for objects run separately) and prints the
mean over objects and the worst object (highest ratio to point-only) of the normalised Chamfer
and Hausdorff distances after 10/20/30/50 touches. ``png`` runs MultiFidelity on one object with
the same seed twice, point-only and with normals, and draws both estimates beside the truth.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from tactile_scripts.cli import HelpFormatter, script_parser

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

SETTINGS = {
    "point": "point only",
    "segment": "free-space segment",
    "normals": "normals",
    "both": "normals + segment",
    "normals_n5": "normals, 5 deg noise",
    "both_n5": "normals + segment, 5 deg",
    "normals_n15": "normals, 15 deg noise",
    "both_n15": "normals + segment, 15 deg",
}
TOUCHES = (10, 20, 30, 50)
MESH_NAMES = {
    "bunny": "Stanford bunny",
    "spot": "Spot",
    "armadillo": "armadillo",
    "teapot": "Utah teapot",
}


def object_name(obj: str) -> str:
    p = Path(obj)
    return MESH_NAMES.get(p.stem, p.stem) if p.suffix else obj


def load(folder: Path) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for f in sorted(folder.glob("*/summary.json")):
        name = f.parent.name
        # The longest setting the folder's name is, or starts with followed by "_<objects>".
        keys = [k for k in SETTINGS if name == k or name.startswith(f"{k}_")]
        if keys:
            out.setdefault(max(keys, key=len), {}).update(json.loads(f.read_text()))
    return out


def table(folder: Path) -> str:
    data = load(folder)
    if "point" not in data:
        raise SystemExit(f"no point-only run (point/summary.json) under {folder}")
    policies = sorted({e["policy"] for e in data["point"].values()})
    lines = [
        "| policy | evidence | Chamfer @10/20/30/50 (mean over objects) | x point @30 "
        "| worst object @30 | Hausdorff @10/20/30/50 | x point @30 | worst object @30 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    ratios = {}
    for pol in policies:
        for key, label in SETTINGS.items():
            if key not in data:
                continue
            cells = [pol, label]
            for metric in ("chamfer_norm", "hausdorff_norm"):
                per_obj, base = {}, {}
                for e in data[key].values():
                    if e["policy"] == pol:
                        per_obj[e["object"]] = np.array(e[metric]["mean"])[list(TOUCHES)]
                for e in data["point"].values():
                    if e["policy"] == pol:
                        base[e["object"]] = np.array(e[metric]["mean"])[list(TOUCHES)]
                objs = sorted(set(per_obj) & set(base))
                mean = np.mean([per_obj[o] for o in objs], axis=0)
                mean_base = np.mean([base[o] for o in objs], axis=0)
                r = {o: per_obj[o][2] / base[o][2] for o in objs}
                worst = max(r, key=r.get)
                ratio = mean[2] / mean_base[2]
                ratios[(pol, key, metric)] = ratio
                cells += [
                    " / ".join(
                        f"{v:.4f}" if metric == "chamfer_norm" else f"{v:.3f}" for v in mean
                    ),
                    f"{ratio:.2f}",
                    f"{object_name(worst)} {r[worst]:.2f}",
                ]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines), ratios


def png(obj: str, touches: int, seed: int, out: Path, resolution: int, up_axis: str | None) -> str:
    import gymnasium as gym
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import tactile_envs  # noqa: F401
    from policies.rollout import make_policy
    from tactile_envs.viz import _equal_axes, atomic_savefig, plot_estimate

    kwargs = dict(object=obj, R=resolution, K=128, touch_budget=touches, randomize_pose=True)
    if up_axis and Path(obj).suffix:
        kwargs["object_kwargs"] = {"up_axis": up_axis}
    runs = []
    for normals in (False, True):
        env = gym.make("TactileExploration-v0", contact_normals=normals, **kwargs)
        obs, info = env.reset(seed=seed)
        policy = make_policy("multi_fidelity", env, seed=seed)
        for _ in range(touches):
            obs, _, _, _, info = env.step(policy.act(obs))
        runs.append((env.unwrapped.task, info))
    ref = runs[0][0].reference.points
    fig = plt.figure(figsize=(12.6, 4.9))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.scatter(ref[:, 0], ref[:, 1], ref[:, 2], s=0.6, c=ref[:, 2], cmap="viridis")
    ax.set_title(f"ground truth: {object_name(obj)}")
    ax.view_init(20.0, -60.0)
    _equal_axes(ax, ref)
    for i, (label, (task, info)) in enumerate(zip(("point touches", "with normals"), runs)):
        ax = fig.add_subplot(1, 3, i + 2, projection="3d")
        plot_estimate(ax, task.estimator, limits_from=ref)
        ax.set_title(
            f"{label}, {touches} touches\nChamfer {info['chamfer_norm']:.4f}, "
            f"Hausdorff {info['hausdorff_norm']:.3f}"
        )
    fig.suptitle(
        f"MultiFidelity, seed {seed} (same placement and initial touches), R = {resolution}; "
        "contacts in red"
    )
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.92))
    out.parent.mkdir(parents=True, exist_ok=True)
    path = atomic_savefig(fig, out, dpi=100)
    plt.close(fig)
    return str(path)


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    sub = p.add_subparsers(dest="cmd", required=True, help="what to make: table or png")
    t = sub.add_parser(
        "table", help="the README table from evaluate.py folders", formatter_class=HelpFormatter
    )
    t.add_argument("folder", type=Path, help="folder holding the evaluate.py runs of each setting")
    g = sub.add_parser(
        "png", help="one object with and without normals", formatter_class=HelpFormatter
    )
    g.add_argument("--object", default="duck", help="built-in object name or mesh path")
    g.add_argument("--touches", type=int, default=20, help="touches after the initial ones")
    g.add_argument("--seed", type=int, default=0, help="seed of the placement and the episode")
    g.add_argument("--R", type=int, default=28, help="GPIS grid resolution per axis")
    g.add_argument(
        "--up-axis", choices=("x", "y", "z"), default=None, help="up axis of a mesh file"
    )
    g.add_argument(
        "--out", type=Path, default=None, help="PNG to write; unset: docs/images/normals_NAME.png"
    )
    args = p.parse_args(argv)
    if args.cmd == "table":
        text, _ = table(args.folder)
        print(text)
    else:
        out = args.out or Path("docs/images") / f"normals_{Path(args.object).stem}.png"
        print(png(args.object, args.touches, args.seed, out, args.R, args.up_axis))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
