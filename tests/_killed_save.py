"""Save a model + manifest pair in a child process killed (``os._exit``) before a given rename.

``atomic_save_pair`` renames three times: the pending manifest into place (0), the model over
``NAME.zip`` (1, the commit), the pending manifest over ``NAME.json`` (2). The child dies before
rename ``kill_at`` with no clean-up handler run, like a SIGKILL; ``kill_at=-1`` lets it finish.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

KILLED = 137


def killed_save(model: Path, data: Path, manifest: Path, kill_at: int) -> int:
    """Save ``data``'s bytes with ``manifest``'s JSON as the pair at ``model``; the return code."""
    proc = subprocess.run(
        [sys.executable, __file__, str(model), str(data), str(manifest), str(kill_at)],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
        check=False,
    )
    if proc.returncode not in (0, KILLED):
        raise RuntimeError(proc.stderr)
    return proc.returncode


if __name__ == "__main__":
    import tactile_envs.io as tio

    model, data, manifest = (Path(a) for a in sys.argv[1:4])
    kill_at, calls, real = int(sys.argv[4]), [], os.replace

    def replace(src, dst):
        if len(calls) == kill_at:
            os._exit(KILLED)
        calls.append(dst)
        real(src, dst)

    tio.os.replace = replace
    tio.atomic_save_pair(model, lambda fh: fh.write(data.read_bytes()), tio.read_json(manifest))
