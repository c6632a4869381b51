"""Benchmark of touch execution: touches per second in ``ray`` and ``physics`` mode, and the scene's
physics steps per second, measured side by side in one run on the same scene.

    python scripts/bench_touch.py [--object sphere] [--ray 2000] [--physics 10] [--steps 5000]
"""

from __future__ import annotations

import os
import time

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "osmesa")

import mujoco
import numpy as np

from tactile_envs.sim import TouchExecutor, build_scene


def _lines(scene, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Radial lines onto the upper half of the object's bounding sphere (p on that sphere)."""
    c = scene.object_centre
    r = 0.5 * float(np.linalg.norm(scene.object_mesh.extents))
    out = []
    for _ in range(n):
        v = rng.normal(size=3)
        v[2] = abs(v[2]) + 0.2
        v /= np.linalg.norm(v)
        out.append((c + 0.8 * r * v, -v))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = script_parser(__doc__)
    ap.add_argument("--object", default="sphere", help="object-library name")
    ap.add_argument("--ray", type=int, default=2000, help="ray touches to time")
    ap.add_argument("--physics", type=int, default=10, help="physics touches to time")
    ap.add_argument("--steps", type=int, default=5000, help="physics steps to time")
    ap.add_argument("--seed", type=int, default=0, help="seed of the touch targets")
    args = ap.parse_args(argv)
    from tactile_envs.objects import make_object

    t = time.perf_counter()
    scene = build_scene(make_object(args.object))
    t_build = time.perf_counter() - t
    rng = np.random.default_rng(args.seed)

    ray = TouchExecutor(scene, "ray")
    lines = _lines(scene, args.ray, rng)
    t = time.perf_counter()
    n_contact = sum(ray.touch(p, u).status == "contact" for p, u in lines)
    t_ray = time.perf_counter() - t

    phys = TouchExecutor(scene, "physics")
    lines = _lines(scene, args.physics, rng)
    scene.reset()
    t = time.perf_counter()
    results = [phys.touch(p, u) for p, u in lines]
    t_phys = time.perf_counter() - t
    sim = sum(r.sim_time for r in results)

    scene.reset()
    t = time.perf_counter()
    for _ in range(args.steps):
        mujoco.mj_step(scene.model, scene.data)
    t_steps = time.perf_counter() - t

    ray_rate = args.ray / t_ray
    phys_rate = args.physics / t_phys
    print(f"object: {scene.object_name} (collision: {scene.collision}), build {t_build:.2f} s")
    print(f"{'measure':<34}{'value':>14}")
    print(f"{'ray touches / s':<34}{ray_rate:>14.0f}   ({n_contact}/{args.ray} contacts)")
    n_ok = sum(r.status == "contact" for r in results)
    print(f"{'physics touches / s':<34}{phys_rate:>14.2f}   ({n_ok}/{args.physics} contacts)")
    print(f"{'physics s per touch (wall)':<34}{1 / phys_rate:>14.3f}")
    print(f"{'physics sim s per touch':<34}{sim / args.physics:>14.3f}")
    print(f"{'scene physics steps / s':<34}{args.steps / t_steps:>14.0f}")
    print(f"{'ratio ray / physics touches':<34}{ray_rate / phys_rate:>14.0f}x")
    scene.close()


if __name__ == "__main__":
    main()
