"""Gymnasium wrappers for training: reward scaling and a guard against unexecutable touches.

Both are plain ``gym.Wrapper`` classes, so rl-zoo3 hyperparameter files name them by module path
(``env_wrapper``), as in ``scripts/configs/ppo.yml``::

    env_wrapper:
      - tactile_envs.wrappers.EndOnTouchError
      - tactile_envs.wrappers.ScaleReward: {scale: 100.0}

Both forward ``action_masks()`` (sb3-contrib's ``MaskablePPO`` calls it through the wrappers).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["EndOnTouchError", "ScaleReward", "check_reward_clip", "check_reward_scale"]


def check_reward_scale(value: Any, name: str = "scale") -> float:
    """A reward scale: a finite number > 0 (else ``ValueError`` naming ``name``)."""
    scale = float(value)
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return scale


def check_reward_clip(value: Any, name: str = "clip") -> float | None:
    """A reward clip: None (no clip) or a finite number > 0 (else ``ValueError``)."""
    if value is None:
        return None
    clip = float(value)
    if not np.isfinite(clip) or clip <= 0:
        raise ValueError(f"{name} must be None or a finite number > 0, got {value!r}")
    return clip


class ScaleReward(gym.RewardWrapper):
    """Multiply the reward by a constant (the error decrease per touch is ~1e-3), after clipping
    it to ``[-clip, clip]`` when ``clip`` is given (in the env's own units).

    Why clip, for training: ``TactileExploration``'s reward counts an estimate with no surface
    as an error of one bounding-box diagonal, so on the rare touch that makes the estimate lose
    (or regain) its surface the reward jumps by about 0.8 (2 of 3,000 random steps on
    ``suite:train``, where the median magnitude is 1e-4 and the 99th percentile 0.014). Scaled,
    such a step is worth hundreds of ordinary ones and dominates PPO's value loss; a clip of
    0.05 leaves every other step as it is.
    """

    def __init__(self, env: gym.Env, scale: float = 1.0, clip: float | None = None) -> None:
        super().__init__(env)
        self.scale = check_reward_scale(scale, "ScaleReward: scale")
        self.clip = check_reward_clip(clip, "ScaleReward: clip")

    def reward(self, reward: float) -> float:
        r = float(reward)
        if self.clip is not None:
            r = min(max(r, -self.clip), self.clip)
        return r * self.scale

    def action_masks(self) -> np.ndarray:
        return np.asarray(self.env.unwrapped.action_masks(), dtype=bool)


class EndOnTouchError(gym.Wrapper):
    """End the episode (truncated) when the env raises on an unexecutable approach line.

    A guard for training only: ``TactileExploration-v0`` raises ``ValueError("need 0 < standoff
    < max_travel ...")`` when a candidate lies on the far boundary of the region of interest
    (zero travel left beyond the target). Such a step changes no state, so the episode is cut
    there (``info["touch_error"]``) instead of killing a long training run. Any other exception
    propagates. ``self.errors`` counts the cut episodes.
    """

    _MESSAGE = "need 0 < standoff < max_travel"

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.errors = 0
        self._last_obs: Any = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        try:
            obs, reward, terminated, truncated, info = self.env.step(action)
        except ValueError as e:
            if self._MESSAGE not in str(e):
                raise
            self.errors += 1
            return self._last_obs, 0.0, False, True, {"touch_error": str(e)}
        self._last_obs = obs
        return obs, reward, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        return np.asarray(self.env.unwrapped.action_masks(), dtype=bool)
