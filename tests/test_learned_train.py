"""Training through rl-zoo3: the shipped hyperparameter files, the zoo's own entry points, and
scripts/train.py's manifest, lineage and final check (the smoke run learning, against random)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml

import tactile_envs  # noqa: F401
from policies import RandomTouch, run_episode
from policies.extractors import CandidateActorCriticPolicy, CandidateSetExtractor
from policies.learned import LearnedGraspPlanner, LearnedPolicy
from tactile_envs.objects import NOVEL_MUGS
from tactile_scripts import train as train_mod
from tactile_scripts.training.zoo import build_zoo_model

pytest.importorskip("rl_zoo3", reason="the 'train' extra (rl_zoo3) is not installed")

REPO = Path(__file__).resolve().parent.parent
CONFIGS = REPO / "scripts" / "configs"
SMOKE = CONFIGS / "ppo_smoke.yml"
#: (file, algo, env id) of every entry of every shipped rl-zoo3 hyperparameter file
#: (imitation.yml holds scripts/imitate.py's recipes, not rl-zoo3 entries)
ENTRIES = [
    (path, path.stem.split("_")[0], env_id)
    for path in sorted(CONFIGS.glob("*.yml"))
    if path.stem != "imitation"
    for env_id in yaml.safe_load(path.read_text())
]


@pytest.fixture(autouse=True)
def _in_tmp_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run in the test's tmp dir: a default output folder never lands in the working tree."""
    monkeypatch.chdir(tmp_path)


def _tiny(*params: str) -> list[str]:
    """rl_zoo3.train arguments of a run of 32 steps on a small exploration env."""
    return [
        *("-n", "32", "--eval-freq", "-1", "--device", "cpu"),
        *("-params", "n_steps:16", "batch_size:16", "n_epochs:1", "n_envs:1", *params),
        *("--env-kwargs", "object:'rounded_box'", "R:12", "K:8", "touch_budget:4"),
    ]


@pytest.mark.parametrize(
    ("path", "algo", "env_id"), ENTRIES, ids=[f"{p.stem}-{e}" for p, _, e in ENTRIES]
)
def test_shipped_configs_build_a_model_that_acts(
    tmp_path: Path, path: Path, algo: str, env_id: str
) -> None:
    """rl-zoo3 reads every entry (policy classes, wrappers, schedules) and builds its model."""
    model, saved = build_zoo_model(
        algo, env_id, path, log_folder=tmp_path, hyperparams={"n_envs": 1}
    )
    env = model.get_env()
    try:
        assert type(model).__name__.lower() == algo
        obs = env.reset()
        one = {k: v[0] for k, v in obs.items()}
        learned = LearnedPolicy(model)
        action = learned.act(one)
        space = model.action_space
        assert space.contains(np.asarray(action).astype(space.dtype))
        if env_id == "TactileExploration-v0":
            policy = model.policy
            fe = getattr(policy, "features_extractor", None) or (
                policy.q_net.features_extractor
                if hasattr(policy, "q_net")
                else policy.actor.features_extractor
            )
            assert isinstance(fe, CandidateSetExtractor)  # the candidate network, in every file
            assert learned.size_agnostic == isinstance(space, gym.spaces.Discrete)
            assert saved["env_wrapper"][0] == "tactile_envs.wrappers.EndOnTouchError"
    finally:
        env.close()


def _zoo(module: str, *args: str, cwd: Path) -> str:
    proc = subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        check=False,
    )
    assert proc.returncode == 0, f"{module} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def test_rl_zoo3_trains_the_candidate_policy_and_enjoy_replays_it(tmp_path: Path) -> None:
    """``python -m rl_zoo3.train`` for a few hundred steps, ``python -m rl_zoo3.enjoy`` replays the
    agent, and the saved model is a LearnedPolicy that acts on the env."""
    common = ["--algo", "ppo", "--env", "TactileExploration-v0", "--gym-packages", "tactile_envs"]
    out = _zoo(
        "rl_zoo3.train",
        *common,
        "--conf-file",
        str(SMOKE),
        "--seed",
        "0",
        "-n",
        "256",
        "--eval-freq",
        "-1",
        "--device",
        "cpu",
        "-f",
        str(tmp_path / "logs"),
        "--env-kwargs",
        "object:'rounded_box'",
        "R:12",
        "K:8",
        "touch_budget:4",
        cwd=tmp_path,
    )
    assert "total_timesteps | 256" in out.replace("  ", " ").replace("  ", " ")
    run = tmp_path / "logs" / "ppo" / "TactileExploration-v0_1"
    model_path = run / "TactileExploration-v0.zip"
    assert model_path.is_file()

    replay = _zoo(
        "rl_zoo3.enjoy",
        *common,
        "-f",
        str(tmp_path / "logs"),
        "--no-render",
        "-n",
        "12",
        "--device",
        "cpu",
        cwd=tmp_path,
    )
    assert "Episode Length 4" in replay  # touch_budget 4: three whole episodes
    assert "Mean reward" in replay

    env = gym.make("TactileExploration-v0", object="rounded_box", R=12, K=8, touch_budget=4)
    try:
        policy = LearnedPolicy.load(model_path, env=env)
        assert isinstance(policy.model.policy, CandidateActorCriticPolicy)
        rows = run_episode(env, policy, seed=3)
        assert [r["step"] for r in rows] == [0, 1, 2, 3, 4]
        assert all(np.isfinite(r["chamfer_norm"]) for r in rows)
    finally:
        env.close()
    assert not list(tmp_path.glob("*.zip"))  # everything under the log folder


def _tiny_parent(
    tmp_path: Path, name: str = "a", *extra: str, params: tuple[str, ...] = ()
) -> train_mod.TrainResult:
    assert (
        train_mod.main(
            [
                "--env",
                "TactileExploration-v0",
                "--conf-file",
                str(SMOKE),
                "--out",
                str(tmp_path / name),
                "--name",
                name,
                "--log-folder",
                str(tmp_path / "logs"),
                "--final-eval-episodes",
                "0",
                *extra,
                *_tiny(*params),
            ]
        )
        == 0
    )
    manifest = json.loads((tmp_path / name / f"{name}.json").read_text())
    result = train_mod.TrainResult(manifest)
    result["model_path"] = str(tmp_path / name / f"{name}.zip")
    return result


def test_train_writes_a_verified_pair_with_the_zoo_run(tmp_path: Path) -> None:
    import hashlib
    import zipfile

    result = _tiny_parent(tmp_path)
    # the pair, and the run folder of its checkpoints (none at 32 steps), marked finished
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["a.json", "a.run", "a.zip"]
    assert json.loads((tmp_path / "a" / "a.run" / "run.json").read_text())["finished"] is True
    m = result
    digest = hashlib.sha256(result.model_path.read_bytes()).hexdigest()
    assert m["model_sha256"] == digest and m["model_bytes"] == result.model_path.stat().st_size
    assert m["trainer"] == "rl_zoo3" and m["algo"] == "ppo" and m["seed"] == 0
    assert m["num_timesteps_done"] == m["n_timesteps"] == 32 == m["total_timesteps"]
    assert m["env_kwargs"] == {"object": "rounded_box", "R": 12, "K": 8, "touch_budget": 4}
    assert m["config"]["policy"] == "policies.extractors.CandidateActorCriticPolicy"
    assert m["zoo_command"].startswith("python -m rl_zoo3.train --algo ppo")
    assert m["command"].startswith("python scripts/train.py --env TactileExploration-v0")
    assert m["versions"]["rl_zoo3"] == "2.9.2"
    zoo_model = Path(m["zoo_log_path"]) / "TactileExploration-v0.zip"
    assert zoo_model.read_bytes() == result.model_path.read_bytes()
    written = json.loads((tmp_path / "a" / "a.json").read_text())
    assert LearnedPolicy.load(result.model_path).manifest == written

    # a tampered parent is refused by --init-from unless --no-verify is given (with a warning)
    with zipfile.ZipFile(result.model_path, "a") as zf:
        zf.writestr("extra.txt", "tampered")
    with pytest.raises(ValueError, match=f"records {digest}"):
        train_mod.train("TactileExploration-v0", conf_file=SMOKE, init_from=result.model_path)
    with pytest.warns(UserWarning, match="NOT VERIFIED"):
        child = _tiny_parent(tmp_path, "b", "--init-from", str(result.model_path), "--no-verify")
    assert child["init_from"]["sha256"] != digest


def test_init_from_continues_from_the_parent_and_records_the_lineage(tmp_path: Path) -> None:
    """With learning rate 0 the child's weights are the parent's exactly (rl-zoo3 loaded them);
    the manifest holds the parent's SHA-256, timesteps and command, and the grandparent."""
    from stable_baselines3 import PPO

    parent = _tiny_parent(tmp_path)
    child = _tiny_parent(
        tmp_path, "b", "--init-from", str(parent.model_path), params=("learning_rate:0.0",)
    )
    grandchild = _tiny_parent(tmp_path, "c", "--init-from", str(child.model_path))
    ref = PPO.load(parent.model_path, device="cpu").policy.state_dict()
    got = PPO.load(child.model_path, device="cpu").policy.state_dict()
    assert all(torch.equal(got[k], ref[k]) for k in ref)
    moved = PPO.load(grandchild.model_path, device="cpu").policy.state_dict()
    assert any(not torch.equal(moved[k], ref[k]) for k in ref)  # lr 1e-3 again: it trains

    lineage = grandchild["init_from"]
    assert lineage["sha256"] == child["model_sha256"]
    assert lineage["num_timesteps"] == child["total_timesteps"] == 64
    assert grandchild["total_timesteps"] == 96
    assert lineage["parent"]["sha256"] == parent["model_sha256"]
    assert "--init-from" in lineage["command"]


def test_bad_arguments_are_one_line_errors(tmp_path: Path, capsys) -> None:
    def error_of(*argv: str) -> str:
        with pytest.raises(SystemExit) as info:
            train_mod.main(["--out", str(tmp_path / "x"), *argv])
        assert info.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("train.py: error: ")
        return err[-1]

    assert "no hyperparameter file" in error_of(
        "--env", "TaskGrasp-v0", "--conf-file", str(tmp_path / "missing.yml")
    )
    bad = tmp_path / "bad.yml"
    bad.write_text("TactileExploration-v0: [unclosed\n")
    assert "not valid YAML" in error_of("--env", "TactileExploration-v0", "--conf-file", str(bad))
    assert "'Nope-v0' is not in" in error_of("--env", "Nope-v0", "--conf-file", str(SMOKE))
    env = ("--env", "TactileExploration-v0", "--conf-file", str(SMOKE))
    assert "no model file" in error_of(*env, "--init-from", str(tmp_path / "missing.zip"))
    junk = tmp_path / "junk.zip"
    junk.write_bytes(b"not a zip")
    assert "not a stable-baselines3 model" in error_of(*env, "--init-from", str(junk))
    shipped = REPO / "assets" / "checkpoints" / "exploration_ppo.zip"
    assert "is a 'ppo' model, --algo is 'dqn'" in error_of(
        *env, "--algo", "dqn", "--conf-file", str(CONFIGS / "dqn.yml"), "--init-from", str(shipped)
    )


def test_taskgrasp_trains_through_the_zoo_into_a_grasp_planner(tmp_path: Path) -> None:
    result = train_mod.train(
        "TaskGrasp-v0",
        conf_file=SMOKE,
        out=tmp_path / "tg",
        name="tg",
        log_folder=tmp_path / "logs",
        final_eval_episodes=2,
        zoo_args=["--eval-freq", "-1", "--device", "cpu"],
    )
    assert result["num_timesteps_done"] == 32
    fe = result["final_eval"]
    assert fe["seeds"] == [0, 1] and len(fe["learned"]["per_seed_return"]) == 2
    planner = LearnedGraspPlanner.load(result.model_path)
    try:
        record = planner.plan_trial({"mug": NOVEL_MUGS[0], "task": "delivery", "yaw": 0.3})
        assert record.shape == (25,) and np.isfinite(record).all()
    finally:
        planner.close()


def _final_errors(env: gym.Env, policy, seeds: range) -> np.ndarray:
    return np.array([run_episode(env, policy, seed=s)[-1]["chamfer_norm"] for s in seeds])


@pytest.mark.slow
def test_smoke_training_beats_random_on_its_training_object(tmp_path: Path) -> None:
    """Train the smoke config (~1-2 min), then compare with a random policy on held-out seeds.

    Poses are randomised per seed (``randomize_pose``), so seeds 100.. are placements the agent
    did not train on. The untrained network (same architecture, no updates) is the control that
    shows the gain comes from learning, not from the architecture's inductive bias alone.
    """
    result = train_mod.train(
        "TactileExploration-v0",
        conf_file=SMOKE,
        out=tmp_path / "model",
        log_folder=tmp_path / "logs",
        final_eval_episodes=3,
        zoo_args=["--eval-freq", "1024", "--eval-episodes", "2", "--save-freq", "1024"],
    )
    manifest = json.loads(result.manifest_path.read_text())
    assert manifest["num_timesteps_done"] >= manifest["n_timesteps"] == 2048
    assert result.model_path.stat().st_size < 2 * 1024 * 1024
    run = Path(manifest["zoo_log_path"])
    assert (run / "evaluations.npz").is_file()  # rl-zoo3's EvalCallback ran
    assert any(run.glob("rl_model_*_steps.zip"))  # and its CheckpointCallback
    assert manifest["final_eval"]["seeds"] == [0, 1, 2]

    env = gym.make("TactileExploration-v0", **manifest["env_kwargs"])
    seeds = range(100, 105)
    learned = LearnedPolicy.load(result.model_path, env=env)
    learned_err = _final_errors(env, learned, seeds)
    random_err = _final_errors(env, RandomTouch.for_env(env), seeds)
    untrained, _ = build_zoo_model(
        "ppo", "TactileExploration-v0", SMOKE, log_folder=tmp_path / "untrained"
    )
    untrained.get_env().close()
    untrained_err = _final_errors(env, LearnedPolicy(untrained, env.action_space), seeds)
    env.close()
    print(
        f"final chamfer_norm: learned {learned_err.mean():.4f}, random {random_err.mean():.4f}, "
        f"untrained {untrained_err.mean():.4f}"
    )
    assert learned_err.mean() < random_err.mean()
    assert learned_err.mean() < untrained_err.mean()
