"""Atomic file writing and versioned ``.npz`` files.

A crash or a full disk never leaves a half-written result file.

Everything the project writes (datasets, codebooks, checkpoints' manifests, CSV/JSON results,
PNGs, generated MJCF) goes through :func:`atomic_write`: the data is written to a temporary file in
the target folder, flushed and fsynced, then renamed over the target with ``os.replace`` (atomic on
POSIX and Windows). The final file gets the usual permissions (0666 minus the umask), not the
0600 of a temporary file.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "GRASP_CODEBOOK_KIND",
    "GRASP_CODEBOOK_VERSION",
    "atomic_save_npz",
    "atomic_write",
    "atomic_write_json",
    "atomic_write_text",
    "load_versioned_npz",
]

#: Kind and schema version of grasp-codebook files (written by ``policies.som.GraspCodebook``,
#: read by ``TaskGrasp-v0`` without importing ``policies``).
GRASP_CODEBOOK_KIND = "tactile_envs.grasp_codebook"
GRASP_CODEBOOK_VERSION = 1


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", **open_kwargs: Any) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on success rename it to ``path``.

    ``mode`` is ``"w"`` (text) or ``"wb"`` (binary). On any exception the temporary file is
    removed and ``path`` is left as it was. Parent folders are created.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **open_kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)


def atomic_write_json(path: str | os.PathLike[str], payload: Any, *, indent: int = 2) -> Path:
    """Write ``payload`` as JSON to ``path`` atomically (NumPy scalars and arrays converted)."""

    def default(o: Any) -> Any:
        if hasattr(o, "tolist"):
            return o.tolist()
        raise TypeError(f"{type(o).__name__} is not JSON serialisable")

    return atomic_write_text(path, json.dumps(payload, indent=indent, default=default) + "\n")


def atomic_save_npz(
    path: str | os.PathLike[str], header: dict, arrays: dict[str, np.ndarray]
) -> Path:
    """Write ``arrays`` plus a JSON ``header`` to ``path`` via a temp file and ``os.replace``."""
    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"file name must end in .npz, got {str(path)!r}")
    if "header" in arrays:
        raise ValueError("'header' is a reserved array name")
    with atomic_write(path, "wb") as fh:
        np.savez(fh, header=np.asarray(json.dumps(header, sort_keys=True)), **arrays)
    return path


def load_versioned_npz(
    path: str | os.PathLike[str],
    kind: str,
    version: int,
    required: tuple[str, ...],
    *,
    label: str | None = None,
) -> tuple[dict, dict[str, np.ndarray]]:
    """Load a file written by :func:`atomic_save_npz`, checking its kind, version and arrays.

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` naming the file and the
    problem for anything else (not an npz, no header, wrong kind or version, missing array).
    ``label`` is the kind's name in messages (default ``kind``).
    """
    path = Path(path)
    what = kind if label is None else label
    if not path.is_file():
        raise FileNotFoundError(f"{what} file not found: {str(path)!r}")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{str(path)!r} is not a readable {what} .npz file: {exc}") from None
    if "header" not in arrays:
        raise ValueError(f"{str(path)!r} has no 'header' entry: it is not a {what} file")
    try:
        header = json.loads(str(arrays.pop("header")))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r}: malformed header JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("kind") != kind:
        got = header.get("kind") if isinstance(header, dict) else header
        raise ValueError(f"{str(path)!r} is not a {what} file (it holds {got!r}, not {kind!r})")
    if header.get("schema_version") != version:
        raise ValueError(
            f"{str(path)!r} has schema_version {header.get('schema_version')!r}; "
            f"this code reads version {version}"
        )
    missing = [name for name in required if name not in arrays]
    if missing:
        raise ValueError(f"{str(path)!r} is missing array(s) {missing} of a {what} file")
    return header, arrays
