"""Record (or check) a short trajectory digest of ``TactileExploration-v0`` on the duck.

The digest pins the episode's behaviour: for a few seeded policies, per step, the action, the
reward, the headline metrics and well-conditioned summaries of every observation array (sum, L1
and L2 norms, extremes and a few fixed cells). ``tests/test_trajectory_digest.py`` checks that
the current code reproduces it, on any x86-64 machine, to the tolerances :func:`compare` states.

Regenerate it with one command from the repository root, only when a change of behaviour is
intended (a new touch model, a new candidate rule), and say so in the commit::

    python tests/_trajectory_digest.py --write

Without ``--write`` the script runs the same check as the test and prints every mismatch (exit
status 1 if there is one), e.g. to see how far a change moves the episode before regenerating.

Tolerances
----------
The observation arrays are float32, and the GPIS evaluates its grids with float32 GEMMs
(``EstimatorConfig.grid_dtype``) whose summation order depends on the BLAS kernel (OpenBLAS picks
one per CPU) and on the vector width of NumPy's loops. Two summation orders of a float32 dot
product of ``m`` terms differ by at most ``2 m u sum|terms|`` (``u = 2**-24``, the float32 unit
roundoff). With ``m`` about 30 stored observations at the end of an episode and ``sum|terms|`` of
the order of the array's largest magnitude ``s``, every cell may move by

    delta = ULPS * u * s,  ULPS = 64,

across machines (measured: at most 12 u s between OpenBLAS's Haswell, SkylakeX, Sandybridge and
Prescott kernels, with and without NumPy's AVX-512 and AVX2 loops). That bounds each summary,
whatever the position or the sign of the cells that move:

==========================  =====================================================
summary                     tolerance
==========================  =====================================================
one cell, max, min          ``delta``
sum, L1 norm                ``n delta`` (``n`` cells)
L2 norm                     ``sqrt(n) delta`` (the norm of the change)
integer arrays              exact (candidate mask; candidate-index actions)
chamfer/hausdorff/iou       relative ``ULPS * u`` (surfaces of the float32 grid)
reward                      ``ULPS * u`` times the two Chamfer errors it subtracts
==========================  =====================================================

The summaries are computed in float64 with ``math.fsum`` (exactly rounded), so they depend on
the float32 cells alone, not on how NumPy vectorises a reduction. A digest statistic whose
sensitivity to one cell is unbounded (a position-weighted sum taken modulo a constant, which a
last-bit change of one cell moves by up to the modulus) has no place here. The tolerances are
still tight for a real change: moving a single touch by 1 mm shifts its observed coordinates by
about 1e-2 and the grid's sum by about a hundred times ``n delta``
(``tests/test_trajectory_digest.py`` checks that the comparison then fails).

Discrete decisions are not rounded away: where the episode decides on a boundary (which
candidate a policy picks, whether a point lies inside the region), a last-bit difference can
change the decision on another machine, and the digest then fails, as it should: such a
decision makes the episode itself machine-dependent.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

DIGEST_PATH = Path(__file__).resolve().parent / "data" / "trajectory_digest.json"
#: Observation keys that existed when the digest was first recorded (later keys are not compared).
OBS_KEYS = ("mean", "variance", "touches", "touch_count", "candidates", "candidate_mask")
CASES = (
    # (policy, action_type, seed, steps)
    ("multi_fidelity", "candidate", 0, 6),
    ("random", "candidate", 3, 6),
    ("max_variance", "point", 1, 4),
)
ENV_KWARGS = dict(object="duck", R=20, K=32, touch_budget=8)

#: float32 unit roundoff: the relative rounding error of one float32 operation.
U32 = 2.0**-24
#: Allowed cross-machine change of a float32 cell, in units of ``U32`` times the array's scale
#: (see the module docstring: about twice the number of terms of the grid's float32 sums).
ULPS = 64
#: Fixed cells recorded per array (every cell of an array at most this long).
N_CELLS = 8


def summarise(a: Any) -> dict[str, Any]:
    """Well-conditioned summaries of an array: sum, L1 and L2 norms, max, min, fixed cells."""
    arr = np.asarray(a)
    x = arr.astype(np.float64).reshape(-1)
    n = x.size
    if n <= N_CELLS:
        idx = np.arange(n)
    else:
        idx = np.unique(np.linspace(0, n - 1, N_CELLS).round().astype(np.int64))
    return {
        "kind": "int" if arr.dtype.kind in "biu" else "float",
        "size": int(n),
        "sum": math.fsum(x),
        "l1": math.fsum(np.abs(x)),
        "l2": math.sqrt(math.fsum(x * x)),  # x * x is exact for float32 values
        "max": float(x.max()) if n else 0.0,
        "min": float(x.min()) if n else 0.0,
        "cells": {str(int(i)): float(x[i]) for i in idx},
    }


def record(cases: Iterable[tuple[str, str, int, int]] = CASES) -> dict[str, list[dict]]:
    """Run the seeded episodes of ``cases`` and summarise every step."""
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies import make_policy

    out = {}
    for name, action_type, seed, steps in cases:
        env = gym.make("TactileExploration-v0", action_type=action_type, **ENV_KWARGS).unwrapped
        try:
            policy = make_policy(name, env, seed=seed)
            policy.reset(seed)
            obs, info = env.reset(seed=seed)
            rows = [
                {
                    "obs": {k: summarise(obs[k]) for k in OBS_KEYS},
                    "chamfer_norm": float(info["chamfer_norm"]),
                }
            ]
            for _ in range(steps):
                action = policy.act(obs)
                obs, reward, term, trunc, info = env.step(action)
                rows.append(
                    {
                        "action": summarise(action),
                        "reward": float(reward),
                        "chamfer_norm": float(info["chamfer_norm"]),
                        "hausdorff_norm": float(info["hausdorff_norm"]),
                        "iou": float(info["iou"]),
                        "miss": bool(info["miss"]),
                        "obs": {k: summarise(obs[k]) for k in OBS_KEYS},
                    }
                )
        finally:
            env.close()
        out[f"{name}/{action_type}/{seed}"] = rows
    return out


def _array_mismatches(where: str, now: dict, before: dict) -> list[str]:
    """How ``now`` (a :func:`summarise` dict) differs from ``before`` beyond the tolerances."""
    if now["kind"] != before["kind"] or now["size"] != before["size"]:
        return [
            f"{where}: {now['kind']} array of {now['size']} cells, recorded "
            f"{before['kind']} array of {before['size']}"
        ]
    if before["kind"] == "int":
        tol = dict.fromkeys(("sum", "l1", "l2", "max", "min", "cell"), 0.0)
    else:
        n = before["size"]
        delta = ULPS * U32 * max(abs(before["max"]), abs(before["min"]))
        tol = {"sum": n * delta, "l1": n * delta, "l2": math.sqrt(n) * delta}
        tol.update(max=delta, min=delta, cell=delta)
    pairs = [(stat, now[stat], before[stat], tol[stat]) for stat in ("sum", "l1", "l2")]
    pairs += [(stat, now[stat], before[stat], tol[stat]) for stat in ("max", "min")]
    if now["cells"].keys() != before["cells"].keys():
        return [f"{where}: cells {sorted(now['cells'])}, recorded {sorted(before['cells'])}"]
    pairs += [(f"cell {i}", now["cells"][i], v, tol["cell"]) for i, v in before["cells"].items()]
    return [
        f"{where} {stat}: {a!r}, recorded {b!r} (|diff| {abs(a - b):.3g} > {t:.3g})"
        for stat, a, b, t in pairs
        if not abs(a - b) <= t
    ]


def _scalar_mismatch(where: str, a: float, b: float, tol: float) -> list[str]:
    if abs(a - b) <= tol:
        return []
    return [f"{where}: {a!r}, recorded {b!r} (|diff| {abs(a - b):.3g} > {tol:.3g})"]


def compare(before: dict, now: dict) -> list[str]:
    """Every difference between a recorded digest and a new one beyond the stated tolerances.

    ``before`` and ``now`` are :func:`record` results (``before`` usually read from
    :data:`DIGEST_PATH`); an empty list means the episode is reproduced.
    """
    if now.keys() != before.keys():
        return [f"cases {sorted(now)}, recorded {sorted(before)}"]
    out: list[str] = []
    rel = ULPS * U32
    for case, rows in before.items():
        if len(now[case]) != len(rows):
            out.append(f"{case}: {len(now[case])} rows, recorded {len(rows)}")
            continue
        for step, (b, a) in enumerate(zip(rows, now[case], strict=True)):
            where = f"{case} step {step}"
            if a.keys() != b.keys():
                out.append(f"{where}: keys {sorted(a)}, recorded {sorted(b)}")
                continue
            for name, summary in b["obs"].items():
                out += _array_mismatches(f"{where} obs {name}", a["obs"][name], summary)
            if "action" in b:
                out += _array_mismatches(f"{where} action", a["action"], b["action"])
            for key in ("chamfer_norm", "hausdorff_norm", "iou"):
                if key in b:
                    out += _scalar_mismatch(f"{where} {key}", a[key], b[key], rel * abs(b[key]))
            if "reward" in b:
                # reward = Chamfer before - Chamfer after (travel_cost 0): each within rel
                scale = abs(rows[step - 1]["chamfer_norm"]) + abs(b["chamfer_norm"])
                out += _scalar_mismatch(f"{where} reward", a["reward"], b["reward"], rel * scale)
            if "miss" in b and a["miss"] != b["miss"]:
                out.append(f"{where} miss: {a['miss']}, recorded {b['miss']}")
    return out


def load() -> dict:
    """The recorded digest (:data:`DIGEST_PATH`)."""
    return json.loads(DIGEST_PATH.read_text())


def main(argv: list[str]) -> int:
    now = record()
    if "--write" in argv:
        DIGEST_PATH.parent.mkdir(parents=True, exist_ok=True)
        DIGEST_PATH.write_text(json.dumps(now, indent=1) + "\n")
        print(f"wrote {DIGEST_PATH}")
        return 0
    mismatches = compare(load(), now)
    for line in mismatches:
        print(line)
    print(f"{len(mismatches)} mismatches against {DIGEST_PATH}")
    return 1 if mismatches else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
