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
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from tactile_envs.io import atomic_savefig
    from tactile_envs.objects.suite import suite_object

    rows = int(np.ceil(len(ids) / cols))
    fig = plt.figure(figsize=(2.4 * cols, 2.5 * rows))
    light = np.array([0.4, -0.5, 0.75])
    light /= np.linalg.norm(light)
    half = 0.085  # half the side of every panel's cube (m): one scale for all
    for n, i in enumerate(ids):
        obj = suite_object(i)
        ax = fig.add_subplot(rows, cols, n + 1, projection="3d")
        tri = obj.vertices[obj.faces]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        shade = 0.35 + 0.65 * np.clip(normal @ light, 0.0, 1.0)
        colour = np.array([0.85, 0.55, 0.25]) if obj.info["family"] == "mug" else [0.3, 0.5, 0.8]
        faces = Poly3DCollection(tri, linewidths=0.0, antialiased=False)
        rgb = np.clip(shade[:, None] * np.asarray(colour)[None, :], 0, 1)
        faces.set_facecolor(rgb)
        faces.set_edgecolor(rgb)
        ax.add_collection3d(faces)
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_zlim(0.0, 2 * half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=22, azim=-60)
        ticks = np.arange(-0.05, 0.051, 0.05)
        ax.set_xticks(ticks)
        ax.set_yticks(ticks)
        ax.set_zticks(np.arange(0.0, 0.151, 0.05))
        ax.set_xticklabels([])
        ax.set_yticklabels([])
        ax.set_zticklabels([])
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
