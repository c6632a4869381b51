"""Behaviour kept: the exploration episode reproduces a recorded digest, on any x86-64 machine.

``tests/data/trajectory_digest.json`` holds, for three seeded policies on the duck (ray touches),
per step the action, reward, metrics and summaries of every observation array (sum, L1 and L2
norms, extremes, fixed cells). :func:`_trajectory_digest.compare` checks them to tolerances
derived from the float32 rounding of the grid (the module's docstring states them), not bit for
bit: another CPU, BLAS kernel or NumPy build changes the last bits of the grid, not the episode.
A real change of the episode, one touch 1 mm off, must still fail. Regenerate the digest with
``python tests/_trajectory_digest.py --write`` when a change of behaviour is intended.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from _trajectory_digest import CASES, compare, load, record

from tactile_envs.exploration import ExplorationTask

pytestmark = pytest.mark.determinism

#: The perturbation a digest must notice: one contact point moved 1 mm along its approach.
SHIFT_M = 1e-3


@pytest.fixture(scope="module")
def before() -> dict:
    return load()


def test_trajectory_digest_is_reproduced(before: dict) -> None:
    mismatches = compare(before, record())
    assert not mismatches, "\n".join(mismatches[:20])


def test_one_touch_moved_by_a_millimetre_breaks_the_digest(
    before: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first contact of the first policy touch reaches 1 mm deeper: the comparison then
    reports that step (the touch's coordinates and the grid), and nothing before it."""
    apply = ExplorationTask.apply
    moved: list[int] = []  # the step whose contact was moved

    def apply_moved(self, line, result, *, count=True, rng=None):
        if count and not moved and result.status == "contact":
            moved.append(self.touches_taken + 1)
            direction = np.asarray(line.direction, dtype=np.float64)
            point = np.asarray(result.point, dtype=np.float64)
            point = point + SHIFT_M * direction / np.linalg.norm(direction)
            result = dataclasses.replace(result, point=point)
        return apply(self, line, result, count=count, rng=rng)

    monkeypatch.setattr(ExplorationTask, "apply", apply_moved)
    case = CASES[0]
    key = f"{case[0]}/{case[1]}/{case[2]}"
    now = record([case])
    assert moved == [1], "the first policy touch of the case was expected to make contact"
    mismatches = compare({key: before[key]}, now)
    assert mismatches, "a touch moved by 1 mm went unnoticed"
    steps = {int(found.group(1)) for m in mismatches if (found := re.search(r" step (\d+) ", m))}
    assert len(steps) > 0 and min(steps) == moved[0], mismatches[:5]  # earlier steps agree
    first = [m for m in mismatches if f" step {moved[0]} " in m]
    for name in ("touches", "mean", "variance"):
        assert any(f" obs {name} " in m for m in first), (name, first[:10])
    # the touch itself: its normalised coordinates moved by far more than the tolerance
    assert any(" obs touches l1:" in m for m in first), first[:10]
