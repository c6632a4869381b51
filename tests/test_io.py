"""Atomic writes: the target is either the old file or the complete new one, never partial."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

from tactile_envs.io import atomic_write, atomic_write_json, atomic_write_text


def test_failed_write_keeps_the_old_file_and_leaves_no_temporaries(tmp_path) -> None:
    target = tmp_path / "results.csv"
    atomic_write_text(target, "old\n")
    with pytest.raises(RuntimeError, match="disk full"):
        with atomic_write(target) as fh:
            fh.write("half a row")
            raise RuntimeError("disk full")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]


def test_written_file_has_normal_permissions_and_parents_are_created(tmp_path) -> None:
    target = tmp_path / "a" / "b" / "out.json"
    atomic_write_json(target, {"x": np.float64(1.5), "v": np.arange(3)})
    assert json.loads(target.read_text()) == {"x": 1.5, "v": [0, 1, 2]}
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


def test_bad_mode_is_rejected(tmp_path) -> None:
    with pytest.raises(ValueError, match="mode"):
        with atomic_write(tmp_path / "x", "a"):
            pass
