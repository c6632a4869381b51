"""Picking mugs of the procedural family suite (tactile_envs.objects.mug_families) for tests."""

from __future__ import annotations

from tactile_envs.objects import mug_families as F


def first_family_mug(profile: str, handle: str | None = None) -> int:
    """Id of the first suite mug with ``profile`` and (if given) ``handle`` shape."""
    for i in F.mug_suite_ids("all"):
        p = F.family_mug_parameters(i)
        if p["profile"] == profile and (handle is None or p["handle"] == handle):
            return i
    raise AssertionError((profile, handle))
