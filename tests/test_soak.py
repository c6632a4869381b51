"""Memory stays bounded over many episodes (scene and object caches are capped).

The short versions run with the other tests; the long soak (100 procedural TaskGrasp episodes and
200 exploration episodes) is marked ``soak`` and deselected by default: ``pytest -m soak``. Each
measurement runs in a fresh interpreter, so the heap the rest of the test session left behind
(torch models, other envs) adds no allocator noise to the growth it reads.
"""

from __future__ import annotations

import gc
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tactile_envs.sim.grasp import GraspConfig

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")

FAST = GraspConfig(approach_time=0.2, close_time_max=0.8, lift_time=0.3, hold_time=0.3)
OBJECTS = ("sphere", "ellipsoid", "rounded_box", "cylinder", "torus", "duck", "teapot")
SHORT_OBJECTS = OBJECTS[:4]


def rss_mb() -> float:
    gc.collect()
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def in_fresh_process(growth, *args, **kwargs) -> Any:
    """``growth(*args, **kwargs)`` (RSS readings in MB, JSON) run in a new Python process."""
    code = (
        f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
        f"import {Path(__file__).stem} as m; "
        f"print(json.dumps(m.{growth.__name__}(*{args!r}, **{kwargs!r})))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=900, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def grasp_rss(episodes: int, warmup: int, cache: int) -> list[float]:
    """RSS (MB) after each procedural TaskGrasp episode from ``warmup`` on."""
    from tactile_envs.envs.task_grasp import TaskGraspEnv

    env = TaskGraspEnv(
        mugs="procedural", grasp_config=FAST, disturbance_scale=0.0, scene_cache_size=cache
    )
    series = []
    try:
        for i in range(episodes):
            env.reset(seed=i)  # a new procedural mug (and MuJoCo scene) every episode
            env.step(i % env.action_space.n)
            if i + 1 >= warmup:
                series.append(rss_mb())
            assert len(env._scenes) <= cache and len(env._objects) <= cache
        return series
    finally:
        env.close()


def grasp_growth(episodes: int, warmup: int, cache: int) -> tuple[float, float]:
    series = grasp_rss(episodes, warmup, cache)
    return series[0], series[-1]


def exploration_growth(
    episodes: int, warmup: int, cache: int, objects: tuple[str, ...] = OBJECTS
) -> tuple[float, float]:
    from tactile_envs.envs.tactile_exploration import TactileExplorationEnv

    env = TactileExplorationEnv(
        object="sphere", R=16, K=16, touch_budget=3, randomize_pose=True, scene_cache_size=cache
    )
    rng = np.random.default_rng(0)
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=i, options={"object": objects[i % len(objects)]})
            done = False
            while not done:
                valid = np.flatnonzero(obs["candidate_mask"])
                obs, _, term, trunc, _ = env.step(int(rng.choice(valid)))
                done = term or trunc
            if i + 1 == warmup:
                before = rss_mb()
        return before, rss_mb()
    finally:
        env.close()


def test_procedural_task_grasp_memory_is_bounded_short() -> None:
    # Unbounded caches grew ~11 MB per procedural episode; two cached scenes cap it. RSS rises
    # over the first ~6 episodes as the allocator warms up; after that single readings jump by
    # +-30 MB (measured), so the test fits the trend of 25 readings instead of comparing two.
    # Measured slope: -0.14 MB per episode with two cached scenes, 9.95 with 50 (unbounded here).
    series = np.asarray(in_fresh_process(grasp_rss, 32, warmup=8, cache=2))
    slope = float(np.polyfit(np.arange(len(series)), series, 1)[0])
    assert slope < 2.0, f"RSS grows {slope:.2f} MB per episode: {np.round(series).tolist()}"


def test_exploration_memory_is_bounded_short() -> None:
    # Four objects through a two-scene cache: every episode builds a scene and evicts one.
    before, after = in_fresh_process(
        exploration_growth, 16, warmup=8, cache=2, objects=SHORT_OBJECTS
    )
    assert after - before < 30.0, f"RSS {before:.0f} -> {after:.0f} MB over 8 episodes"


# Unbounded caches: ~11 MB per procedural TaskGrasp episode (~1 GB here). Bounded: flat, within
# +-50 MB of allocator noise.
@pytest.mark.slow
@pytest.mark.soak
@pytest.mark.parametrize(
    "what, growth, episodes, warmup, limit_mb",
    [
        ("TaskGrasp-v0 procedural", grasp_growth, 100, 12, 150.0),
        ("TactileExploration-v0 over 7 objects", exploration_growth, 200, 14, 100.0),
    ],
)
def test_memory_soak(what, growth, episodes, warmup, limit_mb) -> None:
    before, after = in_fresh_process(growth, episodes, warmup=warmup, cache=8)
    print(f"{what}, {episodes} episodes: RSS {before:.0f} -> {after:.0f} MB")
    assert after - before < limit_mb
