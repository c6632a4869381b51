"""How well touch measures a mug: handle-direction and dims errors of the tactile estimate.

Runs :class:`tactile_envs.perception.MugPerception` on the thesis's 11 mugs (Tables 4.5 and 4.7),
or with ``--mugs suite:train`` (``suite:val``, ``suite:test``) on ``--count`` family mugs of that
split from ``--start`` (default its first id), at ``--yaws`` random yaws each: the handle-seeking
initial touches, then policy touches (the thesis's multi-fidelity sampler, or ``--policy
random``), scoring the estimate after each budget of ``--budgets`` policy touches. Prints per
budget the median and worst handle-angle error (deg), how many exceed 20 deg, the median and
worst absolute error of L, W and H (mm), and the mean number of touches (initial ones
included).

``--per-mug`` also prints each episode's errors beside the mug's profile, handle, gap and height.

    python scripts/evaluate_mug_perception.py --yaws 4 --budgets 0 5 10 20
    python scripts/evaluate_mug_perception.py --mugs suite:test --count 20 --yaws 2 --budgets 20
"""

from __future__ import annotations

import sys
import time

import numpy as np

from tactile_scripts.cli import script_parser


def main(argv: list[str] | None = None) -> int:
    p = script_parser(__doc__)
    p.add_argument("--yaws", type=int, default=4, help="random yaws per mug")
    p.add_argument(
        "--budgets", type=int, nargs="+", default=[0, 5, 10, 20], help="policy touch budgets"
    )
    p.add_argument(
        "--policy",
        choices=("multi_fidelity", "random"),
        default="multi_fidelity",
        help="touch policy after the initial touches",
    )
    p.add_argument(
        "--touch-model", choices=("ray", "physics"), default="ray", help="how touches are made"
    )
    p.add_argument(
        "--fingertip-radius",
        type=float,
        default=None,
        help="ray touches: radius (m) of the fingertip swept along each line (default: the "
        "BarrettHand's, 0.009; 0: a zero-radius line, idealised)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the yaws (and random touches)")
    p.add_argument(
        "--mugs",
        choices=("thesis", "suite:train", "suite:val", "suite:test"),
        default="thesis",
        help="the thesis's 11 mugs or family mugs of a split",
    )
    p.add_argument("--count", type=int, default=20, help="family mugs (with --mugs suite:...)")
    p.add_argument("--start", type=int, default=None, help="first family mug id (default: split's)")
    p.add_argument("--per-mug", action="store_true", help="print every episode's errors")
    a = p.parse_args(argv)
    from policies import RandomTouch
    from tactile_envs.objects import NOVEL_MUGS, TRAINING_MUGS, make_object
    from tactile_envs.objects.mug_families import family_mug, mug_suite_ids
    from tactile_envs.perception import MugPerception
    from tactile_envs.sim.scene import build_scene

    budgets = sorted(set(a.budgets))
    if budgets[0] < 0 or a.yaws < 1:
        p.error("--budgets must be >= 0 and --yaws >= 1")
    rng = np.random.default_rng(a.seed)
    if a.mugs == "thesis":
        mugs: list = list(TRAINING_MUGS + NOVEL_MUGS)
        what = f"11 mugs x {a.yaws} yaws"
    else:
        ids = mug_suite_ids(a.mugs.split(":")[1])
        lo = ids.start if a.start is None else a.start
        if a.count < 1 or lo not in ids or lo + a.count > ids.stop:
            p.error(f"--start/--count must lie in {a.mugs} ids [{ids.start}, {ids.stop})")
        mugs = list(range(lo, lo + a.count))
        what = f"{a.mugs} ids {lo}-{lo + a.count - 1} x {a.yaws} yaws"
    rows: dict[int, list[tuple[float, np.ndarray, int]]] = {b: [] for b in budgets}
    t0 = time.perf_counter()
    for mug in mugs:
        obj = make_object(mug) if isinstance(mug, str) else family_mug(mug)
        scene = build_scene(obj)
        for yaw in rng.uniform(-np.pi, np.pi, a.yaws):
            policy = RandomTouch(seed=int(rng.integers(2**31))) if a.policy == "random" else None
            per = MugPerception(
                obj,
                float(yaw),
                touch_model=a.touch_model,
                touch_policy=policy,
                scene=scene,
                fingertip_radius=a.fingertip_radius,
            )
            per.initial_touches()
            for b in budgets:
                per.run(b - per.task.touches_taken)
                e = per.errors()
                rows[b].append((e["handle_angle_error_deg"], e["dims_error_mm"], e["n_touches"]))
                if a.per_mug:
                    q = getattr(obj, "parameters", {})
                    kind = (
                        f"{q['profile']:<19} {q['handle']:<6} {q['gap_kind']:<5} "
                        f"{q['handle_height']:<4}"
                        if q
                        else f"{obj.name:<37}"
                    )
                    dd = ", ".join(f"{v:+.1f}" for v in e["dims_error_mm"])
                    print(
                        f"{mug!s:>8} {kind} yaw {yaw:+.2f} budget {b:>3}: angle "
                        f"{e['handle_angle_error_deg']:6.1f} deg, dims {dd} mm",
                        flush=True,
                    )
    n = len(rows[budgets[0]])
    print(
        f"{n} episodes ({what}), policy {a.policy}, {a.touch_model} touches "
        + (
            f"(fingertip radius {1000 * per.fingertip_radius:g} mm), "
            if a.touch_model == "ray"
            else "(the WAM's fingertip), "
        )
        + f"{time.perf_counter() - t0:.0f} s"
    )
    print(
        f"{'budget':>6} {'touches':>7} {'angle med':>9} {'angle max':>9} "
        f"{'|dL|,|dW|,|dH| median mm':>25} {'|dL|,|dW|,|dH| max mm':>22}"
    )
    for b in budgets:
        ang = np.array([r[0] for r in rows[b]])
        dims = np.abs(np.array([r[1] for r in rows[b]]))
        med = ", ".join(f"{v:.2f}" for v in np.median(dims, axis=0))
        worst = ", ".join(f"{v:.2f}" for v in dims.max(axis=0))
        touches = np.mean([r[2] for r in rows[b]])
        print(
            f"{b:>6} {touches:>7.1f} {np.median(ang):>9.2f} {ang.max():>9.2f} {med:>25} {worst:>22}"
            f"  ({int((ang > 20).sum())} > 20 deg)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
