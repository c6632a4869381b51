"""The manifest beside a trained model, written with the model as one verified pair.

``OUT/NAME.zip`` is a copy of the model rl-zoo3 saved, ``OUT/NAME.json`` its manifest: the
command, the rl-zoo3 command it ran, seed, hyperparameters as rl-zoo3 used them, package
versions, wall time, timesteps, ``init_from`` (the parent and its lineage), the model's SHA-256
(``model_sha256``, checked by :func:`policies.learned.LearnedPolicy.load`) and ``final_eval``
(null until the final evaluation has finished). :func:`tactile_envs.io.atomic_save_pair` writes
both so that a kill at any moment leaves the old pair or the new one.
"""

from __future__ import annotations

import json
import platform
import shutil
import zipfile
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import IO, Any

from tactile_envs.io import atomic_save_pair

__all__ = ["FORMAT", "FORMAT_VERSION", "jsonable", "model_timesteps", "versions", "write_pair"]

FORMAT = "tactile-envs/sb3-model"
#: 2: trained through rl-zoo3 (``trainer``, ``zoo_command``, ``zoo_log_path``, ``conf_file``).
FORMAT_VERSION = 2


def jsonable(v: Any) -> Any:
    """``v`` with mappings, sequences and scalars kept and anything else as its ``repr``."""
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [jsonable(x) for x in v]
    if isinstance(v, str | int | float | bool) or v is None:
        return v
    return repr(v)


def versions() -> dict[str, str]:
    """Python and the versions of the packages that shape a trained model."""
    out = {"python": platform.python_version()}
    for pkg in (
        "tactile-envs",
        "rl_zoo3",
        "stable-baselines3",
        "sb3-contrib",
        "torch",
        "gymnasium",
        "numpy",
        "mujoco",
    ):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def model_timesteps(path: str | Path) -> int:
    """``num_timesteps`` stored in a stable-baselines3 model file."""
    with zipfile.ZipFile(path) as zf:
        return int(json.loads(zf.read("data").decode()).get("num_timesteps", 0))


def write_pair(
    source_model: str | Path, manifest: dict[str, Any], model_path: str | Path
) -> dict[str, Any]:
    """Copy ``source_model`` to ``model_path`` with ``manifest`` beside it (one atomic pair).

    Returns the manifest as written (with ``model_file``, ``model_sha256``, ``model_bytes``).
    """
    model_path = Path(model_path)
    model_path.parent.mkdir(parents=True, exist_ok=True)

    def copy(fh: IO[bytes]) -> None:
        with open(source_model, "rb") as src:
            shutil.copyfileobj(src, fh)

    return atomic_save_pair(
        model_path,
        copy,
        {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            **manifest,
            "versions": versions(),
        },
    )
