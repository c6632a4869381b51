"""Running a policy for one exploration episode and recording the error after every touch."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .exploration import (
    GreedyOracle,
    MaxVariance,
    MultiFidelity,
    MutualInformation,
    Policy,
    RandomTouch,
)
from .lookahead import PosteriorLookahead

__all__ = ["POLICIES", "make_policy", "run_episode"]

#: Policy names accepted by :func:`make_policy` and the command-line scripts.
POLICIES: dict[str, type[Policy]] = {
    "multi_fidelity": MultiFidelity,
    "mutual_information": MutualInformation,
    "max_variance": MaxVariance,
    "random": RandomTouch,
    "greedy_oracle": GreedyOracle,
    "posterior_lookahead": PosteriorLookahead,
}

RECORD_KEYS = (
    "hausdorff",
    "hausdorff_norm",
    "featured_hausdorff",
    "featured_hausdorff_norm",
    "chamfer",
    "chamfer_norm",
    "fscore",
    "iou",
    "nu",
    "alpha",
)


def make_policy(name: str, env: Any, seed: int | None = None, **kwargs: Any) -> Policy:
    """A policy by name (see :data:`POLICIES`) matching ``env``'s action space.

    ``"learned:PATH"`` loads a saved stable-baselines3 model (:mod:`policies.learned`).
    ``"NAME:key=value,..."`` passes keyword arguments to the policy (numbers, ``None``, ``True``
    or ``False``), e.g. ``"posterior_lookahead:n_samples=4"``; the whole string stays the
    policy's label in results.
    """
    if name.startswith("learned:"):
        from .learned import LearnedPolicy

        return LearnedPolicy.load(name.split(":", 1)[1], env=env, **kwargs)
    base, _, spec = name.partition(":")
    if base not in POLICIES:
        raise ValueError(
            f"unknown policy {name!r}; known: {sorted(POLICIES)} (each may take "
            "':key=value,...') or 'learned:PATH'"
        )
    options = _policy_options(name, spec) if spec else {}
    try:
        return POLICIES[base].for_env(env, seed=seed, **options, **kwargs)
    except TypeError as exc:
        raise ValueError(f"policy {name!r}: {exc}") from exc


def _policy_options(name: str, spec: str) -> dict[str, Any]:
    """``"a=1,b=0.5,c=None"`` -> ``{"a": 1, "b": 0.5, "c": None}``."""
    words = {"None": None, "True": True, "False": False}
    out: dict[str, Any] = {}
    for item in spec.split(","):
        key, eq, text = (part.strip() for part in item.partition("="))
        if not eq or not key.isidentifier():
            raise ValueError(f"policy {name!r}: options must be key=value,..., got {item!r}")
        if text in words:
            out[key] = words[text]
            continue
        try:
            out[key] = int(text)
        except ValueError:
            try:
                out[key] = float(text)
            except ValueError:
                raise ValueError(
                    f"policy {name!r}: the value of {key!r} must be a number, None, True or "
                    f"False, got {text!r}"
                ) from None
    return out


def run_episode(
    env: Any,
    policy: Policy,
    *,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    on_step: Callable[[int, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """One episode of ``policy`` on ``env``: metrics after the initial touches and each step.

    Each row has ``step`` (touches taken by the policy), ``n_contacts`` and the keys of
    :data:`RECORD_KEYS` from the env's ``info``, plus ``miss`` and the contact point.
    """
    policy.reset(seed)
    obs, info = env.reset(seed=seed, options=options)
    rows = [_row(0, info)]
    terminated = truncated = False
    step = 0
    while not (terminated or truncated):
        action = policy.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        step += 1
        row = _row(step, info)
        row["reward"] = float(reward)
        rows.append(row)
        if on_step is not None:
            on_step(step, info)
    return rows


def _row(step: int, info: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"step": step, "n_contacts": int(info["n_touches"])}
    for k in RECORD_KEYS:
        if k in info:
            row[k] = float(info[k])
    if "contact_point" in info:
        p = np.asarray(info["contact_point"], dtype=float)
        row.update(miss=bool(info["miss"]), cx=p[0], cy=p[1], cz=p[2])
    return row
