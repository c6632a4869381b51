"""Behaviour kept: the exploration episode reproduces a digest recorded before a refactor.

``tests/data/trajectory_digest.json`` holds, for three seeded policies on the duck (ray touches),
per step the action, reward, metrics and sums of every observation array, recorded when the whole
episode still lived inside the env class. Moving it into :class:`ExplorationTask` must not change
any of them (beyond float rounding).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _trajectory_digest import DIGEST_PATH, record


@pytest.fixture(scope="module")
def now() -> dict:
    return record()


def test_trajectory_digest_is_reproduced(now: dict) -> None:
    before = json.loads(DIGEST_PATH.read_text())
    assert now.keys() == before.keys()
    for case, rows in before.items():
        assert len(now[case]) == len(rows), case
        for step, (a, b) in enumerate(zip(rows, now[case], strict=True)):
            for key, value in a.items():
                where = f"{case} step {step} {key}"
                if key == "obs":
                    for name, summary in value.items():
                        np.testing.assert_allclose(
                            b["obs"][name], summary, rtol=1e-5, atol=1e-6, err_msg=f"{where} {name}"
                        )
                elif isinstance(value, bool):
                    assert b[key] == value, where
                else:
                    np.testing.assert_allclose(b[key], value, rtol=1e-6, atol=1e-9, err_msg=where)
