"""Shared pytest configuration: headless MuJoCo rendering and the optional shared meshes."""

from __future__ import annotations

import os
from pathlib import Path

# Headless rendering must be chosen before mujoco is imported anywhere.
os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
SHARED_MESHES = REPO_ROOT.parent / "shared" / "data" / "meshes"


@pytest.fixture(scope="session")
def shared_meshes() -> Path:
    """The real test meshes beside the checkout; tests using them skip when absent."""
    if not SHARED_MESHES.is_dir():
        pytest.skip(f"shared meshes not found at {SHARED_MESHES}")
    return SHARED_MESHES
