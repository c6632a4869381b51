"""Figures of an evaluation: success vs touch budget, rendered successes and failures, and the SOM
planner's grasps on the novel mugs."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from policies.grasping import CodebookOracle, CodebookPlanner, GraspPlanner, handle_direction
from policies.som import GraspCodebook
from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.grasp_records import preferred_approach
from tactile_envs.io import atomic_savefig
from tactile_envs.objects import NOVEL_MUGS, grasp_mug
from tactile_envs.sim.mug_presentation import mug_yaw, presentation_range

from . import engine
from .reports import Results, short_mug_label
from .trials import wilson_interval

__all__ = ["budget_figure", "grasp_figure", "outcome_figure"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_savefig(fig, path, dpi=90)
    _pyplot().close(fig)


def budget_figure(trials: list[dict[str, Any]], results: Results, path: Path) -> None:
    """PNG: success rate (95% Wilson CI) vs touch budget per planner and task."""
    plt = _pyplot()
    budgets = sorted({t["touch_budget"] for t in trials if t.get("touch_budget") is not None})
    tasks = sorted({t["task"] for t in trials})
    fig, axes = plt.subplots(1, len(tasks) + 1, figsize=(4.2 * (len(tasks) + 1), 3.6), sharey=True)
    for ax, task in zip(axes, [*tasks, None]):
        for name, res in results.items():
            rate, lo, hi = [], [], []
            for b in budgets:
                succ = [
                    r["success"] for t, r in zip(trials, res)
                    if r is not None and t.get("touch_budget") == b
                    and (task is None or t["task"] == task)
                ]  # fmt: skip
                k, n = int(np.sum(succ)), len(succ)
                ci = wilson_interval(k, n)
                rate.append(k / max(n, 1))
                lo.append(rate[-1] - ci[0])
                hi.append(ci[1] - rate[-1])
            ax.errorbar(budgets, rate, yerr=[lo, hi], marker="o", capsize=3, label=name)
        ax.set_title(task or "both tasks")
        ax.set_xlabel("touch budget")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate (95% Wilson CI)")
    axes[-1].legend(fontsize=8)
    fig.suptitle("Grasp success with tactile perception vs touches")
    fig.tight_layout()
    _save(fig, path)


def outcome_figure(
    trials: list[dict[str, Any]],
    results: Results,
    planners: dict[str, GraspPlanner],
    env_kwargs: dict[str, Any],
    path: Path,
) -> list[str]:
    """PNG: one success and one failure per task of the first planner, re-run and rendered.

    Each shown trial is executed again in this process (deterministic: the same outcome as in the
    evaluation, which is checked) and rendered in its held state.
    """
    plt = _pyplot()
    name = next(n for n, p in planners.items() if not isinstance(p, CodebookOracle))
    picks: list[tuple[int, str]] = []
    for task in sorted({t["task"] for t in trials}):
        for want in (True, False):
            for i, (t, r) in enumerate(zip(trials, results[name])):
                if r is not None and t["task"] == task and r["success"] == want:
                    picks.append((i, "success" if want else "failure"))
                    break
    if not picks:
        return []
    engine._init_worker({**env_kwargs, "render_mode": "rgb_array"}, {name: planners[name]})
    fig, axes = plt.subplots(1, len(picks), figsize=(4.0 * len(picks), 3.4), squeeze=False)
    notes = []
    try:
        for ax, (i, verdict) in zip(axes[0], picks):
            tr = trials[i]
            r = engine._run_planned_trial(((name, i, tr), None))
            env = engine._env(tr.get("touch_budget"))
            ax.imshow(env.render())
            ax.set_axis_off()
            why = "" if r["success"] else (
                " (not lifted)" if not r["lifted"] else " (task rule)" if not r["task_ok"]
                else " (pushed out)"
            )  # fmt: skip
            ax.set_title(f"{tr['task']}: {verdict}{why}\n{short_mug_label(tr['mug'])}", fontsize=9)
            same = r["success"] == results[name][i]["success"]
            notes.append(f"{tr['task']} {verdict}: trial {i} ({tr['mug']}), rerun agrees: {same}")
    finally:
        for env in engine._ENVS.values():
            env.close()
        engine._ENVS.clear()
    fig.suptitle(f"{name} grasps: one success and one failure per task")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.9))
    _save(fig, path)
    return notes


def grasp_figure(
    codebook: GraspCodebook, path: Path, seed: int, env_kwargs: dict, adapt_grasps: bool = True
) -> list[str]:
    """Render the SOM's grasp of every novel mug x task (thesis Figs. 4.19-4.21) to a PNG grid."""
    plt = _pyplot()
    import mujoco

    from tactile_envs.sim.grasp import execute_grasp
    from tactile_envs.sim.grasp_scene import build_grasp_scene

    som = CodebookPlanner(codebook, "som", adapt_grasps)
    cfg = TaskGraspEnv(action_type="raw", **env_kwargs).grasp_config
    fig, axes = plt.subplots(len(NOVEL_MUGS), 2, figsize=(9, 3.4 * len(NOVEL_MUGS)))
    notes = []
    rng = np.random.default_rng(seed)
    arm = env_kwargs.get("arm", "wam")
    azimuths = presentation_range(arm, env_kwargs.get("handle_azimuth_range", "auto"))
    for i, mug in enumerate(NOVEL_MUGS):
        obj = grasp_mug(mug)
        scene = build_grasp_scene(obj, arm=arm)
        for j, task in enumerate(("delivery", "transportation")):
            yaw = mug_yaw(float(rng.uniform(-math.pi, math.pi)), obj.handle_direction, azimuths)
            tr = {"mug": mug, "task": task, "yaw": yaw}
            rec = som.plan_trial(tr)
            approach = preferred_approach(task, handle_direction(mug, yaw))
            cam = mujoco.MjvCamera()
            cam.distance = 0.42
            cam.azimuth = math.degrees(math.atan2(approach[1], approach[0])) + 115.0
            cam.elevation = -18.0 if task == "delivery" else -32.0
            out = execute_grasp(scene, rec, task, yaw=yaw, config=cfg)
            # execute_grasp leaves the held state (before the disturbances): view it from the side
            cam.lookat[:] = scene.object_centre()
            ax = axes[i, j]
            ax.imshow(scene.render(560, 420, camera=cam))
            ax.set_axis_off()
            label = mug.replace("mug_", "").capitalize()
            verdict = "success" if out.success else "failed"
            ax.set_title(f"{label}: {task} ({verdict})", fontsize=10)
            notes.append(f"{mug} {task}: {verdict}")
        scene.close()
    fig.suptitle("SOM codebook grasps on the novel mugs (cf. thesis Figs. 4.19-4.21)")
    fig.tight_layout()
    _save(fig, path)
    return notes
