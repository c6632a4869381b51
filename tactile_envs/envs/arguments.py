"""Checks of the envs' arguments, actions and render calls.

Each check raises ``ValueError`` naming the bad value and what is allowed, before any work.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

TOUCH_MODELS = ("ray", "physics")
REWARD_METRICS = ("chamfer_norm", "hausdorff_norm", "featured_hausdorff_norm", "chamfer")
#: Memory the posterior grids of one env may take before ``R`` is refused (bytes).
MEMORY_LIMIT = 8 * 2**30


def grid_memory(r: int, n_obs: int) -> int:
    """Bytes one episode's grids take: about 120 per grid point (mean, variance, grid
    coordinates, observation copies, marching-cubes scratch) plus the per-observation kernel
    factors (n R^2 floats)."""
    return 120 * r**3 + 8 * 4 * n_obs * (r * r + r)


def check_grid_memory(r: int, n_obs: int) -> None:
    """Refuse an ``R`` whose grids (:func:`grid_memory`) would not fit in :data:`MEMORY_LIMIT`."""
    need = grid_memory(r, n_obs)
    if need > MEMORY_LIMIT:
        max_r = int((MEMORY_LIMIT / 120) ** (1 / 3))
        raise ValueError(
            f"R={r} needs about {need / 2**30:.1f} GiB for the posterior grids ({r}^3 points); "
            f"the limit is {MEMORY_LIMIT / 2**30:.0f} GiB (R <= {max_r})"
        )


def discrete_action(action: Any, k: int) -> int:
    a = np.asarray(action)
    if a.size != 1 or not (
        np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)
    ):
        raise ValueError(f"candidate action must be one integer in [0, {k}), got {action!r}")
    v = a.reshape(()).item()
    if isinstance(v, float) and (not np.isfinite(v) or v != int(v)):
        raise ValueError(f"candidate action must be an integer in [0, {k}), got {action!r}")
    v = int(v)
    if not 0 <= v < k:
        raise ValueError(f"candidate action must be in [0, {k}), got {v}")
    return v


def point_action(action: Any) -> np.ndarray:
    """A point action: exactly 3 finite real numbers in [-1, 1] (shape (3,))."""
    a = np.asarray(action)
    real = np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)
    if a.shape != (3,) or not real or not np.all(np.isfinite(a)):
        raise ValueError(
            f"point action must be 3 finite real numbers of shape (3,), got {action!r} "
            f"(shape {a.shape}, dtype {a.dtype})"
        )
    a = a.astype(np.float64)
    if np.any(np.abs(a) > 1.0 + 1e-6):
        raise ValueError(f"point action must lie in [-1, 1]^3, got {a.tolist()}")
    return a


def can_render(render_mode: str | None, started: bool) -> bool:
    """Whether ``render()`` should draw: False (with Gymnasium's warning) without a render mode;
    ``RuntimeError`` before the first ``reset``."""
    if render_mode is None:
        gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
        return False
    if not started:
        raise RuntimeError("call reset() before render()")
    return True
