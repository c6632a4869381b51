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


# ---------------------------------------------------------------------- figures
def test_atomic_savefig_writes_a_png_and_a_failure_keeps_the_old_one(tmp_path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tactile_envs.io import atomic_savefig

    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot([0, 1], [0, 1])
    target = tmp_path / "fig.png"
    assert atomic_savefig(fig, target, dpi=20) == str(target)
    first = target.read_bytes()
    assert first[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError):
        atomic_savefig(fig, target, dpi=20, format="no-such-format")
    plt.close(fig)
    assert target.read_bytes() == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]


# ---------------------------------------------------------------------- model + manifest pairs
def _pair(tmp_path, payload: bytes, tag: str) -> dict:
    from tactile_envs.io import atomic_save_pair

    return atomic_save_pair(tmp_path / "m.zip", lambda fh: fh.write(payload), {"tag": tag})


def test_pair_records_the_model_hash_and_leaves_only_the_two_files(tmp_path) -> None:
    import hashlib

    from tactile_envs.io import read_pair_manifest

    written = _pair(tmp_path, b"model one", "one")
    assert written["model_sha256"] == hashlib.sha256(b"model one").hexdigest()
    assert written["model_bytes"] == 9 and written["model_file"] == "m.zip"
    assert json.loads((tmp_path / "m.json").read_text()) == written
    assert read_pair_manifest(tmp_path / "m.zip") == written
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json", "m.zip"]


def test_failed_model_write_keeps_the_old_pair_and_leaves_no_temporaries(tmp_path) -> None:
    from tactile_envs.io import atomic_save_pair, read_pair_manifest

    old = _pair(tmp_path, b"old model", "old")

    def broken(fh) -> None:
        fh.write(b"half a model")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_save_pair(tmp_path / "m.zip", broken, {"tag": "new"})
    assert (tmp_path / "m.zip").read_bytes() == b"old model"
    assert read_pair_manifest(tmp_path / "m.zip") == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json", "m.zip"]


@pytest.mark.parametrize("kill_at", [0, 1, 2, -1])
def test_a_kill_at_any_rename_leaves_the_old_or_the_new_pair(tmp_path, kill_at: int) -> None:
    """A save killed before each of its renames (pending manifest, model, manifest) or not at all:
    the pair read back is the old one or the new one, never the new model with the old manifest.
    """
    import hashlib

    from _killed_save import KILLED, killed_save

    from tactile_envs.io import read_pair_manifest

    _pair(tmp_path, b"old model", "old")
    src = tmp_path / "src"
    src.mkdir()
    (src / "data").write_bytes(b"new model")
    (src / "manifest.json").write_text('{"tag": "new"}')
    code = killed_save(tmp_path / "m.zip", src / "data", src / "manifest.json", kill_at)
    assert code == (0 if kill_at == -1 else KILLED)
    model = (tmp_path / "m.zip").read_bytes()
    manifest = read_pair_manifest(tmp_path / "m.zip")
    assert manifest["model_sha256"] == hashlib.sha256(model).hexdigest()
    expected = {0: "old", 1: "old", 2: "new", -1: "new"}[kill_at]  # the model's rename commits
    assert (manifest["tag"], model) == (expected, f"{expected} model".encode())
    # the next save completes normally and clears what the killed one left behind
    _pair(tmp_path, b"third model", "third")
    assert read_pair_manifest(tmp_path / "m.zip")["tag"] == "third"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json", "m.zip", "src"]


def test_pair_mismatch_and_bad_json_name_the_files(tmp_path) -> None:
    from tactile_envs.io import read_pair_manifest

    written = _pair(tmp_path, b"the model", "one")
    (tmp_path / "m.zip").write_bytes(b"the modeL")  # tampered, same size
    with pytest.raises(ValueError, match="m.zip") as info:
        read_pair_manifest(tmp_path / "m.zip")
    assert written["model_sha256"] in str(info.value)
    assert hashlib_hex(b"the modeL") in str(info.value)
    with pytest.warns(UserWarning, match="NOT VERIFIED"):
        assert read_pair_manifest(tmp_path / "m.zip", verify=False) == written
    (tmp_path / "m.json").write_text('{"model_sha256": ')
    with pytest.raises(ValueError, match=r"manifest .*m\.json.* is not valid JSON"):
        read_pair_manifest(tmp_path / "m.zip")
    (tmp_path / "m.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="must be a JSON object"):
        read_pair_manifest(tmp_path / "m.zip")
    assert read_pair_manifest(tmp_path / "none.zip") is None


def hashlib_hex(data: bytes) -> str:
    import hashlib

    return hashlib.sha256(data).hexdigest()
