"""scripts/train.py: config validation, and the smoke config learning (measured against random)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import tactile_envs  # noqa: F401
from policies import RandomTouch, run_episode
from policies.learned import LearnedPolicy
from tactile_scripts import train as train_mod

REPO = Path(__file__).resolve().parent.parent
SMOKE = REPO / "scripts" / "configs" / "exploration_smoke.yaml"
CONFIGS = sorted((REPO / "scripts" / "configs").glob("*.yaml"))


def _write(tmp_path: Path, settings: dict, env_id: str = "TactileExploration-v0") -> Path:
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump({env_id: settings}))
    return path


def _smoke_settings() -> dict:
    return yaml.safe_load(SMOKE.read_text())["TactileExploration-v0"]


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_shipped_configs_validate(path: Path) -> None:
    data = yaml.safe_load(path.read_text())
    for env_id in data:
        got_id, cfg = train_mod.load_config(path, env_id)
        assert got_id == env_id
        assert cfg["algo"] in train_mod.ALGOS
        assert cfg["n_timesteps"] >= 1


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_shipped_configs_build_a_model_that_acts(path: Path) -> None:
    """Every config builds its algorithm and policy (no training, no env reset)."""
    env_id, cfg = train_mod.load_config(path)
    if cfg["algo"] == "maskable_ppo":
        pytest.importorskip("sb3_contrib")
    env = train_mod.make_env(env_id, cfg["env_kwargs"], n_envs=1, seed=0)
    try:
        model = train_mod.build_model(cfg, env, seed=0)
        assert type(model).__name__.lower() == cfg["algo"].replace("_", "")
        space = env.observation_space
        space.seed(0)
        obs = space.sample()
        if "candidate_mask" in obs:
            obs["candidate_mask"][:] = 1
        action, _ = model.predict(obs, deterministic=True)
        assert env.action_space.contains(np.asarray(action).astype(env.action_space.dtype))
        learned = LearnedPolicy(model, env.action_space).act(obs)
        assert env.action_space.contains(np.asarray(learned).astype(env.action_space.dtype))
        if env_id == "TactileExploration-v0" and isinstance(env.action_space, gym.spaces.Discrete):
            from policies.extractors import CandidateSetExtractor

            assert LearnedPolicy(model, env.action_space).size_agnostic
            fe = getattr(model.policy, "features_extractor", None) or model.q_net.features_extractor
            assert isinstance(fe, CandidateSetExtractor)
    finally:
        env.close()


@pytest.mark.parametrize(
    ("edit", "bad_key"),
    [
        ({"lerning_rate": 1e-3}, "'lerning_rate'"),  # misspelt hyperparameter
        ({"buffer_size": 100}, "'buffer_size'"),  # a DQN key in a PPO config
        ({"algo": "ppo2"}, "'algo'"),
        ({"n_timesteps": -5}, "'n_timesteps'"),
        ({"n_timesteps": "lots"}, "'n_timesteps'"),
        ({"seed": 3}, "'seed'"),  # set on the command line, not in the config
        ({"vec_env": "threads"}, "'vec_env'"),
        ({"reward_scale": 0}, "'reward_scale'"),
        ({"policy": "TransformerPolicy"}, "'policy'"),
        ({"learning_rate": "fast"}, "'learning_rate'"),
        ({"env_kwargs": {"object": "duck", "objekt": "cup"}}, "env_kwargs.objekt"),
        (
            {"policy_kwargs": {"features_extractor_kwargs": {"hiden": 8}}},
            "features_extractor_kwargs.hiden",
        ),
        ({"policy_kwargs": {"activation_fn": "swish"}}, "activation_fn"),
    ],
)
def test_malformed_config_names_the_bad_key(tmp_path: Path, edit: dict, bad_key: str) -> None:
    settings = {**_smoke_settings(), **edit}
    path = _write(tmp_path, settings)
    with pytest.raises(ValueError, match=bad_key.replace("(", r"\(")) as info:
        train_mod.load_config(path)
    assert isinstance(info.value, train_mod.ConfigError)


def test_config_file_level_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        train_mod.load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("TactileExploration-v0: [unclosed\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        train_mod.load_config(bad)
    with pytest.raises(ValueError, match="unknown env id 'Nope-v0'"):
        train_mod.load_config(_write(tmp_path, _smoke_settings(), env_id="Nope-v0"))
    path = _write(tmp_path, _smoke_settings())
    with pytest.raises(ValueError, match="not in config"):
        train_mod.load_config(path, "TaskGrasp-v0")
    # the command line reports the same error before building anything
    with pytest.raises(ValueError, match="'lerning_rate'"):
        train_mod.main(
            ["--config", str(_write(tmp_path, {**_smoke_settings(), "lerning_rate": 1}))]
        )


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
        SMOKE, seed=0, out=tmp_path / "model", log_dir=tmp_path / "logs", progress=False
    )
    manifest = json.loads(result.manifest_path.read_text())
    assert manifest["seed"] == 0 and manifest["algo"] == "ppo"
    assert manifest["num_timesteps_done"] >= manifest["n_timesteps"] == 2048
    assert "scripts/train.py" in manifest["command"]
    assert manifest["versions"]["stable-baselines3"].startswith("2.")
    assert result.model_path.stat().st_size < 2 * 1024 * 1024
    assert (tmp_path / "logs" / "eval" / "evaluations.npz").is_file()  # EvalCallback ran
    assert any((tmp_path / "logs" / "checkpoints").glob("*.zip"))  # CheckpointCallback ran
    if train_mod._has_tensorboard():
        assert any((tmp_path / "logs" / "tb").rglob("events.out.tfevents*"))

    env = gym.make("TactileExploration-v0", **manifest["env_kwargs"])
    seeds = range(100, 105)
    learned = LearnedPolicy.load(result.model_path, env=env)
    learned_err = _final_errors(env, learned, seeds)
    random_err = _final_errors(env, RandomTouch.for_env(env), seeds)

    from stable_baselines3 import PPO

    cfg = manifest["config"]
    untrained = PPO(
        train_mod._policy(cfg["policy"], "test"),
        env,
        seed=0,
        policy_kwargs=train_mod._policy_kwargs(cfg["policy_kwargs"], "test"),
        device="cpu",
    )
    untrained_err = _final_errors(env, LearnedPolicy(untrained, env.action_space), seeds)
    env.close()
    print(
        f"final chamfer_norm: learned {learned_err.mean():.4f}, random {random_err.mean():.4f}, "
        f"untrained {untrained_err.mean():.4f}"
    )
    assert learned_err.mean() < random_err.mean()
    assert learned_err.mean() < untrained_err.mean()


def _tiny_settings(**over) -> dict:
    s = _smoke_settings()
    s.update(
        n_timesteps=32,
        n_steps=16,
        batch_size=16,
        n_epochs=1,
        n_envs=1,
        eval_freq=0,
        save_freq=0,
        final_eval_episodes=0,
    )
    s["env_kwargs"] = {**s["env_kwargs"], "R": 12, "K": 8, "touch_budget": 4}
    s.update(over)
    return s


def test_init_from_continues_from_the_parent_weights(tmp_path: Path) -> None:
    """``--init-from`` loads the parent's parameters exactly and records the lineage."""
    import torch

    cfg = _write(tmp_path, _tiny_settings())
    parent = train_mod.train(cfg, seed=0, out=tmp_path / "a", name="a", progress=False)
    # loading into a freshly built model (another seed, so other initial weights) copies them all
    _, c = train_mod.load_config(cfg)
    env = train_mod.make_env("TactileExploration-v0", c["env_kwargs"], n_envs=1, seed=0)
    try:
        fresh = train_mod.build_model(c, env, seed=7)
        from stable_baselines3 import PPO

        ref = PPO.load(parent.model_path, device="cpu").policy.state_dict()
        before = fresh.policy.state_dict()
        assert any(not torch.equal(before[k], ref[k]) for k in ref)
        train_mod._load_parent(fresh, train_mod._parent_model(parent.model_path, "ppo"))
        after = fresh.policy.state_dict()
        assert all(torch.equal(after[k], ref[k]) for k in ref)
    finally:
        env.close()

    child = train_mod.main(
        [
            "--config",
            str(cfg),
            "--out",
            str(tmp_path / "b"),
            "--name",
            "b",
            "--no-progress",
            "--init-from",
            str(parent.model_path),
            "--log-dir",
            str(tmp_path / "logs_b"),
        ]
    )
    assert child == 0
    m = json.loads((tmp_path / "b" / "b.json").read_text())
    assert m["init_from"]["sha256"] == parent["model_sha256"]
    assert m["init_from"]["num_timesteps"] == parent["num_timesteps_done"]
    assert m["total_timesteps"] == parent["num_timesteps_done"] + m["num_timesteps_done"]
    assert "--init-from" in m["command"]


def test_init_from_bad_files_raise_clear_errors(tmp_path: Path) -> None:
    cfg = _write(tmp_path, _tiny_settings())
    with pytest.raises(FileNotFoundError, match="no model file"):
        train_mod.train(cfg, out=tmp_path / "x", init_from=tmp_path / "missing.zip")
    junk = tmp_path / "junk.zip"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a stable-baselines3 model"):
        train_mod.train(cfg, out=tmp_path / "x", init_from=junk)
    # another architecture: the shipped 64-wide exploration model into the 32-wide tiny config
    shipped = REPO / "assets" / "checkpoints" / "exploration_ppo.zip"
    with pytest.raises(ValueError, match="does not match the config's algorithm and policy"):
        train_mod.train(cfg, out=tmp_path / "x", init_from=shipped, progress=False)


def test_model_and_manifest_are_one_verified_pair(tmp_path: Path) -> None:
    """train() leaves exactly NAME.zip + NAME.json, the manifest holding the model's SHA-256; a
    tampered parent is refused by --init-from unless --no-verify is given."""
    import hashlib
    import zipfile

    cfg = _write(tmp_path, _tiny_settings())
    result = train_mod.train(cfg, seed=0, out=tmp_path / "a", name="a", progress=False)
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["a.json", "a.zip"]
    manifest = json.loads(result.manifest_path.read_text())
    digest = hashlib.sha256(result.model_path.read_bytes()).hexdigest()
    assert manifest["model_sha256"] == digest == result["model_sha256"]
    assert manifest["model_bytes"] == result.model_path.stat().st_size
    assert LearnedPolicy.load(result.model_path).manifest == manifest

    with zipfile.ZipFile(result.model_path, "a") as zf:
        zf.writestr("extra.txt", "tampered")
    with pytest.raises(ValueError, match=f"records {digest}"):
        train_mod.train(cfg, out=tmp_path / "b", init_from=result.model_path, progress=False)
    with pytest.warns(UserWarning, match="NOT VERIFIED"):
        child = train_mod.train(
            cfg, out=tmp_path / "b", init_from=result.model_path, progress=False, verify=False
        )
    assert child["init_from"]["sha256"] != digest
