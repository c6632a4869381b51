"""The command-line scripts: help with defaults on every flag, one-line errors, the main job's
CSV/JSON/PNG outputs."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import pytest

from tactile_scripts import explore

#: Every command-line script (module of tactile_scripts with a main(argv)).
SCRIPTS = sorted(
    p.stem
    for p in (Path(__file__).resolve().parent.parent / "scripts").glob("*.py")
    if p.stem not in ("__init__", "cli") and "def main(" in p.read_text()
)


@pytest.fixture(autouse=True)
def _in_tmp_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run in the test's tmp dir: a default output folder never lands in the working tree."""
    monkeypatch.chdir(tmp_path)


class _Parsed(Exception):
    def __init__(self, parser: argparse.ArgumentParser) -> None:
        self.parser = parser


def _parser_of(name: str, monkeypatch) -> argparse.ArgumentParser:
    """The parser a script's main() builds (stopped where it would parse the command line)."""
    import importlib

    def stop(self, *args, **kwargs):
        raise _Parsed(self)

    module = importlib.import_module(f"tactile_scripts.{name}")
    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", stop)
    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", stop)
    with pytest.raises(_Parsed) as info:
        module.main([])
    return info.value.parser


@pytest.mark.parametrize("name", SCRIPTS)
def test_every_flag_has_help_and_the_defaults_are_shown(name: str, monkeypatch) -> None:
    parsers = [_parser_of(name, monkeypatch)]
    for action in parsers[0]._actions:  # subcommands (e.g. normals_figure's table and png)
        if isinstance(action, argparse._SubParsersAction):
            parsers += list(action.choices.values())
    for parser in parsers:
        assert issubclass(parser.formatter_class, argparse.ArgumentDefaultsHelpFormatter), name
        for action in parser._actions:
            assert action.help, f"{name}: {action.option_strings or action.dest} has no help"
    assert any("(default:" in parser.format_help() for parser in parsers)


def test_explore_defaults_match_the_env_and_the_readme() -> None:
    import inspect

    from tactile_envs.envs.tactile_exploration import TactileExplorationEnv

    args = explore.parse_args([])
    params = inspect.signature(TactileExplorationEnv).parameters
    assert (args.R, args.K) == (params["R"].default, params["K"].default) == (32, 128)
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    assert "R=32, K=128" in readme


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--object", "dcuk"], "argument --object: unknown object 'dcuk'"),
        (["--object", "missing/bunny.obj"], "argument --object: "),
        (["--policy", "multi_fidelty"], "argument --policy: unknown policy 'multi_fidelty'"),
        (["--policy", "learned:nope.zip"], "no model file at 'nope.zip'"),
        (["--budget", "0"], "argument --budget: must be >= 1, got 0"),
        (["--noise", "-1"], "argument --noise"),
    ],
)
def test_explore_bad_arguments_are_one_line_errors(argv, message, capsys, tmp_path) -> None:
    with pytest.raises(SystemExit) as info:
        explore.main([*argv, "--out", str(tmp_path / "out")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("tactile-explore: error: ")
    assert message in err[-1]
    assert "Traceback" not in "\n".join(err)
    assert not (tmp_path / "out").exists()  # nothing written


def test_explore_out_must_be_a_folder(capsys, tmp_path) -> None:
    path = tmp_path / "a_file"
    path.write_text("x")
    with pytest.raises(SystemExit):
        explore.main(["--out", str(path)])
    assert "is a file, not a folder" in capsys.readouterr().err


def test_explore_writes_csv_json_and_named_pngs(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    argv = ["--object", "sphere", "--policy", "random", "--policy", "max_variance"]
    argv += ["--budget", "3", "--R", "12", "--K", "16", "--out", str(out)]
    assert explore.main(argv) == 0
    captured = capsys.readouterr()
    assert "3/3" in captured.err  # a progress bar per policy, in touches
    with open(out / "explore_results.csv") as f:
        rows = list(csv.DictReader(f))
    data = json.loads((out / "explore_results.json").read_text())
    assert [(r["policy"], int(r["step"])) for r in rows] == [
        (p, s) for p in ("random", "max_variance") for s in range(4)
    ]
    for r in rows:  # the CSV holds the JSON's numbers
        js = data["results"][r["policy"]][int(r["step"])]
        assert float(r["chamfer_norm"]) == js["chamfer_norm"]
        assert int(r["n_contacts"]) == js["n_contacts"]
    for name in ("random", "max_variance"):
        assert (out / f"reconstruction_{name}.png").stat().st_size > 10_000
    assert (out / "curve_chamfer_norm.png").is_file()


def test_reconstruction_png_names_policy_touches_and_contacts(tmp_path: Path, monkeypatch) -> None:
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies import RandomTouch, run_episode
    from tactile_envs import viz

    seen = {}
    original = viz.save_reconstruction_png

    def spy(path, estimator, reference_points, **kwargs):
        seen.update(kwargs)
        return original(path, estimator, reference_points, **kwargs)

    monkeypatch.setattr(viz, "save_reconstruction_png", spy)
    env = gym.make("TactileExploration-v0", object="sphere", R=12, K=16, touch_budget=2)
    try:
        run_episode(env, RandomTouch.for_env(env, seed=0), seed=0)
        env.unwrapped.save_reconstruction(str(tmp_path / "r.png"), policy="random")
        n = env.unwrapped.task.estimator.n_touches
    finally:
        env.close()
    assert "policy random: 2 touches" in seen["title"]
    assert seen["contacts_label"].startswith(f"{n} contact points: 6 initial + {n - 6} ")
