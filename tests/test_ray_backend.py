"""The Ray backend of the evaluation sweeps on a local 2-CPU Ray runtime: one task per episode or
trial, results streamed back and written as they arrive, the same rows as the local backend."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import pytest
import ray

from policies.grasping import evaluation
from policies.som import GraspCodebook
from tactile_envs._paths import assets_dir
from tactile_envs.grasp_records import TASK_NAMES
from tactile_envs.objects import NOVEL_MUGS
from tactile_envs.results import MISSING_RAY, ResultsFile, run_jobs
from tactile_scripts import evaluate, evaluate_grasp


@pytest.fixture(autouse=True)
def _in_tmp_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run in the test's tmp dir: a default output folder never lands in the working tree."""
    monkeypatch.chdir(tmp_path)


@pytest.fixture(scope="module")
def ray_runtime():
    """A local Ray runtime with 2 CPUs, shared by the tests of this module."""
    env = {k: os.environ[k] for k in ("MUJOCO_GL", "PYOPENGL_PLATFORM") if k in os.environ}
    ray.init(num_cpus=2, include_dashboard=False, runtime_env={"env_vars": env})
    yield ray
    ray.shutdown()


def _records(path: Path) -> dict[tuple, dict]:
    """The results file's records by key, without the wall time (which differs run to run)."""
    out = {}
    for line in path.read_text().splitlines()[1:]:
        rec = json.loads(line)
        rec.pop("seconds")
        out[(rec["object"], rec["policy"], rec["seed"], rec["noise"])] = rec
    return out


def test_evaluate_on_ray_writes_the_local_backends_rows(ray_runtime, tmp_path: Path) -> None:
    argv = ["--objects", "sphere", "--policies", "random", "max_variance", "--seeds", "2"]
    argv += ["--budget", "3", "--R", "12", "--K", "16", "--no-plots"]
    assert evaluate.main([*argv, "--workers", "1", "--out", str(tmp_path / "local")]) == 0
    assert evaluate.main([*argv, "--backend", "ray", "--out", str(tmp_path / "ray")]) == 0
    local, remote = (
        _records(tmp_path / "local" / "results.jsonl"),
        _records(tmp_path / "ray" / "results.jsonl"),
    )
    assert len(local) == 4 and all(r["status"] == "ok" for r in local.values())
    assert remote == local  # every row, bit for bit (JSON floats round-trip exactly)
    for name in ("runs.csv", "summary.json"):
        assert (tmp_path / "ray" / name).read_bytes() == (tmp_path / "local" / name).read_bytes()
    assert ray.is_initialized()  # the runtime it found was left running


def test_run_jobs_on_ray_streams_outcomes_and_reports_errors(ray_runtime, tmp_path: Path) -> None:
    """Each outcome is handed over (and appended to the results file) as its task ends; a job
    that raises is that job's error and the others go on."""
    jobs = [4.0, -1.0, 9.0, 16.0]
    file = ResultsFile(tmp_path / "r.jsonl", kind="t", key_fields=("x",), config={})
    lines_when_called = []

    def on_outcome(o) -> None:
        lines_when_called.append(len(file.path.read_text().splitlines()))
        rec = {"x": o.job, "status": "ok" if o.ok else "error"}
        rec.update(value=o.value) if o.ok else rec.update(error=o.error)
        file.append(rec)

    with file:
        outcomes = run_jobs(math.sqrt, jobs, backend="ray", on_outcome=on_outcome)
    assert [o.value for o in outcomes] == [2.0, None, 3.0, 4.0]
    assert outcomes[1].error == "ValueError: math domain error"
    assert lines_when_called == [1, 2, 3, 4]  # one line more per outcome, as they came
    assert {r["x"] for r in file.records} == set(jobs)


def test_evaluate_grasp_on_ray_gives_the_local_results(ray_runtime) -> None:
    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    trials = evaluation.make_trials(NOVEL_MUGS[:1], TASK_NAMES, 1, seed=3)
    kw = {"mugs": "novel"}

    def planners():  # fitted afresh per run: the random planner draws as it plans
        return evaluation.fit_planners(None, codebook, 0, ("som", "random"))

    local = evaluation.evaluate(planners(), trials, workers=1, env_kwargs=kw)
    remote = evaluation.evaluate(planners(), trials, env_kwargs=kw, backend="ray")
    assert sorted(remote) == ["random", "som"]
    for name in ("som", "random"):
        assert len(remote[name]) == len(local[name]) == len(trials) == 2
        for a, b in zip(local[name], remote[name]):
            assert a["reward"] == b["reward"] and a["success"] == b["success"]
            assert (a["executed_record"] == b["executed_record"]).all()


def test_without_ray_the_error_names_the_extra(monkeypatch, capsys, tmp_path: Path) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    code = evaluate.main(["--backend", "ray", "--out", str(tmp_path / "x")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"evaluate.py: error: {MISSING_RAY}"]
    with pytest.raises(SystemExit) as info:
        evaluate_grasp.main(["--backend", "ray"])
    assert info.value.code == 2
    assert MISSING_RAY in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
