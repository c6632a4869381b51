"""Is there a transportation grasp that holds at the worst case? A random search over the top grasp.

Transportation (thesis Section 4.7.3) is a top grasp: palm facing down over the lip, the thumb F3
opposite the handle, neither lip nor handle touched, and here the upright hold and the six
disturbance pushes of ``TaskGrasp-v0``. This script draws top grasps far more widely than the
scripted demonstrator does and executes each on family mugs at a fixed friction and mass (by
default the worst case of ``TaskGrasp-v0``'s ranges: friction 0.5, mass 1.25 x nominal), on the
floating wrist:

* spread 50-100 deg (the ball preshape is 60), the proximal joints pre-curled 0-0.9 rad;
* the palm 0-5 cm over the lip, shifted -1 to +3 cm along the thumb beyond the shift that clears
  the lip with F3's knuckle, the thumb within +-20 deg of opposite the handle;
* closing velocity 1.0-2.4 rad/s, the thumb at 0.6-1.0 of it;
* the BH8's TorqueSwitch breakaway on or off (half each).

It prints per mug how many grasps succeeded, were lifted clean (no lip or handle contact) and
upright, and resisted every push, and writes every trial to ``--out`` (JSON lines) if given.

    python scripts/search_top_grasps.py --mugs 0 1 2 3 4 5 --trials 150
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "osmesa")

import numpy as np
from scipy.spatial.transform import Rotation

from policies.grasping.demonstrator import top_grasp_frame
from tactile_envs.objects import grasp_mug
from tactile_envs.rotations import mat_to_quat
from tactile_envs.sim.grasp import (
    BREAKAWAY_TORQUE,
    DEFAULT_GRASP_CONFIG,
    execute_grasp,
    with_config,
)
from tactile_envs.sim.grasp_scene import build_grasp_scene

CONFIGS = {
    0.0: DEFAULT_GRASP_CONFIG,
    BREAKAWAY_TORQUE: with_config(DEFAULT_GRASP_CONFIG, breakaway_torque=BREAKAWAY_TORQUE),
}


def draw_top_grasp(obj, rng: np.random.Generator) -> tuple[float, dict, dict]:
    """A random top grasp of ``obj`` (module docstring): ``(yaw, grasp, parameters)``."""
    yaw = float(rng.uniform(-math.pi, math.pi))
    h = Rotation.from_euler("z", yaw).apply(np.array(obj.handle_direction, dtype=float))
    q = {
        "spread": float(rng.uniform(math.radians(50.0), math.radians(100.0))),
        "prox": float(rng.uniform(0.0, 0.9)),
        "gap": float(rng.uniform(0.0, 0.05)),
        "shift": float(rng.uniform(-0.01, 0.03)),
        "thumb_ratio": float(rng.uniform(0.6, 1.0)),
        "velocity": float(rng.uniform(1.0, 2.4)),
        "thumb_deg": float(rng.uniform(-20.0, 20.0)),
        "breakaway": float(rng.choice(list(CONFIGS))),
    }
    thumb = Rotation.from_euler("z", q["thumb_deg"], degrees=True).apply(-h)
    rot, clear = top_grasp_frame(obj, yaw, thumb)
    pos = (clear + q["shift"]) * thumb + np.array([0.0, 0.0, obj.dims[2] / 2.0 + q["gap"]])
    v = q["velocity"]
    grasp = {
        "joint_init": np.array([q["spread"], q["prox"], q["prox"], q["prox"]]),
        "finger_velocity": np.array([v, v, v * q["thumb_ratio"]]),
        "hand_position": pos,
        "hand_quaternion": mat_to_quat(rot),
    }
    return yaw, grasp, q


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument("--mugs", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5],
                   help="family mug ids (0-7999: the train split)")  # fmt: skip
    p.add_argument("--trials", type=int, default=150, help="random top grasps per mug")
    p.add_argument("--friction", type=float, default=0.5, help="hand-mug sliding friction")
    p.add_argument("--mass-scale", type=float, default=1.25, help="mug mass / nominal")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws")
    p.add_argument("--out", type=Path, default=None, help="JSON lines of every trial")
    a = p.parse_args(argv)
    if a.trials < 1 or not 0 < a.friction <= 2 or a.mass_scale <= 0:
        p.error("--trials must be >= 1, --friction in (0, 2] and --mass-scale > 0")
    rng = np.random.default_rng(a.seed)
    rows = []
    print(f"top grasps at friction {a.friction}, mass {a.mass_scale} x nominal, floating wrist")
    for mug in a.mugs:
        obj = grasp_mug(f"suite:{mug}")
        scene = build_grasp_scene(obj)
        scene.set_contact_friction(a.friction)
        scene.set_object_mass(scene.nominal_mass * a.mass_scale)
        counts = np.zeros(3, dtype=int)
        for _ in range(a.trials):
            yaw, grasp, q = draw_top_grasp(obj, rng)
            o = execute_grasp(
                scene, grasp, "transportation", yaw=yaw, config=CONFIGS[q["breakaway"]]
            )
            clean = o.lifted and o.upright_ok and not (o.lip_contact or o.handle_contact)
            counts += (o.success, clean, clean and bool(o.disturbance_resisted.all()))
            rows.append({"mug": mug, "yaw": yaw, **q, "success": o.success, "lifted": o.lifted,
                         "lip_contact": o.lip_contact, "handle_contact": o.handle_contact,
                         "max_tilt_deg": o.max_tilt_deg,
                         "pushes_resisted": int(o.disturbance_resisted.sum())})  # fmt: skip
        scene.close()
        print(f"suite:{mug} dims {np.round(obj.dims, 3).tolist()} m: {counts[0]}/{a.trials} "
              f"succeeded, {counts[1]} lifted clean and upright, {counts[2]} of them resisted "
              f"every push", flush=True)  # fmt: skip
    total = sum(r["success"] for r in rows)
    print(f"all: {total}/{len(rows)} succeeded")
    if a.out is not None:
        from tactile_envs.io import atomic_write_text

        atomic_write_text(a.out, "".join(json.dumps(r) + "\n" for r in rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
