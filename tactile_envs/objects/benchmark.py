"""Where the real benchmark meshes are (the Stanford bunny, Spot, the armadillo, the Utah teapot).

They are not shipped with the package (their licences are their own). Point the environment
variable ``TACTILE_ENVS_MESHES`` at a folder holding ``bunny.obj``, ``spot.obj``,
``armadillo.obj`` and ``teapot.obj`` (any subset); without it, a ``shared/data/meshes`` folder
beside the source checkout (the working directory, or the package's own checkout for an editable
install) is used when present (the project's CI layout). The meshes of these
repositories are y-up: load them with ``up_axis="y"``.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["BENCHMARK_MESHES", "benchmark_mesh", "benchmark_mesh_dir"]

#: File stem -> what the mesh is.
BENCHMARK_MESHES: dict[str, str] = {
    "bunny": "the Stanford bunny",
    "spot": "Spot (Keenan Crane's cow)",
    "armadillo": "the Stanford armadillo",
    "teapot": "the Utah teapot",
}

_CHECKOUT = Path(__file__).resolve().parents[2]


def benchmark_mesh_dir() -> Path | None:
    """The folder of the benchmark meshes, or None when there is none."""
    env = os.environ.get("TACTILE_ENVS_MESHES")
    if env:
        path = Path(env).expanduser()
        if not path.is_dir():
            raise ValueError(f"TACTILE_ENVS_MESHES={env!r} is not a folder")
        return path
    # A source checkout: the working directory (tests and scripts run from the checkout root)
    # or, for an editable install, the package's own checkout.
    for checkout in (Path.cwd(), _CHECKOUT):
        path = checkout.parent / "shared" / "data" / "meshes"
        if path.is_dir():
            return path
    return None


def benchmark_mesh(name: str) -> Path | None:
    """Path of benchmark mesh ``name`` (a key of :data:`BENCHMARK_MESHES`), None if absent."""
    if name not in BENCHMARK_MESHES:
        raise ValueError(f"unknown benchmark mesh {name!r}; known: {sorted(BENCHMARK_MESHES)}")
    folder = benchmark_mesh_dir()
    path = None if folder is None else folder / f"{name}.obj"
    return path if path is not None and path.is_file() else None
