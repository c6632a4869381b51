"""The manifests of the shipped checkpoints (``assets/checkpoints``), read for the tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from policies.learned import read_manifest


def shipped_manifest(checkpoint: Path) -> dict:
    """The manifest beside ``checkpoint``; fails the test when there is none."""
    data = read_manifest(checkpoint)
    assert data is not None, f"no manifest beside {checkpoint}"
    return data


def manifest_fixture(checkpoint: Path):
    """A module-scoped fixture ``manifest``: :func:`shipped_manifest` of ``checkpoint``."""

    @pytest.fixture(scope="module", name="manifest")
    def _manifest() -> dict:
        return shipped_manifest(checkpoint)

    return _manifest
