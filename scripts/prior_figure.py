"""Figure: estimates after a few touches with the sphere prior and the learned shape prior.

    python scripts/prior_figure.py --out docs/images/prior_estimates.png
    python scripts/prior_figure.py --objects suite:9004 suite:9003 --touches 10 --seed 0

One row per object (default a concave test object, a mug of the suite's test split, and a thin
one): the true mesh, then the estimated mesh (the GPIS zero level set) of the same episode
(same seed and placement, the multi-fidelity sampler of thesis Table 3.2) after ``--touches``
touches with each prior, titled with its normalised Chamfer distance. Contacts are red dots.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("MUJOCO_GL", "egl")

from tactile_scripts.cli import script_parser


def _parser():
    p = script_parser(__doc__, "prior_figure.py", whole_doc=True)
    p.add_argument(
        "--objects",
        nargs="+",
        default=["suite:9004", "suite:9003"],
        help="one row each: names, mesh paths or suite ids (default a test mug and a thin one)",
    )
    p.add_argument(
        "--priors",
        nargs="+",
        default=["sphere", "learned"],
        help="prior_mean values, a column each",
    )
    p.add_argument("--touches", type=int, default=10, help="policy touches after the initial six")
    p.add_argument("--seed", type=int, default=0, help="episode seed (placement, policy)")
    p.add_argument("--R", type=int, default=24, help="GPIS grid resolution per axis")
    p.add_argument("--up-axis", choices=("x", "y", "z"), default=None, help="of mesh files")
    p.add_argument(
        "--out", type=Path, default=Path("docs/images/prior_estimates.png"), help="PNG to write"
    )
    return p


def _episode(obj: str, prior: str, touches: int, seed: int, r: int, up_axis: str | None):
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies.rollout import make_policy

    env = gym.make(
        "TactileExploration-v1",
        object=obj,
        R=r,
        K=64,
        prior_mean=prior,
        randomize_pose=True,
        metric_points=1000,
        touch_budget=touches,
    )
    policy = make_policy("multi_fidelity", env.unwrapped, seed=seed)
    policy.reset(seed)
    obs, info = env.reset(seed=seed)
    for _ in range(touches):
        obs, _, term, trunc, info = env.step(policy.act(obs))
        if term or trunc:
            break
    task = env.unwrapped.task
    out = (task, task.estimated_mesh(), task.estimator.touches, float(info["chamfer_norm"]))
    env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    import matplotlib.pyplot as plt
    import numpy as np

    from tactile_envs.exploration.task import transform_points
    from tactile_envs.io import atomic_savefig
    from tactile_envs.viz import mesh_panel
    from tactile_scripts.results_tables import prior_label

    rows = len(a.objects)
    cols = 1 + len(a.priors)
    fig = plt.figure(figsize=(3.4 * cols, 3.4 * rows))
    for i, obj in enumerate(a.objects):
        results = [_episode(obj, p, a.touches, a.seed, a.R, a.up_axis) for p in a.priors]
        task = results[0][0]
        true_v = transform_points(task.obj.mesh.vertices, task.pose)
        centre = 0.5 * (true_v.min(axis=0) + true_v.max(axis=0))
        base = np.array([centre[0], centre[1], true_v[:, 2].min()])
        half = 0.55 * float(np.ptp(true_v, axis=0).max())
        panels = [("truth", true_v, task.obj.mesh.faces, None, None, (0.6, 0.6, 0.65))]
        for prior, (_, mesh, touches, chamfer) in zip(a.priors, results):
            panels.append(
                (
                    f"{prior_label(prior)}: Chamfer {chamfer:.4f}",
                    np.asarray(mesh.vertices),
                    mesh.faces,
                    touches,
                    chamfer,
                    (0.95, 0.6, 0.25),
                )
            )
        for j, (title, v, f, touches, _, colour) in enumerate(panels):
            ax = fig.add_subplot(rows, cols, i * cols + j + 1, projection="3d")
            if len(f):
                mesh_panel(
                    ax,
                    v - base,
                    f,
                    colour,
                    half=half,
                    elev=25,
                    azim=-60,
                    cull_back_faces=j == 0,
                    xticks=(),
                    yticks=(),
                )
            if touches is not None and len(touches):
                t = touches - base
                ax.scatter(t[:, 0], t[:, 1], t[:, 2], c="red", s=8, depthshade=False)
            name = Path(obj).stem if Path(obj).suffix else obj
            ax.set_title(f"{name} {title}" if j == 0 else title, fontsize=9)
    fig.suptitle(f"Estimates after {a.touches} touches (multi-fidelity sampler), by prior mean")
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_savefig(fig, a.out, dpi=90)
    plt.close(fig)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
