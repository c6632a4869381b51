"""Shared pytest configuration: headless MuJoCo rendering and the optional benchmark meshes."""

from __future__ import annotations

import ctypes.util
import os
from pathlib import Path

# Headless rendering must be chosen before mujoco is imported anywhere. MUJOCO_GL decides
# (.ci/run runs the suite under egl, the package's default, and the `render` tests again under
# osmesa); unset, OSMesa when Debian's libosmesa6 is installed, else EGL (libegl1 + Mesa).
if "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "osmesa" if ctypes.util.find_library("OSMesa") else "egl"
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import pytest

from tactile_envs.objects.benchmark import benchmark_mesh_dir

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def shared_meshes() -> Path:
    """The real benchmark meshes (``TACTILE_ENVS_MESHES``); tests using them skip when absent."""
    folder = benchmark_mesh_dir()
    if folder is None:
        pytest.skip("benchmark meshes not found (set TACTILE_ENVS_MESHES to their folder)")
    return folder


@pytest.fixture(scope="session")
def grasp_dataset():
    """``grasp_dataset(seed, n)``: the synthetic grasp dataset (n records per mug and task),
    built once per (seed, n) for the whole session."""
    import functools

    import numpy as np

    from policies.som import synthetic_grasp_dataset

    @functools.cache
    def make(seed: int, n: int):
        return synthetic_grasp_dataset(np.random.default_rng(seed), n)

    return make


@pytest.fixture(scope="session")
def codebook():
    """The shipped multi-step SOM codebook (``assets/grasps/codebook.npz``)."""
    from policies.som import GraspCodebook
    from tactile_envs._paths import assets_dir

    return GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
