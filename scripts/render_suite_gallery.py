"""Render a gallery of object-suite meshes (``docs/images/suite_gallery.png``).

    python scripts/render_suite_gallery.py                      # ids 0-23 (every family)
    python scripts/render_suite_gallery.py --ids 9000-9023 --out test_gallery.png

Each panel is one object (flat-shaded mesh, common scale: the grid lines are 5 cm apart), titled
with its id, family and largest extent. Objects are built and cached on first use.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np

from tactile_scripts.cli import script_parser

_ROOT = Path(__file__).resolve().parent.parent


def _ids(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            lo, hi = (int(v) for v in part.split("-"))
            out += list(range(lo, hi + 1))
        else:
            out.append(int(part))
    return out


def render(ids: list[int], out: Path, cols: int = 6) -> Path:
    import matplotlib.pyplot as plt

    from tactile_envs.io import atomic_savefig
    from tactile_envs.objects.suite import suite_object
    from tactile_envs.viz import mesh_panel

    rows = int(np.ceil(len(ids) / cols))
    fig = plt.figure(figsize=(2.4 * cols, 2.5 * rows))
    half = 0.085  # half the side of every panel's cube (m): one scale for all
    for n, i in enumerate(ids):
        obj = suite_object(i)
        ax = fig.add_subplot(rows, cols, n + 1, projection="3d")
        colour = (0.85, 0.55, 0.25) if obj.info["family"] == "mug" else (0.3, 0.5, 0.8)
        mesh_panel(ax, obj.vertices, obj.faces, colour, half=half, elev=22.0, azim=-60.0)
        ax.set_title(
            f"{i} {obj.info['family']}\n{100 * obj.extent.max():.1f} cm", fontsize=8, pad=0
        )
    fig.suptitle("Object suite (v1): ids, families, largest extents; grid 5 cm", fontsize=10)
    fig.tight_layout()
    atomic_savefig(fig, out, dpi=80)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument("--ids", default="0-23", help="ids, e.g. 0-23 or 1,5,9000-9005")
    p.add_argument(
        "--out",
        type=Path,
        default=_ROOT / "docs" / "images" / "suite_gallery.png",
        help="PNG to write",
    )
    args = p.parse_args(argv)
    print(render(_ids(args.ids), args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
