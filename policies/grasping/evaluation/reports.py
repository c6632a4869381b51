"""Text and JSON summaries of an evaluation's results: success rates with Wilson intervals,
tactile perception errors, the oracle's attempts."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .trials import wilson_interval

__all__ = [
    "FRICTION_BINS",
    "attempts_lines",
    "friction_bin",
    "budget_label",
    "mcnemar_p",
    "paired_lines",
    "perception_table",
    "short_mug_label",
    "summary_json",
    "summary_table",
]

Results = dict[str, list[dict[str, Any] | None]]

#: The friction bins of the summaries: ``[lo, hi)`` of the trial's hand-mug friction, 0.1 wide
#: over ``TaskGrasp-v0``'s default range 0.5-1.0 (the last bin includes 1.0).
FRICTION_BINS = ((0.5, 0.6), (0.6, 0.7), (0.7, 0.8), (0.8, 0.9), (0.9, 1.0))


def friction_bin(friction: float) -> str:
    """The label of a friction's bin: ``"0.5-0.6"`` ... ``"0.9-1.0"``, or ``"<0.5"`` / ``">1.0"``
    outside them."""
    if friction < FRICTION_BINS[0][0]:
        return f"<{FRICTION_BINS[0][0]:.1f}"
    for lo, hi in FRICTION_BINS:
        if friction < hi or (hi == FRICTION_BINS[-1][1] and friction <= hi):
            return f"{lo:.1f}-{hi:.1f}"
    return f">{FRICTION_BINS[-1][1]:.1f}"


def _trial_bins(trials: list[dict[str, Any]], results: Results) -> list[str | None]:
    """Each trial's friction bin, from the first result that reports the trial's friction (every
    planner's trial draws the same friction: same seed)."""
    out: list[str | None] = []
    for i in range(len(trials)):
        f = next((r[i]["friction"] for r in results.values() if r[i] and "friction" in r[i]), None)
        out.append(None if f is None else friction_bin(float(f)))
    return out


def _bin_order(label: str) -> float:
    return float(label.lstrip("<>").split("-")[0]) + (0.01 if label.startswith(">") else 0.0)


def budget_label(budget: int | None) -> str:
    """How a touch budget is shown: ``"truth"`` (true perception) or ``"N touches"``."""
    return "truth" if budget is None else f"{int(budget)} touches"


def short_mug_label(mug: Any) -> str:
    """A mug's name in at most 16 characters (a long path keeps its end)."""
    text = str(mug)
    return text if len(text) <= 16 else "..." + text[-13:]


def _budgets(trials: list[dict[str, Any]]) -> list[int | None]:
    """The trials' touch budgets, true perception (``None``) first."""
    return sorted({t.get("touch_budget") for t in trials}, key=lambda b: -1 if b is None else b)


def summary_table(trials: list[dict[str, Any]], results: Results) -> str:
    """Success rate [95% Wilson CI] per (perception) x mug x task, per task, overall and per
    friction bin (:func:`friction_bin`, both tasks), one column per planner."""
    cells = sorted({(t["mug"], t["task"]) for t in trials}, key=lambda c: (str(c[0]), c[1]))
    names = list(results)
    width = {n: max(26, len(n) + 2) for n in names}
    head = f"{'perception':12s} {'mug':16s} {'task':15s}" + "".join(
        f"{n:>{width[n]}s}" for n in names
    )
    lines = [head, "-" * len(head)]
    bins = _trial_bins(trials, results)

    def fmt(succ: list[bool]) -> str:  # trials that failed to run (None) are left out
        k, n = int(np.sum(succ)), len(succ)
        lo, hi = wilson_interval(k, n)
        return f"{k:3d}/{n:<3d} {k / max(n, 1):4.2f} [{lo:.2f},{hi:.2f}]"

    def row(label: str, mug: str, task: str, idx: Sequence[int]) -> str:
        cols = [[results[n][i]["success"] for i in idx if results[n][i] is not None] for n in names]
        return f"{label:12s} {mug:16s} {task:15s}" + "".join(
            f"{fmt(c):>{width[n]}s}" for n, c in zip(names, cols)
        )

    for budget in _budgets(trials):
        label = budget_label(budget)
        at = [i for i, t in enumerate(trials) if t.get("touch_budget") == budget]
        for mug, task in cells:
            idx = [i for i in at if trials[i]["mug"] == mug and trials[i]["task"] == task]
            lines.append(row(label, short_mug_label(mug), task, idx))
        for task in sorted({t for _, t in cells}):
            lines.append(row(label, "all", task, [i for i in at if trials[i]["task"] == task]))
        lines.append("-" * len(head))
        lines.append(row(label, "all", "both", at))
        for fb in sorted({b for i, b in enumerate(bins) if i in at and b}, key=_bin_order):
            lines.append(row(label, f"friction {fb}", "both", [i for i in at if bins[i] == fb]))
        lines.append("-" * len(head))
        lines.extend(paired_lines(results, at, label))
    return "\n".join(lines)


def mcnemar_p(wins: int, losses: int) -> float:
    """Two-sided exact McNemar p-value of ``wins`` against ``losses`` (the discordant pairs of
    two planners on the same trials): the binomial test of ``wins`` of ``wins + losses`` at 1/2."""
    n = wins + losses
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(wins, losses) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def paired_lines(results: Results, idx: Sequence[int], label: str = "") -> list[str]:
    """Each pair of planners on the same trials ``idx`` (both ran): the trials the first
    succeeded and the second failed (wins), the reverse (losses), and the exact McNemar p-value.
    Paired trials share mug, yaw, friction and mass, so this tells whether the choice matters
    where the two Wilson intervals of the rates still overlap."""
    names = list(results)
    lines = []
    for a, name_a in enumerate(names):
        for name_b in names[a + 1 :]:
            both = [
                i for i in idx if results[name_a][i] is not None and results[name_b][i] is not None
            ]
            wins = sum(results[name_a][i]["success"] and not results[name_b][i]["success"]
                       for i in both)  # fmt: skip
            losses = sum(results[name_b][i]["success"] and not results[name_a][i]["success"]
                         for i in both)  # fmt: skip
            lines.append(
                f"{label:12s} paired: {name_a} vs {name_b} on {len(both)} trials: {wins} wins, "
                f"{losses} losses (exact McNemar p = {mcnemar_p(wins, losses):.2g})"
            )
    return lines


def perception_table(trials: list[dict[str, Any]], results: Results) -> str:
    """Median and worst dimension (mm) and handle-angle (deg) errors per touch budget.

    Perception does not depend on the planner, so the first planner's trials are used.
    """
    res = next(iter(results.values()))
    lines = []
    for budget in sorted(
        {t.get("touch_budget") for t in trials if t.get("touch_budget") is not None}
    ):
        rows = [
            r for t, r in zip(trials, res)
            if r is not None and t.get("touch_budget") == budget and "dims_error_mm" in r
        ]  # fmt: skip
        if not rows:
            continue
        dims = np.abs(np.array([r["dims_error_mm"] for r in rows], dtype=float))
        ang = np.array([r["handle_angle_error_deg"] for r in rows], dtype=float)
        lines.append(
            f"{budget_label(budget):12s} n={len(rows):3d}  dims error (L, W, H) median "
            f"{np.round(np.median(dims, axis=0), 1).tolist()} mm, worst "
            f"{np.round(dims.max(axis=0), 1).tolist()} mm; handle angle median "
            f"{np.median(ang):.1f} deg, worst {ang.max():.1f} deg"
        )
    return "\n".join(lines)


def _counts(succ: list[bool]) -> dict[str, Any]:
    k, n = int(np.sum(succ)), len(succ)
    return {"successes": k, "trials": n, "wilson95": wilson_interval(k, n)}


def summary_json(trials: list[dict[str, Any]], results: Results) -> dict[str, Any]:
    """Success counts with Wilson intervals per planner and perception: overall, per task, per
    friction bin (both tasks) and per mug x task."""
    out: dict[str, Any] = {}
    budgets = _budgets(trials)
    bins = _trial_bins(trials, results)
    for name, res in results.items():
        per: dict[str, Any] = {}
        for budget in budgets:
            at = [i for i, t in enumerate(trials) if t.get("touch_budget") == budget]
            pairs = [(trials[i], res[i]) for i in at]
            cells: dict[str, Any] = {}
            for mug, task in sorted({(str(t["mug"]), t["task"]) for t, _ in pairs}):
                cells[f"{mug}|{task}"] = _counts(
                    [
                        r["success"]
                        for t, r in pairs
                        if r is not None and (str(t["mug"]), t["task"]) == (mug, task)
                    ]
                )
            total = _counts([r["success"] for _, r in pairs if r is not None])
            tasks = {
                task: _counts([r["success"] for t, r in pairs if r and t["task"] == task])
                for task in sorted({t["task"] for t, _ in pairs})
            }
            friction = {
                fb: _counts([res[i]["success"] for i in at if bins[i] == fb and res[i] is not None])
                for fb in sorted({bins[i] for i in at if bins[i]}, key=_bin_order)
            }
            per[budget_label(budget)] = {
                "successes": total["successes"],
                "trials": total["trials"],
                "not_run_or_failed": sum(r is None for _, r in pairs),
                "wilson95": total["wilson95"],
                "tasks": tasks,
                "friction_bins": friction,
                "cells": cells,
            }
        out[name] = per if len(per) > 1 else next(iter(per.values()))
    return out


def attempts_lines(results: Results) -> list[str]:
    """For each planner that tries several grasps per trial (the oracle): the grasps executed."""
    lines = []
    for name, res in results.items():
        done = [r for r in res if r is not None]
        if done and "attempts" in done[0]:
            att = np.array([r["attempts"] for r in done])
            lines.append(f"{name}: {att.sum()} grasps executed, {att.mean():.1f} per trial")
    return lines
