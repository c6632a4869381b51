"""Locating packaged assets in editable and non-editable installs."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def assets_dir() -> Path:
    """Directory of the packaged MJCF assets (``assets/`` in the source tree)."""
    try:
        path = Path(str(resources.files("tactile_envs.assets")))
        if path.is_dir():
            return path
    except ModuleNotFoundError:
        pass
    path = Path(__file__).resolve().parent.parent / "assets"
    if not path.is_dir():
        raise FileNotFoundError(f"tactile_envs assets not found (looked in {path})")
    return path
