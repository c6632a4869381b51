"""Scripted baseline of ``TouchThenGrasp-v0``: ``N`` touches of an exploration policy, then grasp.

:func:`touch_then_grasp_episode` runs one episode: after the env's initial touches, ``n_touches``
touches chosen by ``policy`` (default :class:`~policies.MultiFidelity`, the thesis's sampler, on
the env's K candidates) and then the grasp action (the env's codebook query for the estimate). An
``N`` at or above the env's touch budget ends with the env's forced grasp.
"""

from __future__ import annotations

from typing import Any

from tactile_envs.validation import positive_int

from .exploration import MultiFidelity, Policy

__all__ = ["touch_then_grasp_episode"]


def touch_then_grasp_episode(
    env: Any,
    n_touches: int,
    policy: Policy | None = None,
    *,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One episode of ``env`` (a ``TouchThenGrasp-v0``): ``n_touches`` policy touches, the grasp.

    Returns the final step's info plus ``return`` (the episode's summed reward) and
    ``policy_touches`` (touches the policy made).
    """
    n = positive_int(n_touches, "n_touches", minimum=0)
    base = env.unwrapped
    policy = MultiFidelity() if policy is None else policy
    obs, info = env.reset(seed=seed, options=options)
    total, made, done = 0.0, 0, False
    while not done:
        if made < n:
            action = policy(base.perception.task)
            made += 1
        else:
            action = base.K  # grasp
        obs, reward, done, truncated, info = env.step(action)
        total += float(reward)
        done = bool(done or truncated)
    return {**info, "return": total, "policy_touches": made}
