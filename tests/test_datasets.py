"""Offline datasets in Minari's format (policies.datasets, scripts/make_datasets.py): tiny builds
in a temporary Minari root, read back and rerun from their recorded seeds and actions."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

minari = pytest.importorskip("minari")
pytest.importorskip("jax")  # minari.DataCollector needs it (minari[create])

from policies import datasets as D  # noqa: E402

SMALL = dict(R=16, K=16, touch_budget=3)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """One temporary Minari root for the module, with both exploration datasets built."""
    path = tmp_path_factory.mktemp("minari")
    mp = pytest.MonkeyPatch()
    mp.setenv("MINARI_DATASETS_PATH", str(path))
    try:
        for dataset_id in (D.MULTI_FIDELITY_ID, D.ORACLE_ID):
            D.build_dataset(dataset_id, episodes=2, seed=3, env_kwargs=SMALL)
        yield path
    finally:
        mp.undo()


@pytest.fixture()
def in_root(root, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


@pytest.mark.parametrize("dataset_id", [D.MULTI_FIDELITY_ID, D.ORACLE_ID])
def test_episodes_are_the_env_rerun_with_the_recorded_seeds_and_actions(in_root, dataset_id):
    ds = minari.load_dataset(dataset_id)  # offline, by id
    assert ds.total_episodes == 2 and ds.total_steps == 2 * SMALL["touch_budget"]
    meta = D.episode_metadata(ds)
    assert [m["seed"] for m in meta] == [3, 4]
    for i in range(len(ds)):
        ep = ds[i]
        assert ep.terminations[-1] and not ep.truncations.any()
        rerun = D.replay_observations(ds, i)
        assert set(rerun) == set(ep.observations)
        for key, value in rerun.items():
            np.testing.assert_array_equal(value, ep.observations[key], err_msg=key)
        assert meta[i]["rewards_sum"] == pytest.approx(meta[i]["return"])
        assert meta[i]["object"].startswith("suite_")
    # the two exploration datasets share seeds, so objects and placements: the first
    # observation (after the initial touches) is the same, the expert's touches differ after
    other = minari.load_dataset(
        D.ORACLE_ID if dataset_id == D.MULTI_FIDELITY_ID else D.MULTI_FIDELITY_ID
    )
    np.testing.assert_array_equal(other[0].observations["mean"][0], ds[0].observations["mean"][0])


def test_recover_environment_builds_the_env_with_the_recorded_kwargs(in_root):
    ds = D.load_dataset(D.MULTI_FIDELITY_ID)
    kwargs = {**D.EXPLORATION_ENV_KWARGS, **SMALL}
    for eval_env in (False, True):
        env = ds.recover_environment(eval_env=eval_env)
        try:
            assert env.spec.id == D.EXPLORATION_ENV_ID
            assert env.spec.kwargs == kwargs
            assert env.unwrapped.R == 16 and env.unwrapped.K == 16
            assert env.observation_space == ds.observation_space
            assert env.action_space == ds.action_space
        finally:
            env.close()
    info = ds.storage.metadata["tactile_envs"]
    assert info["env_id"] == D.EXPLORATION_ENV_ID
    assert info["env_version"] == int(D.EXPLORATION_ENV_ID.rsplit("-v", 1)[1])
    assert info["env_kwargs"] == kwargs and info["policy"] == "multi_fidelity"
    assert info["episode_seeds"] == [3, 4]
    assert ds.storage.metadata["algorithm_name"] == "multi_fidelity"


def test_an_unknown_id_names_the_built_ones(in_root):
    with pytest.raises(ValueError) as err:
        D.load_dataset("tactile-envs/exploration/nope-v0")
    text = str(err.value)
    assert "'tactile-envs/exploration/nope-v0'" in text
    assert D.MULTI_FIDELITY_ID in text and D.ORACLE_ID in text
    assert str(in_root) in text


def test_existing_ids_are_refused_skipped_or_replaced(in_root):
    with pytest.raises(FileExistsError, match="--overwrite"):
        D.build_dataset(D.MULTI_FIDELITY_ID, episodes=1, env_kwargs=SMALL)
    kept = D.build_dataset(D.MULTI_FIDELITY_ID, episodes=1, env_kwargs=SMALL, if_exists="skip")
    assert kept.total_episodes == 2
    with pytest.raises(ValueError, match="unknown dataset id"):
        D.build_dataset("tactile-envs/exploration/other-v0")


def test_overwrite_replaces_the_dataset_and_the_script_refuses_then_resumes(
    tmp_path, monkeypatch, capsys
):
    from tactile_scripts import make_datasets

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    D.build_dataset(D.MULTI_FIDELITY_ID, episodes=1, env_kwargs=SMALL)
    new = D.build_dataset(
        D.MULTI_FIDELITY_ID, episodes=2, seed=7, env_kwargs=SMALL, if_exists="overwrite"
    )
    assert new.total_episodes == 2
    assert [m["seed"] for m in D.episode_metadata(new)] == [7, 8]
    assert sorted(minari.list_local_datasets()) == [D.MULTI_FIDELITY_ID]
    argv = ["--root", str(tmp_path), "--datasets", "multi_fidelity", "--quiet"]
    assert make_datasets.main(argv) == 2
    assert "already built" in capsys.readouterr().err
    assert make_datasets.main([*argv, "--resume"]) == 0
    assert "exists, skipped" in capsys.readouterr().out


def test_labelled_states_and_behaviour_cloning(in_root):
    ds = D.load_dataset(D.ORACLE_ID)
    states = D.to_labelled_states(ds)
    assert len(states) == ds.total_steps
    np.testing.assert_array_equal(states.actions, np.concatenate([ep.actions for ep in ds]))
    np.testing.assert_array_equal(states.observations["mean"][0], ds[0].observations["mean"][0])
    net = {
        "features_extractor_kwargs": {"hidden": 16, "context_dim": 16, "grid": "pool", "pool": 2},
        "vf_arch": [16],
    }
    model, log = D.behaviour_clone(ds, holdout=1, epochs=3, batch_size=4, policy_kwargs=net)
    assert len(log["losses"]) == 3 and all(np.isfinite(log["losses"]))
    assert log["train_states"] == SMALL["touch_budget"] and log["heldout_states"] == 3
    assert 0.0 <= log["heldout_agreement"] <= 1.0
    model.get_env().close()


def test_train_bc_prints_the_loss_and_the_clone_against_random(in_root, capsys):
    from tactile_scripts import train_bc

    argv = ["--epochs", "2", "--holdout", "1", "--eval-episodes", "1", "--batch-size", "2"]
    assert train_bc.main(argv) == 0
    out = capsys.readouterr().out
    assert "epoch 2: loss" in out and "held-out" in out
    for name in ("bc", "random", "expert (multi_fidelity)"):
        assert f"  {name} " in out
    with pytest.raises(SystemExit):
        train_bc.main(["--dataset", "tactile-envs/exploration/nope-v0"])
    assert D.MULTI_FIDELITY_ID in capsys.readouterr().err


# the recorded grasp is executed again after its attempt: a different score warns
@pytest.mark.filterwarnings("error::RuntimeWarning:policies.datasets")
def test_the_grasp_dataset_records_the_demonstrators_best_grasp(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    # measured: about 3 s of physics per trial here (a mug scene built, one attempt, the
    # recorded grasp), 5 s for the whole test on a quiet 2-core machine
    ds = D.build_dataset(D.DEMONSTRATOR_ID, episodes=2, seed=0, policy_kwargs={"max_attempts": 1})
    assert ds.total_episodes == 2 and ds.total_steps == 2  # one grasp per trial
    assert ds.action_space.shape == (14,)
    meta = D.episode_metadata(ds)
    for i, m in enumerate(meta):
        assert m["seed"] == i and m["attempts"] == 1
        assert m["mug"].startswith("suite:") and m["task"] in ("transportation", "delivery")
        assert ds[i].rewards[0] == pytest.approx(m["return"])
        assert ds[i].actions.shape == (1, 14) and ds.action_space.contains(ds[i].actions[0])
    rerun = D.replay_observations(ds, 0)
    for key, value in rerun.items():
        np.testing.assert_array_equal(value, ds[0].observations[key], err_msg=key)
    env = ds.recover_environment()
    try:
        registered = gymnasium.spec(D.GRASP_ENV_ID).kwargs
        assert env.spec.id == D.GRASP_ENV_ID
        assert env.spec.kwargs == {**registered, **D.GRASP_ENV_KWARGS}
    finally:
        env.close()
