"""scripts/train.py's checkpoints survive a SIGKILL and ``--resume`` continues the run to the
same total steps; a resume with other settings or a changed checkpoint file is refused."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tactile_scripts import train as train_mod
from tactile_scripts.training.checkpoint import CHECKPOINT_FILE, RUN_FILE, latest_checkpoint

pytest.importorskip("rl_zoo3", reason="the 'train' extra (rl_zoo3) is not installed")

REPO = Path(__file__).resolve().parent.parent
SMOKE = REPO / "scripts" / "configs" / "ppo_smoke.yml"
NAME = "resume"
TOTAL = 80  # 5 rollouts of 16 steps (n_steps 16, one env)
ARGS = [
    *("--env", "TactileExploration-v0", "--conf-file", str(SMOKE), "--name", NAME),
    *("--checkpoint-freq", "16", "--final-eval-episodes", "0"),
    *("-n", str(TOTAL), "--eval-freq", "-1", "--device", "cpu"),
    *("-params", "n_steps:16", "batch_size:16", "n_epochs:1", "n_envs:1"),
    *("--env-kwargs", "object:'rounded_box'", "R:12", "K:8", "touch_budget:4"),
]


def kill_at_first_checkpoint(script: str, argv: list[str], cwd: Path, record: Path) -> int:
    """Run ``scripts/SCRIPT`` and SIGKILL it (its whole process group) as soon as ``record`` (a
    run's ``checkpoint.json``) exists; its return code (``-SIGKILL`` if it was killed)."""
    proc = subprocess.Popen(
        [sys.executable, str(REPO / "scripts" / script), *argv],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    try:
        deadline = time.monotonic() + 240
        while not record.is_file():
            if proc.poll() is not None:
                raise RuntimeError(f"{script} ended before a checkpoint: {proc.stderr.read()!r}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"{script}: no checkpoint within 240 s")
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    return proc.returncode


@pytest.fixture(scope="module")
def killed_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run SIGKILLed once its first checkpoint is recorded; its working folder."""
    work = tmp_path_factory.mktemp("killed")
    argv = [*ARGS, "--out", str(work / "out"), "--log-folder", str(work / "logs")]
    record = work / "out" / f"{NAME}.run" / CHECKPOINT_FILE
    returncode = kill_at_first_checkpoint("train.py", argv, work, record)
    assert returncode == -signal.SIGKILL  # killed, not finished
    assert not (work / "out" / f"{NAME}.zip").exists()
    return work


def _copy(run: Path, tmp_path: Path) -> Path:
    shutil.copytree(run, tmp_path / "w")
    return tmp_path / "w"


def _main(work: Path, *extra: str) -> int:
    return train_mod.main(
        [*ARGS, "--out", str(work / "out"), "--log-folder", str(work / "logs"), *extra]
    )


def test_a_killed_run_resumes_to_the_same_total_steps(
    killed_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    work = _copy(killed_run, tmp_path)
    monkeypatch.chdir(work)
    ckpt = latest_checkpoint(work / "out" / f"{NAME}.run")
    assert ckpt is not None and ckpt.num_timesteps % 16 == 0 and 16 <= ckpt.num_timesteps < TOTAL
    ckpt.verify()
    assert _main(work, "--resume") == 0
    manifest = json.loads((work / "out" / f"{NAME}.json").read_text())
    assert manifest["num_timesteps_done"] == TOTAL
    assert manifest["checkpoints"]["resumed_at"] == [ckpt.num_timesteps]
    run = json.loads((work / "out" / f"{NAME}.run" / RUN_FILE).read_text())
    assert run["finished"] is True
    from policies.learned import load_sb3_model

    model, loaded = load_sb3_model(work / "out" / f"{NAME}.zip", algo="ppo")
    assert model.num_timesteps == TOTAL
    assert loaded["model_sha256"] == manifest["model_sha256"]
    # a finished run has nothing to resume
    with pytest.raises(SystemExit):
        _main(work, "--resume")


def test_resume_refuses_other_settings_and_changed_checkpoints(
    killed_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    work = _copy(killed_run, tmp_path)
    monkeypatch.chdir(work)

    def error_of(*extra: str) -> str:
        with pytest.raises(SystemExit) as info:
            _main(work, *extra)
        assert info.value.code == 2
        return capsys.readouterr().err.strip().splitlines()[-1]

    # a fresh run must not overwrite the unfinished one
    assert "holds an unfinished run: pass --resume" in error_of()
    err = error_of("--resume", "--seed", "3")
    assert "is a run of other settings: seed: 0 -> 3" in err
    run_dir = work / "out" / f"{NAME}.run"
    ckpt = latest_checkpoint(run_dir)
    model = ckpt.model_path
    model.write_bytes(model.read_bytes()[:-100])  # cut short
    assert f"{str(model)!r} does not match its SHA-256" in error_of("--resume")
    (run_dir / CHECKPOINT_FILE).write_text('{"folder": "ckpt-16", ')
    assert "is not valid JSON" in error_of("--resume")


def test_a_checkpoint_exports_as_a_model_with_its_manifest(
    killed_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """``scripts/export_checkpoint.py`` on the killed run's folder and on a copied checkpoint
    folder writes the checkpoint's model with a loadable, verified manifest; a changed
    checkpoint file is refused naming it."""
    from policies.learned import load_sb3_model
    from tactile_scripts import export_checkpoint as export_mod

    work = _copy(killed_run, tmp_path)
    monkeypatch.chdir(work)
    run_dir = work / "out" / f"{NAME}.run"
    ckpt = latest_checkpoint(run_dir)
    copied = work / "archive" / ckpt.record["folder"]
    shutil.copytree(ckpt.folder, copied)
    shutil.copy(run_dir / CHECKPOINT_FILE, copied)
    shutil.copy(run_dir / RUN_FILE, copied)
    for source, name in ((run_dir, "from_run"), (copied, "from_copy")):
        assert export_mod.main([str(source), "--out", str(work / "export"), "--name", name]) == 0
        manifest = json.loads((work / "export" / f"{name}.json").read_text())
        assert manifest["num_timesteps_done"] == ckpt.num_timesteps
        assert manifest["n_timesteps"] == TOTAL
        assert manifest["checkpoint"]["files"] == ckpt.record["files"]
        assert manifest["model_sha256"] == ckpt.record["files"]["model.zip"]
        # the run's file with its rl-zoo3 overrides (--env-kwargs, -params)
        assert manifest["env_kwargs"]["R"] == 12 and manifest["env_kwargs"]["K"] == 8
        assert manifest["config"]["n_steps"] == 16
        assert manifest["run_command"].startswith("python scripts/train.py --env ")
        model, loaded = load_sb3_model(work / "export" / f"{name}.zip", algo="ppo")
        assert model.num_timesteps == ckpt.num_timesteps
        assert loaded["model_sha256"] == manifest["model_sha256"]
    model = copied / "model.zip"
    model.write_bytes(model.read_bytes()[:-100])
    assert export_mod.main([str(copied), "--out", str(work / "export"), "--name", "bad"]) == 2
    assert f"{str(model)!r} does not match its SHA-256" in capsys.readouterr().err
    assert not (work / "export" / "bad.zip").exists()


IMITATION = """
tiny:
  env_id: TactileExploration-v0
  ppo_conf: {conf}
  env_kwargs: {{object: rounded_box, R: 12, K: 8, touch_budget: 4, randomize_pose: true}}
  oracle: {{metric: chamfer_norm, max_evaluations: null}}
  dagger: {{rounds: 3, states_per_round: 6, validation_states: 0, epochs: 2, batch_size: 4}}
"""


def _imitate_argv(config: Path, out: Path) -> list[str]:
    return ["--config", str(config), "--recipe", "tiny", "--out", str(out), "--no-progress"]


def test_a_killed_imitation_resumes_after_its_last_round_as_if_never_killed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """SIGKILL stage 1 once a round's checkpoint is recorded; ``--resume`` reruns only the
    rounds after it, and the model and round log equal those of a run never killed (every
    round is seeded by its index)."""
    import torch

    from policies.imitation import LabelledStates, _logits
    from policies.learned import load_sb3_model
    from tactile_scripts import imitate as imitate_mod

    monkeypatch.chdir(tmp_path)
    config = tmp_path / "imitation.yml"
    config.write_text(IMITATION.format(conf=SMOKE))
    killed = tmp_path / "killed"
    record = killed / "exploration_dagger.run" / CHECKPOINT_FILE
    returncode = kill_at_first_checkpoint(
        "imitate.py", _imitate_argv(config, killed), tmp_path, record
    )
    done = json.loads(record.read_text())["rounds_done"]
    if returncode != -signal.SIGKILL or done >= 3:
        pytest.skip("the run finished before the kill")  # pragma: no cover - a very fast machine
    assert imitate_mod.main([*_imitate_argv(config, killed), "--resume"]) == 0
    whole = tmp_path / "whole"
    assert imitate_mod.main(_imitate_argv(config, whole)) == 0

    states = LabelledStates.load(
        next((whole / "exploration_dagger.run").glob("round-*")) / "states.npz"
    )

    def read(folder: Path):
        manifest = json.loads((folder / "exploration_dagger.json").read_text())
        model, _ = load_sb3_model(folder / "exploration_dagger.zip", algo="ppo")
        with torch.no_grad():
            logits = _logits(model.policy, states.observations).numpy()
        return manifest, logits - logits.mean(axis=1, keepdims=True)  # softmax is shift-free

    (m_resumed, l_resumed), (m_whole, l_whole) = read(killed), read(whole)
    assert m_resumed["imitation"]["resumed_at_rounds"] == [done]
    assert "resumed_at_rounds" not in m_whole["imitation"]
    # the rounds before the kill ran in another process: floats to 1e-6
    rounds_resumed, rounds_whole = m_resumed["imitation"]["rounds"], m_whole["imitation"]["rounds"]
    assert len(rounds_resumed) == len(rounds_whole) == 3
    for a, b in zip(rounds_resumed, rounds_whole, strict=True):
        assert a == pytest.approx(b, rel=1e-6, abs=1e-9)
    assert m_resumed["imitation"]["labelled_states"] == 18
    # the same policy: Adam turns float noise in near-zero gradients (e.g. the logits' common
    # bias, which the loss does not see) into weight differences up to ~1e-3, so compare what
    # the policy does on the run's own states
    assert len(states) == 18
    np.testing.assert_allclose(l_resumed, l_whole, atol=1e-3)
    assert np.array_equal(l_resumed.argmax(axis=1), l_whole.argmax(axis=1))
