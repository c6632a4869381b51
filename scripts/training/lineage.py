"""The ``--init-from`` parent: a saved model checked against its manifest, and its lineage.

rl-zoo3's ``--trained-agent`` loads the parent's policy, weights and optimizer state; what it does
not keep is where the parent came from. :func:`parent_model` records the parent's file, SHA-256,
timesteps and command, and its own ``init_from`` (so the whole chain of runs can be repeated).
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

from tactile_envs.io import read_pair_manifest, sha256_file

__all__ = ["parent_model"]


def parent_model(path: str | os.PathLike, algo: str, *, verify: bool = True) -> dict[str, Any]:
    """Facts of the model ``--init-from`` names; ``ValueError`` or ``FileNotFoundError`` naming it.

    With ``verify`` the model must match its manifest's SHA-256 (when it has a manifest).
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--init-from: no model file at {str(p)!r}")
    if p.suffix != ".zip":
        raise ValueError(f"--init-from: {str(p)!r} must be a stable-baselines3 .zip model file")
    try:
        with zipfile.ZipFile(p) as zf:
            data = json.loads(zf.read("data").decode())
    except (zipfile.BadZipFile, KeyError, ValueError, UnicodeDecodeError):
        raise ValueError(
            f"--init-from: {str(p)!r} is not a stable-baselines3 model file (a .zip with 'data')"
        ) from None
    done = data.get("num_timesteps", 0)
    info: dict[str, Any] = {
        "path": str(p),
        "sha256": sha256_file(p),
        "num_timesteps": int(done) if isinstance(done, int) else 0,
    }
    m = read_pair_manifest(p, verify=verify)  # ValueError naming the file: bad JSON, bad SHA
    if m is not None:
        try:
            info["num_timesteps"] = int(m.get("total_timesteps", m["num_timesteps_done"]))
            info["command"] = m.get("command")  # how the parent itself was made
            if m.get("init_from"):
                info["parent"] = m["init_from"]  # the whole lineage
        except (KeyError, TypeError, ValueError):
            pass  # the model file itself is what counts
        if m.get("algo") not in (None, algo):
            raise ValueError(
                f"--init-from: {str(p)!r} is a {m['algo']!r} model, --algo is {algo!r}"
            )
    return info
