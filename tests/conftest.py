"""Shared pytest configuration: headless MuJoCo rendering and the optional shared meshes."""

from __future__ import annotations

import ctypes.util
import os
from pathlib import Path

# Headless rendering must be chosen before mujoco is imported anywhere: OSMesa when Debian's
# libosmesa6 is installed (CI installs it), else EGL (libegl1 + Mesa, present on most systems).
if "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "osmesa" if ctypes.util.find_library("OSMesa") else "egl"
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
