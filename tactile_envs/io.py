"""Atomic file writing, model/manifest pairs and versioned ``.npz`` files.

A crash, a kill or a full disk never leaves a half-written file.

Single files
    Everything the project writes (datasets, codebooks, CSV/JSON results, figures, generated MJCF)
    goes through :func:`atomic_write` (or its helpers :func:`atomic_write_text`,
    :func:`atomic_write_json`, :func:`atomic_save_npz`, :func:`atomic_savefig`): the data is
    written to a hidden temporary file ``.NAME.<random>.tmp`` in the target folder, flushed and
    fsynced, then renamed over the target with ``os.replace`` (atomic on POSIX and Windows). On any
    exception the temporary file is removed and the target is left as it was. The final file gets
    the usual permissions (0666 minus the umask), not the 0600 of a temporary file.

Model + manifest pairs (:func:`atomic_save_pair`, :func:`read_pair_manifest`)
    A trained model ``NAME.zip`` and its manifest ``NAME.json`` (which records the model's
    ``model_sha256``) must always be read as one consistent pair, though no single rename can
    replace two files. The protocol makes the model's rename the one commit point:

    1. the model is written to a temporary file and fsynced, and its SHA-256 is computed;
    2. the new manifest (holding that SHA-256) is written atomically to a *pending* name
       ``.NAME.json.<sha256[:16]>.pending`` beside it; the old pair is untouched;
    3. the temporary model is renamed over ``NAME.zip``: **the commit**;
    4. the pending manifest is renamed over ``NAME.json`` (the folder is fsynced after 3 and 4).

    A kill before step 3 leaves the old pair (plus, at worst, hidden temporary files and a pending
    manifest that matches no model and is ignored; the next save of ``NAME`` removes them). A kill
    between steps 3 and 4 leaves the new model with the old ``NAME.json`` and the new pending
    manifest: :func:`read_pair_manifest` hashes the model, sees that ``NAME.json`` does not match,
    and takes the pending manifest whose SHA-256 does, so a reader always gets the new pair. After
    step 4 the new pair is in place under its usual names. A manifest alone can be rewritten with
    :func:`atomic_write_json` as long as the model (and so ``model_sha256``) is unchanged.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
import warnings
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "GRASP_CODEBOOK_KIND",
    "GRASP_CODEBOOK_VERSION",
    "atomic_save_npz",
    "atomic_save_pair",
    "atomic_savefig",
    "atomic_write",
    "atomic_write_json",
    "atomic_write_text",
    "load_versioned_npz",
    "read_json",
    "read_pair_manifest",
    "sha256_file",
]

#: Kind and schema version of grasp-codebook files (written by ``policies.som.GraspCodebook``,
#: read by ``TaskGrasp-v0`` without importing ``policies``).
GRASP_CODEBOOK_KIND = "tactile_envs.grasp_codebook"
GRASP_CODEBOOK_VERSION = 1


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
    """Make renames in ``folder`` durable (a no-op where folders cannot be opened, e.g. Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def _temp_beside(path: Path, mode: str, **open_kwargs: Any) -> Iterator[tuple[IO, Path]]:
    """A fsynced, 0666-minus-umask temporary file beside ``path``; removed if the block raises.

    The caller renames it (or removes it) after the block; it is never left behind on error.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    tmp = Path(name)
    try:
        with os.fdopen(fd, mode, **open_kwargs) as fh:
            yield fh, tmp
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", **open_kwargs: Any) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on success rename it to ``path``.

    ``mode`` is ``"w"`` (text) or ``"wb"`` (binary). On any exception the temporary file is
    removed and ``path`` is left as it was. Parent folders are created.
    """
    path = Path(path)
    with _temp_beside(path, mode, **open_kwargs) as (fh, tmp):
        yield fh
    try:
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_write(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)


def _json_default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def atomic_write_json(path: str | os.PathLike[str], payload: Any, *, indent: int = 2) -> Path:
    """Write ``payload`` as JSON to ``path`` atomically (NumPy scalars and arrays converted)."""
    return atomic_write_text(path, json.dumps(payload, indent=indent, default=_json_default) + "\n")


def atomic_savefig(fig: Any, path: str | os.PathLike[str], **savefig_kwargs: Any) -> str:
    """``fig.savefig(path, **savefig_kwargs)`` through :func:`atomic_write` (never a partial image).

    ``fig`` is a matplotlib ``Figure``; the format comes from ``savefig_kwargs["format"]`` or the
    file's suffix (default png). Returns ``str(path)``.
    """
    fmt = savefig_kwargs.pop("format", None) or (Path(path).suffix.lstrip(".") or "png")
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format=fmt, **savefig_kwargs)
    return str(path)


def sha256_file(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_json(path: str | os.PathLike[str], *, what: str = "JSON file") -> Any:
    """Parse a JSON file; a malformed one raises ``ValueError`` naming the file and the position."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {str(path)!r} is not UTF-8 text: {exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} {str(path)!r} is not valid JSON: {exc}") from None


# ---------------------------------------------------------------------- model + manifest pairs
_SHA_KEY = "model_sha256"


def _manifest_path(model_path: Path, manifest_path: str | os.PathLike[str] | None) -> Path:
    return model_path.with_suffix(".json") if manifest_path is None else Path(manifest_path)


def _pending_glob(manifest_path: Path) -> str:
    return f".{manifest_path.name}.*.pending"


def _pending_path(manifest_path: Path, sha: str) -> Path:
    return manifest_path.with_name(f".{manifest_path.name}.{sha[:16]}.pending")


def _remove_leftovers(model_path: Path, manifest_path: Path) -> None:
    """Remove what a save of this pair killed earlier left: temporary and pending files."""
    m, j = model_path, manifest_path
    patterns = [
        (m.parent, f".{m.name}.*.tmp"),
        (j.parent, f".{j.name}.*.tmp"),
        (j.parent, _pending_glob(j)),
        (j.parent, f".{_pending_glob(j)}.*.tmp"),
    ]
    for folder, pattern in patterns:
        for stale in folder.glob(pattern):
            stale.unlink(missing_ok=True)


def atomic_save_pair(
    model_path: str | os.PathLike[str],
    write_model: Callable[[IO[bytes]], None],
    manifest: dict[str, Any],
    manifest_path: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """Write a model file and its JSON manifest as one consistent pair (see the module docstring).

    ``write_model(fh)`` writes the model's bytes to the open binary file ``fh``. The manifest is
    written with ``model_file`` (the model's name), ``model_sha256`` and ``model_bytes`` added;
    ``manifest_path`` defaults to ``model_path`` with the suffix ``.json``. Returns the manifest
    as written. On an exception the old pair is left as it was and no temporary file remains.
    """
    model_path = Path(model_path)
    manifest_path = _manifest_path(model_path, manifest_path)
    if manifest_path == model_path:
        raise ValueError(f"the manifest path must differ from the model path {str(model_path)!r}")
    folder = model_path.parent
    _remove_leftovers(model_path, manifest_path)
    with _temp_beside(model_path, "wb") as (fh, tmp):
        write_model(fh)
    pending: Path | None = None
    try:
        sha = sha256_file(tmp)
        written = {
            **manifest,
            "model_file": model_path.name,
            _SHA_KEY: sha,
            "model_bytes": tmp.stat().st_size,
        }
        pending = _pending_path(manifest_path, sha)
        atomic_write_json(pending, written, indent=1)
        os.replace(tmp, model_path)  # the commit: from here on readers get the new pair
    except BaseException:
        tmp.unlink(missing_ok=True)
        if pending is not None:
            pending.unlink(missing_ok=True)
        raise
    _fsync_dir(folder)
    os.replace(pending, manifest_path)
    _fsync_dir(manifest_path.parent)
    return written


def read_pair_manifest(
    model_path: str | os.PathLike[str],
    manifest_path: str | os.PathLike[str] | None = None,
    *,
    verify: bool = True,
) -> dict[str, Any] | None:
    """The manifest of the pair written by :func:`atomic_save_pair`, or None if it has none.

    With ``verify`` the model's SHA-256 must equal the manifest's ``model_sha256`` (when it holds
    one), else ``ValueError`` naming the file and both hashes; ``verify=False`` skips that check
    and warns loudly. A pending manifest left by a save killed after its commit (see the module
    docstring) is used when it matches the model. A manifest that is not valid JSON, or not a JSON
    object, raises ``ValueError`` naming the file.
    """
    model_path = Path(model_path)
    manifest_path = _manifest_path(model_path, manifest_path)
    pendings = sorted(manifest_path.parent.glob(_pending_glob(manifest_path)))
    manifest = _read_manifest_file(manifest_path) if manifest_path.is_file() else None
    if manifest is None and not pendings:
        return None
    expected = None if manifest is None else manifest.get(_SHA_KEY)
    if not verify and manifest is not None:
        warnings.warn(
            f"NOT VERIFIED: {str(model_path)!r} is used without checking it against the SHA-256 "
            f"its manifest {str(manifest_path)!r} records (verify=False): a damaged, truncated or "
            "replaced model file goes undetected",
            UserWarning,
            stacklevel=2,
        )
    if not pendings and (expected is None or not verify):
        return manifest
    actual = sha256_file(model_path) if model_path.is_file() else None
    if actual is not None and expected != actual:
        pending = _pending_path(manifest_path, actual)
        if pending in pendings:
            candidate = _read_manifest_file(pending)
            if candidate.get(_SHA_KEY) == actual:
                return candidate  # killed between the commit and the manifest's rename
    if verify and manifest is not None and None not in (expected, actual) and expected != actual:
        raise ValueError(
            f"model file {str(model_path)!r} has SHA-256 {actual}, but its manifest "
            f"{str(manifest_path)!r} records {expected}: the file is damaged, truncated or "
            "not the model the manifest describes (pass verify=False to use it anyway)"
        )
    return manifest


def _read_manifest_file(path: Path) -> dict[str, Any]:
    data = read_json(path, what="manifest")
    if not isinstance(data, dict):
        raise ValueError(f"manifest {str(path)!r} must be a JSON object, got {type(data).__name__}")
    return data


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
