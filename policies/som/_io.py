"""Atomic, versioned ``.npz`` files with a JSON header, and loading with clear errors."""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np


def atomic_save_npz(
    path: str | os.PathLike[str], header: dict, arrays: dict[str, np.ndarray]
) -> Path:
    """Write ``arrays`` plus a JSON ``header`` to ``path`` via a temp file and ``os.replace``."""
    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"file name must end in .npz, got {str(path)!r}")
    if "header" in arrays:
        raise ValueError("'header' is a reserved array name")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, header=np.asarray(json.dumps(header, sort_keys=True)), **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def load_versioned_npz(
    path: str | os.PathLike[str],
    kind: str,
    version: int,
    required: tuple[str, ...],
) -> tuple[dict, dict[str, np.ndarray]]:
    """Load a file written by :func:`atomic_save_npz`, checking its kind, version and arrays.

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` naming the file and the
    problem for anything else (not an npz, no header, wrong kind or version, missing array).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{kind} file not found: {str(path)!r}")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{str(path)!r} is not a readable .npz {kind} file: {exc}") from None
    if "header" not in arrays:
        raise ValueError(f"{str(path)!r} has no 'header' entry; it is not a {kind} file")
    try:
        header = json.loads(str(arrays.pop("header")))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r}: malformed header JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("kind") != kind:
        got = header.get("kind") if isinstance(header, dict) else header
        raise ValueError(f"{str(path)!r} holds {got!r}, not a {kind!r} file")
    if header.get("schema_version") != version:
        raise ValueError(
            f"{str(path)!r} has schema_version {header.get('schema_version')!r}; "
            f"this code reads version {version}"
        )
    missing = [name for name in required if name not in arrays]
    if missing:
        raise ValueError(f"{str(path)!r} is missing array(s) {missing} of a {kind} file")
    return header, arrays
