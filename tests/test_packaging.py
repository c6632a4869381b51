"""The distribution ships what a non-editable install needs: assets, scripts, policies."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # Build from a clean copy so no stale build/ folder can hide a missing package.
    src = tmp_path_factory.mktemp("src") / "tactile-envs"
    shutil.copytree(
        REPO,
        src,
        ignore=shutil.ignore_patterns(
            ".git", "build", "*.egg-info", ".venv", "venv", "__pycache__", "outputs", "runs"
        ),
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
            str(src),
        ],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        pytest.fail(f"building the wheel failed:\n{proc.stdout}\n{proc.stderr}")
    (whl,) = out.glob("tactile_envs-*.whl")
    return whl


def test_wheel_contains_every_asset_and_package(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    assets = sorted(
        p.relative_to(REPO / "assets")
        for p in (REPO / "assets").rglob("*")
        if p.is_file() and p.suffix in {".xml", ".obj", ".stl", ".npz", ".json", ".zip"}
    )
    for rel in assets:
        assert f"tactile_envs/assets/{rel.as_posix()}" in names, f"asset {rel} missing from wheel"
    # Every Python source file of the three importable trees is shipped.
    for src, dst in (
        ("tactile_envs", "tactile_envs"),
        ("policies", "policies"),
        ("scripts", "tactile_scripts"),
    ):
        for p in (REPO / src).rglob("*.py"):
            rel = p.relative_to(REPO / src).as_posix()
            assert f"{dst}/{rel}" in names, f"{src}/{rel} missing from wheel (add its package)"
    for cfg in (REPO / "scripts" / "configs").glob("*.yml"):
        assert f"tactile_scripts/configs/{cfg.name}" in names, f"config {cfg.name} missing"
    entry = [n for n in names if n.endswith("entry_points.txt")]
    assert entry, "no console entry points in the wheel"
    text = zipfile.ZipFile(wheel).read(entry[0]).decode()
    assert "tactile-explore = tactile_scripts.explore:main" in text
