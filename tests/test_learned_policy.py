"""policies.learned.LearnedPolicy on the shipped checkpoints (one per env)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from _checkpoints import manifest_fixture, shipped_manifest

import tactile_envs  # noqa: F401
from policies import make_policy, run_episode
from policies.learned import LearnedPolicy, load_sb3_model, read_manifest

REPO = Path(__file__).resolve().parent.parent
CHECKPOINT = REPO / "assets" / "checkpoints" / "exploration_ppo.zip"

manifest = manifest_fixture(CHECKPOINT)


@pytest.fixture(scope="module")
def env(manifest: dict) -> gym.Env:
    kw = dict(manifest["env_kwargs"])
    kw.update(object="ellipsoid", touch_budget=3)  # an object it did not train on
    e = gym.make("TactileExploration-v0", **kw)
    yield e
    e.close()


#: One shipped checkpoint per env, each with the manifest train.py wrote.
CHECKPOINTS = {
    "TactileExploration-v0": CHECKPOINT,
    "TaskGrasp-v0": REPO / "assets" / "checkpoints" / "taskgrasp_ppo.zip",
}


@pytest.mark.parametrize("env_id", sorted(CHECKPOINTS))
def test_checkpoint_is_small_and_its_manifest_reproducible(env_id: str) -> None:
    path = CHECKPOINTS[env_id]
    manifest = shipped_manifest(path)
    assert manifest["env_id"] == env_id
    assert path.stat().st_size < 2 * 1024 * 1024
    assert manifest["model_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert manifest["command"].startswith("python scripts/train.py ")
    assert isinstance(manifest["seed"], int)
    assert manifest["algo"] in ("ppo", "maskable_ppo", "dqn", "sac", "a2c")
    # trained to the end, or stopped by the wall-clock limit the manifest records
    assert manifest["num_timesteps_done"] >= manifest["n_timesteps"] or (
        manifest["stopped_by_time_limit"] and manifest["time_limit_s"] > 0
    )
    parent = manifest.get("init_from")
    if parent:  # continued from an earlier run: the lineage can be repeated command by command
        assert parent["command"].startswith("python scripts/train.py ")
        assert len(parent["sha256"]) == 64
        assert (
            manifest["total_timesteps"] == parent["num_timesteps"] + manifest["num_timesteps_done"]
        )
    # rl-zoo3's hyperparameter file holds the settings these checkpoints were trained with
    zoo = yaml.safe_load((REPO / "scripts" / "configs" / "ppo.yml").read_text())[env_id]
    cfg = manifest["config"]
    assert zoo["env_kwargs"] == manifest["env_kwargs"]
    assert zoo["policy"].rsplit(".", 1)[-1] == cfg["policy"]
    assert zoo["policy_kwargs"] == cfg["policy_kwargs"]
    assert zoo["n_envs"] == cfg["n_envs"]
    scale = {"tactile_envs.wrappers.ScaleReward": {"scale": cfg["reward_scale"]}}
    assert (scale in zoo.get("env_wrapper", [])) == (cfg["reward_scale"] != 1.0)
    skip = {"n_timesteps", "policy", "policy_kwargs", "n_envs", "env_kwargs", "env_wrapper"}
    for key, value in zoo.items():
        if key not in skip:
            assert cfg[key] == value, key
    if env_id == "TactileExploration-v0":
        for obj in ("duck", "bunny", "spot"):  # held out for evaluation
            assert obj not in json.dumps(manifest["env_kwargs"]["object"])
    else:  # trained on the training mugs, evaluated on the novel ones
        assert manifest["env_kwargs"]["mugs"] == "training"
        assert manifest["eval_env_kwargs"]["mugs"] == "novel"


def test_loads_and_returns_valid_deterministic_actions(env: gym.Env, manifest: dict) -> None:
    policy = LearnedPolicy.load(CHECKPOINT, env=env)
    expected = {"ppo": "PPO", "maskable_ppo": "MaskablePPO", "dqn": "DQN", "sac": "SAC"}
    assert type(policy.model).__name__ == expected.get(manifest["algo"], manifest["algo"].upper())
    obs, _ = env.reset(seed=0)
    actions = []
    for _ in range(3):
        a = policy.act(obs)
        assert isinstance(a, int) and 0 <= a < env.action_space.n
        assert obs["candidate_mask"][a] == 1
        assert policy.act(obs) == a  # deterministic
        actions.append(a)
        obs, *_ = env.step(a)
    # the same seed replays the same episode
    obs, _ = env.reset(seed=0)
    again = []
    for _ in range(3):
        again.append(policy.act(obs))
        obs, *_ = env.step(again[-1])
    assert again == actions


def test_masked_candidates_are_never_chosen(env: gym.Env) -> None:
    policy = LearnedPolicy.load(CHECKPOINT, env=env)
    obs, _ = env.reset(seed=1)
    best = policy.act(obs)
    obs["candidate_mask"] = obs["candidate_mask"].copy()
    obs["candidate_mask"][best] = 0
    assert policy.act(obs) != best


def test_make_policy_and_run_episode(env: gym.Env) -> None:
    policy = make_policy(f"learned:{CHECKPOINT}", env, seed=0)
    assert isinstance(policy, LearnedPolicy)
    rows = run_episode(env, policy, seed=2)
    assert [r["step"] for r in rows] == [0, 1, 2, 3]
    assert all(np.isfinite(r["chamfer_norm"]) for r in rows)


def test_other_grid_and_candidate_counts(manifest: dict) -> None:
    """The candidate scorer is size-agnostic: the checkpoint runs at another K and R."""
    e = gym.make("TactileExploration-v0", object="sphere", R=16, K=24, touch_budget=2)
    try:
        policy = LearnedPolicy.load(CHECKPOINT, env=e)
        assert policy.size_agnostic
        obs, _ = e.reset(seed=0)
        a = policy.act(obs)
        assert 0 <= a < 24
    finally:
        e.close()


def test_bad_uses_raise(tmp_path: Path, manifest: dict) -> None:
    with pytest.raises(ValueError, match="no saved model"):
        LearnedPolicy.load(tmp_path / "nothing.zip")
    point = gym.make(
        "TactileExploration-v0", object="sphere", R=16, K=24, touch_budget=2, action_type="point"
    )
    with pytest.raises(ValueError, match="action_type"):
        LearnedPolicy.load(CHECKPOINT, env=point)
    with pytest.raises(ValueError, match="algo must be one of"):
        load_sb3_model(CHECKPOINT, algo="muzero")
    # the manifest path works as well as the model path
    model, man = load_sb3_model(CHECKPOINT.with_suffix(".json"))
    assert man == manifest and model.action_space.n == manifest["env_kwargs"]["K"]
    with pytest.raises(NotImplementedError, match="act"):
        LearnedPolicy(model).choose()


# ---------------------------------------------------------------------- checkpoint integrity
@pytest.fixture()
def copied_checkpoint(tmp_path: Path) -> Path:
    import shutil

    for suffix in (".zip", ".json"):
        shutil.copy(CHECKPOINT.with_suffix(suffix), tmp_path / f"ck{suffix}")
    return tmp_path / "ck.zip"


@pytest.mark.parametrize("path", sorted(CHECKPOINTS.values()), ids=lambda p: p.stem)
def test_shipped_checkpoints_verify(path: Path) -> None:
    model, manifest = load_sb3_model(path, verify=True)
    assert manifest["model_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert model.action_space.n >= 2


def test_a_checkpoint_cut_by_100_bytes_is_a_clear_error_naming_it(copied_checkpoint: Path) -> None:
    data = copied_checkpoint.read_bytes()
    copied_checkpoint.write_bytes(data[:-100])
    with pytest.raises(ValueError, match=r"ck\.zip.* has SHA-256 .* records"):
        LearnedPolicy.load(copied_checkpoint)
    # without the hash check the damaged archive itself is reported, with the file name
    with pytest.warns(UserWarning, match="NOT VERIFIED"):
        with pytest.raises(ValueError, match=r"model file .*ck\.zip.*damaged or truncated"):
            LearnedPolicy.load(copied_checkpoint, verify=False)
    copied_checkpoint.with_suffix(".json").unlink()  # and without a manifest at all
    with pytest.raises(ValueError, match=r"ck\.zip.*damaged or truncated"):
        LearnedPolicy.load(copied_checkpoint)


def test_a_tampered_checkpoint_fails_verification_naming_both_hashes(
    copied_checkpoint: Path,
) -> None:
    import zipfile

    with zipfile.ZipFile(copied_checkpoint, "a") as zf:  # still a valid SB3 archive
        zf.writestr("extra.txt", "tampered")
    recorded = json.loads(copied_checkpoint.with_suffix(".json").read_text())["model_sha256"]
    actual = hashlib.sha256(copied_checkpoint.read_bytes()).hexdigest()
    with pytest.raises(ValueError) as info:
        LearnedPolicy.load(copied_checkpoint)
    assert recorded in str(info.value) and actual in str(info.value)
    assert str(copied_checkpoint) in str(info.value)
    with pytest.warns(UserWarning, match="NOT VERIFIED"):
        policy = LearnedPolicy.load(copied_checkpoint, verify=False)
    assert policy.manifest["model_sha256"] == recorded


def test_a_manifest_with_bad_json_is_an_error_naming_it(copied_checkpoint: Path) -> None:
    mpath = copied_checkpoint.with_suffix(".json")
    mpath.write_text(mpath.read_text()[:-40])
    with pytest.raises(ValueError, match=r"manifest .*ck\.json.* is not valid JSON"):
        LearnedPolicy.load(copied_checkpoint)
    with pytest.raises(ValueError, match=r"ck\.json"):
        read_manifest(copied_checkpoint)


def test_a_save_killed_between_its_two_renames_loads_as_the_new_pair(
    copied_checkpoint: Path,
) -> None:
    """Replace the exploration checkpoint by the TaskGrasp one, killed after the model's rename:
    the model loads with its own (TaskGrasp) manifest, verified, not the old exploration one."""
    from _killed_save import KILLED, killed_save

    new = CHECKPOINTS["TaskGrasp-v0"]
    # killed before its third rename: the manifest's, after the model's
    assert killed_save(copied_checkpoint, new, new.with_suffix(".json"), 2) == KILLED
    assert copied_checkpoint.read_bytes() == new.read_bytes()
    old_json = json.loads(copied_checkpoint.with_suffix(".json").read_text())
    assert old_json["env_id"] == "TactileExploration-v0"  # the rename of the manifest never ran
    policy = LearnedPolicy.load(copied_checkpoint)
    assert policy.manifest["env_id"] == "TaskGrasp-v0"
    assert policy.manifest["model_sha256"] == hashlib.sha256(new.read_bytes()).hexdigest()
    assert policy.model.action_space == load_sb3_model(new)[0].action_space
