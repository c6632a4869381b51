"""Render the WAM + BarrettHand touching a mug (physics mode) to ``docs/images/touch_mug.png``.

python scripts/render_touch_mug.py [--out docs/images/touch_mug.png] [--width 1200 --height 900]
"""

from __future__ import annotations

import os
from pathlib import Path

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "osmesa")

import matplotlib.pyplot as plt
import mujoco
import numpy as np

from tactile_envs.io import atomic_write
from tactile_envs.objects import make_object
from tactile_envs.sim import TouchExecutor, build_scene


def main(argv: list[str] | None = None) -> None:
    ap = script_parser(__doc__)
    ap.add_argument(
        "--out",
        default=str(Path(__file__).resolve().parent.parent / "docs/images/touch_mug.png"),
        help="PNG to write",
    )
    ap.add_argument("--width", type=int, default=1200, help="image width (pixels)")
    ap.add_argument("--height", type=int, default=900, help="image height (pixels)")
    args = ap.parse_args(argv)
    obj = make_object("mug_thermos")
    scene = build_scene(obj)
    # touch the mug body's side facing the camera (-y), a third of the way up, handle at +x
    z = 0.6 * obj.bounds[1, 2]
    probe = TouchExecutor(scene, "ray").touch(scene.object_to_world([0.0, -0.08, z]), [0, 1.0, 0])
    res = TouchExecutor(scene, "physics").touch(probe.point, np.array([0.0, 1.0, 0.0]))
    print(
        f"touch: {res.status} at {np.round(res.point, 4)} pad {res.pad} cell {res.cell} "
        f"force {res.force:.2f} N travel {res.travel * 1000:.1f} mm"
    )
    scene.set_markers([res.point], radius=0.004, rgba=(0.95, 0.1, 0.1, 1.0))
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = res.point + [0.0, -0.04, 0.11]
    cam.distance = 0.78
    cam.azimuth = 140.0
    cam.elevation = -16.0
    img = scene.render(args.width, args.height, camera=cam)
    scene.close()
    out = Path(args.out)
    with atomic_write(out, "wb") as fh:
        plt.imsave(fh, img, format="png")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
