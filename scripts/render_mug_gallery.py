"""Render a gallery of family mugs, both splits (``docs/mug_families.png``).

    python scripts/render_mug_gallery.py                       # 8 train + 8 test mugs
    python scripts/render_mug_gallery.py --ids 0-11,9000-9003 --out /tmp/mugs.png

Default panels: the first train ids of 8 different profile x handle combinations, then the first
test ids of each held-out combination and of out-of-range sizes. Each panel is one mug
(flat-shaded mesh, common scale: the grid lines are 5 cm apart), titled with its id, split,
profile, handle, gap and handle height, and L x W x H. Mugs are built and cached on first use
(:mod:`tactile_envs.objects.mug_families`).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np

from tactile_scripts.cli import script_parser
from tactile_scripts.render_suite_gallery import _ids

_ROOT = Path(__file__).resolve().parent.parent


def default_ids(n_train: int = 8, n_test: int = 8) -> list[int]:
    """Train ids of distinct combinations, then test ids: held-out combinations and sizes."""
    from tactile_envs.objects.mug_families import family_mug_parameters, mug_suite_ids

    train: list[int] = []
    seen: set[tuple[str, str]] = set()
    for i in mug_suite_ids("train"):
        p = family_mug_parameters(i)
        key = (p["profile"], p["handle"])
        if key not in seen and not any(p["profile"] == k[0] for k in seen if len(seen) < 5):
            seen.add(key)
            train.append(i)
        if len(train) == n_train:
            break
    test: list[int] = []
    held: set[tuple[str, str]] = set()
    for i in mug_suite_ids("test"):
        p = family_mug_parameters(i)
        key = (p["profile"], p["handle"])
        if i % 2 == 0 and key not in held:
            held.add(key)
            test.append(i)
        elif i % 2 == 1 and sum(j % 2 for j in test) < n_test - 5:
            test.append(i)
        if len(test) == n_test:
            break
    return train + test


def render(ids: list[int], out: Path, cols: int = 4) -> Path:
    import matplotlib.pyplot as plt

    from tactile_envs.io import atomic_savefig
    from tactile_envs.objects.mug_families import family_mug
    from tactile_envs.viz import mesh_panel

    rows = int(np.ceil(len(ids) / cols))
    fig = plt.figure(figsize=(3.0 * cols, 3.1 * rows))
    half = 0.09  # half the side of every panel's cube (m): one scale for all
    colours = {"train": (0.85, 0.55, 0.25), "val": (0.45, 0.7, 0.35), "test": (0.3, 0.5, 0.85)}
    for n, i in enumerate(ids):
        mug = family_mug(i)
        p = mug.parameters
        ax = fig.add_subplot(rows, cols, n + 1, projection="3d")
        v = mug.vertices - [mug.body_center[0], mug.body_center[1], 0.0]
        mesh_panel(
            ax, v, mug.faces, colours[p["split"]], half=half, elev=18.0, azim=-75.0,
            x_offset=0.02, cull_back_faces=True, xticks=np.arange(-0.05, 0.101, 0.05),
        )  # fmt: skip
        length, width, height = (100 * d for d in mug.dims)
        ax.set_title(
            f"{i} {p['split']}: {p['profile']}, {p['handle']}\n"
            f"gap {p['gap_kind']}, handle {p['handle_height']}; "
            f"{length:.1f}x{width:.1f}x{height:.1f} cm",
            fontsize=8,
            pad=0,
        )
    fig.suptitle(
        "Mug families (orange: train, blue: test): id, profile, handle; grid 5 cm", fontsize=11
    )
    fig.tight_layout()
    atomic_savefig(fig, out, dpi=80)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument("--ids", default=None, help="ids, e.g. 0-11,9000-9003 (default: see above)")
    p.add_argument(
        "--out", type=Path, default=_ROOT / "docs" / "mug_families.png", help="PNG to write"
    )
    args = p.parse_args(argv)
    ids = default_ids() if args.ids is None else _ids(args.ids)
    print(render(ids, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
