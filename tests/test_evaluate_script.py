"""scripts/evaluate.py: streaming results, --resume, failed episodes, bad input, kills."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
SCRIPT = REPO_ROOT / "scripts" / "evaluate.py"
FAST = ["--R", "16", "--K", "16", "--budget", "2", "--no-plots"]


def _load_script():
    spec = importlib.util.spec_from_file_location("evaluate_script_under_test", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def evaluate():
    return _load_script()


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), env.get("PYTHONPATH", "")]).rstrip(
        os.pathsep
    )
    env.setdefault("MUJOCO_GL", "osmesa")
    env["OMP_NUM_THREADS"] = env["OPENBLAS_NUM_THREADS"] = "1"
    return env


def _records(path: Path) -> list[dict]:
    lines = path.read_text().splitlines()
    header = json.loads(lines[0])
    assert header["kind"] == "tactile_envs.evaluate"
    return [json.loads(line) for line in lines[1:]]


def _args(out: Path, *extra: str) -> list[str]:
    return ["--objects", "sphere", "--policies", "random", "max_variance", "--seeds", "2",
            *FAST, "--workers", "1", "--out", str(out), *extra]  # fmt: skip


def test_a_bad_object_fails_before_any_episode(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.obj"
    garbage.write_text("this is not a mesh\n")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--objects", "sphere", str(garbage), *FAST,
         "--out", str(out)],  # fmt: skip
        env=_env(), capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert err[-1].startswith("evaluate.py: error: object ") and "garbage.obj" in err[-1]
    assert "episodes" not in proc.stderr  # no progress bar: nothing ran
    assert not out.exists()


def test_bad_policy_and_settings_fail_up_front(evaluate, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    assert (
        evaluate.main(["--objects", "sphere", "--policies", "nope", *FAST, "--out", str(out)]) == 2
    )
    assert "policy 'nope'" in capsys.readouterr().err
    assert (
        evaluate.main(["--objects", "sphere", "--env-kwargs", "{x", *FAST, "--out", str(out)]) == 2
    )
    assert "--env-kwargs" in capsys.readouterr().err
    assert not out.exists()


def test_resume_after_a_partial_results_file_gives_the_same_rows(evaluate, tmp_path: Path) -> None:
    full, part = tmp_path / "full", tmp_path / "part"
    assert evaluate.main(_args(full)) == 0
    recs = _records(full / "results.jsonl")
    assert len(recs) == 4 and all(r["status"] == "ok" for r in recs)
    # An interrupted run: two finished episodes and a torn third line.
    lines = (full / "results.jsonl").read_text().splitlines(keepends=True)
    part.mkdir()
    (part / "results.jsonl").write_text("".join(lines[:3]) + lines[3][:40])
    assert evaluate.main(_args(part, "--resume")) == 0
    assert (part / "runs.csv").read_text() == (full / "runs.csv").read_text()
    assert json.loads((part / "summary.json").read_text()) == json.loads(
        (full / "summary.json").read_text()
    )
    assert len(_records(part / "results.jsonl")) == 4
    # Resuming a finished run runs nothing and changes nothing.
    assert evaluate.main(_args(part, "--resume")) == 0
    assert len(_records(part / "results.jsonl")) == 4


def test_a_kill_while_plotting_never_leaves_new_data_beside_old_figures(
    evaluate, tmp_path: Path, monkeypatch
) -> None:
    out = tmp_path / "out"
    args = [a for a in _args(out) if a != "--no-plots"]
    assert evaluate.main(args) == 0
    assert (out / "summary.json").is_file() and list(out.glob("*.png"))

    def killed(*_a, **_k):
        raise KeyboardInterrupt  # a kill in the middle of the rebuilt figures

    monkeypatch.setattr(evaluate, "plot_all", killed)
    with pytest.raises(KeyboardInterrupt):
        evaluate.main([*args, "--resume"])
    # The old set is gone and the new one is incomplete: no summary, no stale figure.
    assert not (out / "summary.json").exists() and not list(out.glob("*.png"))
    monkeypatch.undo()
    assert evaluate.main([*args, "--resume"]) == 0
    assert (out / "summary.json").is_file() and list(out.glob("*.png"))


def test_resume_refuses_other_settings(evaluate, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    assert evaluate.main(_args(out, "--seeds", "1")) == 0
    capsys.readouterr()
    assert evaluate.main([*_args(out, "--resume"), "--K", "24"]) == 2
    assert "other settings (K: 16 there, 24 now)" in capsys.readouterr().err


def test_a_failing_episode_is_recorded_and_the_others_finish(
    evaluate, tmp_path: Path, monkeypatch, capsys
) -> None:
    real = evaluate.run_one

    def flaky(job):
        if job[0] == "random" and job[2] == 1:
            raise RuntimeError("simulated episode failure")
        return real(job)

    monkeypatch.setattr(evaluate, "run_one", flaky)
    out = tmp_path / "out"
    assert evaluate.main(_args(out)) == 1
    err = capsys.readouterr().err
    assert "1 of 4 episodes failed" in err and "simulated episode failure" in err
    recs = _records(out / "results.jsonl")
    assert sorted(r["status"] for r in recs) == ["error", "ok", "ok", "ok"]
    bad = next(r for r in recs if r["status"] == "error")
    assert (bad["policy"], bad["seed"]) == ("random", 1)
    assert bad["error"] == "RuntimeError: simulated episode failure"
    # The summary holds the three that finished; --resume retries only the failed one.
    csv_seeds = {
        line.split(",")[0:3:2][1] for line in (out / "runs.csv").read_text().splitlines()[1:]
    }
    assert csv_seeds == {"0", "1"}
    monkeypatch.setattr(evaluate, "run_one", real)
    assert evaluate.main(_args(out, "--resume")) == 0
    recs = _records(out / "results.jsonl")
    assert len(recs) == 5 and recs[-1]["status"] == "ok" and recs[-1]["seed"] == 1


def _children(pid: int) -> set[int]:
    """Every live descendant of ``pid`` (from ``ps``)."""
    ps = subprocess.run(["ps", "-eo", "pid=,ppid="], capture_output=True, text=True).stdout
    parent = {}
    for line in ps.splitlines():
        a, b = line.split()
        parent[int(a)] = int(b)
    out, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parent.items() if pp in frontier} - out
        out |= frontier
    return out


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for p in pids:
        try:
            os.kill(p, 0)
        except ProcessLookupError:
            continue
        # A zombie is dead (only not yet reaped).
        stat = Path(f"/proc/{p}/stat")
        if stat.exists() and stat.read_text().split()[2] == "Z":
            continue
        alive.add(p)
    return alive


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses ps and /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_killed_mid_run_leaves_no_workers_and_resumes(tmp_path: Path, sig) -> None:
    out = tmp_path / "out"
    args = [sys.executable, str(SCRIPT), "--objects", "sphere", "--policies", "random",
            "--seeds", "6", *FAST, "--workers", "2", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(args, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    results = out / "results.jsonl"
    workers: set[int] = set()
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        workers |= _children(proc.pid)
        if results.exists() and len(results.read_text().splitlines()) >= 3:
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    else:
        pytest.fail("no episode finished in time")
    workers |= _children(proc.pid)
    assert len(workers) >= 2
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (130 if sig == signal.SIGTERM else -signal.SIGKILL), err
    if sig == signal.SIGTERM:
        assert b"rerun with --resume" in err
    deadline = time.monotonic() + 20
    while _alive(workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(workers), f"orphaned workers: {_alive(workers)}"
    partial = results.read_text().splitlines()
    recs = [json.loads(line) for line in partial[1:]]  # every line is strict JSON
    assert 2 <= len(recs) < 6 and all(r["status"] == "ok" for r in recs)
    proc = subprocess.run([*args, "--resume"], env=_env(), capture_output=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    recs = _records(results)
    assert len(recs) == 6
    assert sorted(r["seed"] for r in recs) == list(range(6))


def test_results_file_locks_its_folder_and_drops_a_torn_line(tmp_path: Path) -> None:
    from tactile_envs.results import ResultsFile

    kw = dict(kind="k", key_fields=("a",), config={"x": 1})
    with ResultsFile(tmp_path / "r.jsonl", **kw) as rf:
        rf.append({"a": 1, "status": "ok", "v": float("nan")})
        with pytest.raises(ValueError, match="another process is writing"):
            ResultsFile(tmp_path / "r.jsonl", resume=True, **kw)
    text = (tmp_path / "r.jsonl").read_text()
    assert '"v":null' in text  # strict JSON
    (tmp_path / "r.jsonl").write_text(text + '{"a": 2, "sta')
    with ResultsFile(tmp_path / "r.jsonl", resume=True, **kw) as rf:
        assert rf.finished_keys() == {(1.0,)}
        rf.append({"a": 2, "status": "error", "error": "boom"})
    lines = (tmp_path / "r.jsonl").read_text().splitlines()
    assert [json.loads(line).get("a") for line in lines] == [None, 1, 2]
    with pytest.raises(ValueError, match=r"other settings \(x: 1 there, 2 now\)"):
        ResultsFile(tmp_path / "r.jsonl", resume=True, **{**kw, "config": {"x": 2}})


# ---------------------------------------------------------------- evaluate_grasp.py trials
def test_grasp_trials_stream_to_a_results_file_and_resume(tmp_path: Path, monkeypatch) -> None:
    from policies.grasping import CodebookPlanner
    from policies.grasping.evaluation import (
        engine,
        evaluate,
        make_trials,
        open_results,
        summary_table,
    )
    from policies.som import GraspCodebook
    from tactile_envs._paths import assets_dir
    from tactile_envs.grasp_records import TASK_NAMES
    from tactile_envs.objects import NOVEL_MUGS
    from tactile_envs.sim.grasp import GraspConfig

    fast = GraspConfig(approach_time=0.2, close_time_max=0.8, lift_time=0.3, hold_time=0.3)
    env_kwargs = {"mugs": "novel", "disturbance_scale": 0.0, "grasp_config": fast}
    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    planners = {"som": CodebookPlanner(codebook, "som")}
    trials = make_trials(NOVEL_MUGS[:1], TASK_NAMES, 2, seed=3)
    reference = evaluate(planners, trials, 1, env_kwargs)

    def results_file(resume: bool):
        return open_results(tmp_path / "results.jsonl", {"seed": 3}, resume)

    real = engine._run_planned_trial

    def flaky(job):
        if job[0][2] == trials[1]:
            raise RuntimeError("simulated trial failure")
        return real(job)

    monkeypatch.setattr(engine, "_run_planned_trial", flaky)
    with results_file(False) as rf:
        res = evaluate(planners, trials, 1, env_kwargs, rf)
    assert res["som"][1] is None and all(r is not None for i, r in enumerate(res["som"]) if i != 1)
    lines = [json.loads(x) for x in (tmp_path / "results.jsonl").read_text().splitlines()[1:]]
    assert [r["status"] for r in lines] == ["ok", "error", "ok", "ok"]
    assert lines[1]["error"] == "RuntimeError: simulated trial failure"
    # The summary leaves the failed trial out (its mug x task cell counts 1 trial, not 2).
    assert "/1 " in summary_table(trials, res)
    ran = []
    monkeypatch.setattr(engine, "_run_planned_trial", lambda job: ran.append(job) or real(job))
    with results_file(True) as rf:
        res = evaluate(planners, trials, 1, env_kwargs, rf)
    assert len(ran) == 1  # only the failed trial ran again
    assert [r["success"] for r in res["som"]] == [r["success"] for r in reference["som"]]


def test_a_suite_split_expands_to_its_first_ids_one_object_each() -> None:
    from tactile_envs.objects.suite import suite_ids
    from tactile_scripts.evaluate import expand_objects, parse_args

    test_ids = suite_ids("test")
    got = expand_objects(["duck", "suite:test", "suite:17"], 4)
    assert got == ["duck", *(f"suite:{i}" for i in test_ids[:4]), "suite:17"]
    assert parse_args(["--objects", "suite:val", "--suite-count", "2"]).objects == [
        f"suite:{i}" for i in suite_ids("val")[:2]
    ]
    with pytest.raises(SystemExit):  # argparse's error: the count names the allowed range
        parse_args(["--objects", "suite:test", "--suite-count", str(len(test_ids) + 1)])


def test_grasp_mugs_takes_several_names_paths_and_splits(tmp_path: Path, monkeypatch) -> None:
    from policies.grasping.evaluation import trial_mugs
    from tactile_envs.objects import NOVEL_MUGS
    from tactile_envs.objects.mug_families import mug_suite_ids
    from tactile_scripts import evaluate_grasp as eg

    a = eg._parser().parse_args(["--mugs", "novel", "suite:test", "--mug-count", "2"])
    assert a.mugs == ["novel", "suite:test"]
    first = [f"suite:{i}" for i in mug_suite_ids("test")[:2]]
    assert trial_mugs(a.mugs, a.mug_count) == (*NOVEL_MUGS, *first)
    # combined in order, a mug named twice (also as a split's member) evaluated once
    assert trial_mugs([NOVEL_MUGS[1], "novel"]) == (NOVEL_MUGS[1], NOVEL_MUGS[0], NOVEL_MUGS[2])
    assert trial_mugs(["suite:test", first[1]], 2) == tuple(first)
    mesh = tmp_path / "mug.stl"
    mesh.write_bytes(b"")  # a path names a mug file (read when the mug is first built)
    assert trial_mugs([str(mesh), "novel"]) == (("file", str(mesh)), *NOVEL_MUGS)
    assert eg._parser().parse_args([]).mugs == ["novel"]

    seen: dict = {}

    class Stop(Exception):
        pass

    def evaluate(planners, trials, workers, env_kwargs, *args, **kwargs):
        seen.update(trials=trials, env_kwargs=env_kwargs)
        raise Stop

    monkeypatch.setattr(eg, "evaluate", evaluate)
    with pytest.raises(Stop):
        eg.main(["--mugs", NOVEL_MUGS[0], "suite:test", "--mug-count", "1", "--trials", "1",
                 "--planners", "random"])  # fmt: skip
    assert [t["mug"] for t in seen["trials"][::2]] == [NOVEL_MUGS[0], first[0]]
    assert seen["env_kwargs"]["mugs"] == [NOVEL_MUGS[0], first[0]]  # the workers' env pool
