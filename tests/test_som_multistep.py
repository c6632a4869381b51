"""Grasp records, dataset files, multi-step codebook (Fig. 4.3/4.4, Eq. 4.11) and its update."""

from __future__ import annotations

import json

import numpy as np
import pytest

from policies.som import (
    FIELD_SLICES,
    GRASP_RECORD_DIM,
    GRASP_RECORD_FIELDS,
    NOVEL_MUG_DIMENSIONS,
    STEP_FIELDS,
    TRAINING_MUG_DIMENSIONS,
    GraspCodebook,
    GraspDataset,
    MultiStepSOM,
    StepScaler,
    load_grasp_dataset,
    novel_grasp_record,
    pack_grasp_record,
    save_grasp_dataset,
    two_k_rule,
    unpack_grasp_record,
)


@pytest.fixture(scope="module")
def dataset(grasp_dataset):
    return grasp_dataset(0, 12)


@pytest.fixture(scope="module")
def fitted(dataset):
    return MultiStepSOM().fit(dataset)


def _record(**over):
    base = dict(
        task="delivery",
        approach=[2.0, 0.0, 0.0],
        object_dims=[0.08, 0.08, 0.1],
        joint_init=[0.0, 0.1, 0.1, 0.1],
        finger_velocity=[1.0, 1.0, 0.9],
        hand_position=[-0.07, 0.0, 0.0],
        hand_quaternion=[-1.0, 0.0, 0.0, 0.0],
        strain_gauge=[0.3, 0.3, 0.3],
    )
    base.update(over)
    return pack_grasp_record(**base)


# -- records --------------------------------------------------------------------------------
def test_record_schema_pack_unpack():
    assert GRASP_RECORD_DIM == 25 == sum(n for _, n in GRASP_RECORD_FIELDS)
    r = _record()
    assert r.shape == (25,)
    np.testing.assert_array_equal(r[FIELD_SLICES["task"]], [0.0, 1.0])  # delivery = [0, 1]
    np.testing.assert_array_equal(r[FIELD_SLICES["approach"]], [1.0, 0.0, 0.0])  # normalised
    np.testing.assert_array_equal(r[FIELD_SLICES["hand_quaternion"]], [1.0, 0, 0, 0])  # w >= 0
    parts = unpack_grasp_record(r)
    assert list(parts) == [name for name, _ in GRASP_RECORD_FIELDS]
    np.testing.assert_array_equal(np.concatenate(list(parts.values())), r)
    two = unpack_grasp_record(np.vstack([r, r]))
    assert two["object_dims"].shape == (2, 3)


@pytest.mark.parametrize(
    "over, match",
    [
        ({"approach": [0, 0, 0]}, "approach"),
        ({"object_dims": [0.08, -0.1, 0.1]}, "object_dims"),
        ({"joint_init": [0.0, 0.1]}, "joint_init"),
        ({"task": "pouring"}, "unknown task"),
        ({"task": [1.0, 1.0]}, "one-hot"),
        ({"hand_quaternion": [0, 0, 0, 0]}, "quaternion"),
        ({"strain_gauge": [0.0, np.nan, 0.0]}, "strain_gauge"),
    ],
)
def test_record_errors(over, match):
    with pytest.raises((ValueError, TypeError), match=match):
        _record(**over)


def test_step_scaler_equalises_field_groups(dataset):
    sc = StepScaler(STEP_FIELDS["object_kinematics"]).fit(dataset.records)
    F = sc.transform(dataset.records)
    pos = 0
    for name in STEP_FIELDS["object_kinematics"]:
        n = FIELD_SLICES[name].stop - FIELD_SLICES[name].start
        block = F[:, pos : pos + n]
        assert np.sum(block.var(axis=0)) == pytest.approx(1.0)  # unit total variance per group
        pos += n
    raw = sc.inverse_transform(F)
    np.testing.assert_allclose(raw, dataset.records[:, sc.columns_], atol=1e-12)


def test_dataset_save_load_and_errors(tmp_path, dataset):
    path = save_grasp_dataset(tmp_path / "grasps.npz", dataset)
    back = load_grasp_dataset(path)
    np.testing.assert_array_equal(back.records, dataset.records)
    np.testing.assert_array_equal(back.object_names, dataset.object_names)
    assert back.task_names == dataset.task_names and back.metadata == {"source": "synthetic"}
    assert [p.name for p in tmp_path.iterdir()] == ["grasps.npz"]  # no temp file left

    with pytest.raises(FileNotFoundError, match="missing.npz"):
        load_grasp_dataset(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz.*not a readable"):
        load_grasp_dataset(junk)
    # a wrong schema version
    hdr = {"kind": "tactile_envs.grasp_dataset", "schema_version": 99}
    bad = tmp_path / "v99.npz"
    np.savez(bad, header=np.asarray(json.dumps(hdr)), records=dataset.records)
    with pytest.raises(ValueError, match="v99.npz.*schema_version 99"):
        load_grasp_dataset(bad)
    # the right version but a missing array
    hdr["schema_version"] = 1
    np.savez(bad, header=np.asarray(json.dumps(hdr)), records=dataset.records)
    with pytest.raises(ValueError, match="missing array.*object_names"):
        load_grasp_dataset(bad)
    # a codebook file is not a dataset
    cb_path = MultiStepSOM().fit(dataset).codebook_.save(tmp_path / "cb.npz")
    with pytest.raises(ValueError, match="not 'tactile_envs.grasp_dataset'"):
        load_grasp_dataset(cb_path)


def test_dataset_append_and_validation(dataset):
    bigger = dataset.append(_record(), "sushi")
    assert len(bigger) == len(dataset) + 1 and bigger.object_names[-1] == "sushi"
    with pytest.raises(ValueError, match="object_names"):
        GraspDataset(dataset.records, dataset.object_names[:-1])


# -- multi-step codebook ----------------------------------------------------------------------
def test_two_k_rule_base_2():
    assert [two_k_rule(n) for n in (1, 2, 3, 8, 9, 96, 576)] == [1, 1, 2, 3, 4, 7, 10]


def test_codebook_structure(fitted, dataset):
    cb = fitted.codebook_
    np.testing.assert_allclose(np.sort(cb.task_weights, axis=0), [[0, 0], [1, 1]], atol=1e-12)
    # 4 handle orientations per task -> 4 approach neurons per task (within 20 deg growing)
    assert np.bincount(cb.direction_parent).tolist() == [4, 4]
    assert cb.n_leaves == fitted.n_leaves_ == cb.leaf_records.shape[0]
    assert cb.leaf_counts.sum() == len(dataset)
    # every leaf's representative grasp belongs to its task and direction (Eq. 4.11 links)
    kt = cb.leaf_task()
    np.testing.assert_array_equal(
        np.argmax(cb.leaf_records[:, FIELD_SLICES["task"]], axis=1),
        np.argmax(cb.task_weights[kt], axis=1),
    )
    a = cb.leaf_records[:, FIELD_SLICES["approach"]]
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0)
    q = cb.leaf_records[:, FIELD_SLICES["hand_quaternion"]]
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)


def test_training_record_routes_to_its_own_task_and_direction(fitted, dataset):
    cb = fitted.codebook_
    names = np.asarray(dataset.task_names)
    for i in range(0, len(dataset), 7):
        r = dataset.records[i]
        kt, kd, kl = cb.route(r)
        assert np.argmax(cb.task_weights[kt]) == np.argmax(r[FIELD_SLICES["task"]])
        cos = cb.direction_weights[kd] @ r[FIELD_SLICES["approach"]]
        assert cos > np.cos(np.deg2rad(10))  # its own approach direction
        assert cb.leaf_parent[kl] == kd and kl == fitted.labels_[i]
    assert names[np.argmax(cb.task_weights[0])] in dataset.task_names


def test_select_novel_object_down_three_steps(fitted):
    for name, dims in NOVEL_MUG_DIMENSIONS.items():
        for task in ("transportation", "delivery"):
            cands = fitted.select(task, dims, approach=[0.0, 1.0, 0.0], n_candidates=4)
            assert len(cands) == 4
            d = [c.distance for c in cands]
            assert d == sorted(d)
            for c in cands:
                f = c.fields()
                assert np.argmax(f["task"]) == ("transportation", "delivery").index(task)
                assert f["approach"] @ np.array([0, 1, 0]) > 0.95
            # the best leaf's dims are the nearest of all leaves of that branch
            best = cands[0].fields()["object_dims"]
            assert np.abs(best - np.asarray(dims)).max() < 0.02, name
    # without an approach: every direction of the task is searched
    all_dirs = fitted.select(0, NOVEL_MUG_DIMENSIONS["piglet"], n_candidates=50)
    assert len({c.direction_index for c in all_dirs}) == 4


def test_select_prefers_the_matching_training_mug(fitted):
    # a query with a training mug's exact dims returns a leaf built from that mug's dims
    for mug in ("doraemon", "pluto"):
        dims = np.asarray(TRAINING_MUG_DIMENSIONS[mug])
        best = fitted.select("delivery", dims, approach=[1, 0, 0], n_candidates=1)[0]
        assert np.abs(best.fields()["object_dims"] - dims).max() < 0.005


def test_codebook_save_load_round_trip_and_errors(tmp_path, fitted):
    cb = fitted.codebook_
    path = cb.save(tmp_path / "codebook.npz")
    back = GraspCodebook.load(path)
    for attr in ("task_weights", "direction_weights", "leaf_weights", "leaf_records"):
        np.testing.assert_array_equal(getattr(back, attr), getattr(cb, attr))
    q = dict(task="delivery", object_dims=NOVEL_MUG_DIMENSIONS["sushi"], approach=[1, 0, 0])
    a = [c.leaf_index for c in cb.select(**q)]
    b = [c.leaf_index for c in back.select(**q)]
    assert a == b
    # an estimator restored from the file rebuilds the same codebook
    est = MultiStepSOM.from_codebook(back)
    np.testing.assert_array_equal(est.codebook_.leaf_records, cb.leaf_records)

    with pytest.raises(FileNotFoundError, match="nope.npz"):
        GraspCodebook.load(tmp_path / "nope.npz")
    with pytest.raises(ValueError, match=r"\.npz"):
        cb.save(tmp_path / "codebook.json")
    data = dict(np.load(path))
    hdr = json.loads(str(data.pop("header")))
    hdr["schema_version"] = 0
    np.savez(tmp_path / "old.npz", header=np.asarray(json.dumps(hdr)), **data)
    with pytest.raises(ValueError, match="old.npz.*schema_version 0"):
        GraspCodebook.load(tmp_path / "old.npz")
    hdr["schema_version"] = 1
    data["leaf_parent"] = data["leaf_parent"] + 1000
    np.savez(tmp_path / "bad.npz", header=np.asarray(json.dumps(hdr)), **data)
    with pytest.raises(ValueError, match="bad.npz.*leaf_parent"):
        GraspCodebook.load(tmp_path / "bad.npz")


def test_deterministic(dataset):
    a = MultiStepSOM(random_state=0).fit(dataset).codebook_
    b = MultiStepSOM(random_state=0).fit(dataset).codebook_
    np.testing.assert_array_equal(a.leaf_records, b.leaf_records)


def test_update_success_adds_executed_record(dataset):
    est = MultiStepSOM().fit(dataset)
    other_task_before = est.codebook_.leaf_records[est.codebook_.leaf_task() == 0].copy()
    cand = est.select("delivery", NOVEL_MUG_DIMENSIONS["stormtrooper"], approach=[1, 0, 0])[0]
    executed = novel_grasp_record(cand, NOVEL_MUG_DIMENSIONS["stormtrooper"])
    called = []
    res = est.update(executed, success=True, demonstrator=lambda r: called.append(r))
    assert not called  # a success never asks the demonstrator
    assert res.success and res.task_index == int(np.argmax(est.codebook_.task_weights[:, 1]))
    np.testing.assert_array_equal(res.added_record, executed)
    cb = est.codebook_
    assert cb.training_records.shape[0] == len(dataset) + 1
    np.testing.assert_array_equal(cb.training_records[-1], executed)
    assert est.n_updates_ == 1
    # the other task's branch is untouched
    np.testing.assert_array_equal(cb.leaf_records[cb.leaf_task() == 0], other_task_before)
    # the new record is routed to the delivery branch, near its own dims
    kt, kd, kl = cb.route(executed)
    assert np.argmax(cb.task_weights[kt]) == 1


def test_update_failure_asks_demonstrator(dataset):
    est = MultiStepSOM().fit(dataset)
    correct = _record(object_dims=NOVEL_MUG_DIMENSIONS["piglet"], hand_position=[-0.08, 0.0, 0.045])
    seen = []

    def demonstrator(failed):
        seen.append(failed.copy())
        return correct

    cand = est.select("delivery", NOVEL_MUG_DIMENSIONS["piglet"], approach=[1, 0, 0])[0]
    executed = novel_grasp_record(cand, NOVEL_MUG_DIMENSIONS["piglet"])
    res = est.update(executed, success=False, demonstrator=demonstrator)
    assert len(seen) == 1
    np.testing.assert_array_equal(seen[0], executed)
    assert not res.success
    np.testing.assert_array_equal(res.added_record, correct)
    np.testing.assert_array_equal(est.codebook_.training_records[-1], correct)
    assert not np.any(np.all(est.codebook_.training_records == executed, axis=1))
    with pytest.raises(ValueError, match="demonstrator"):
        est.update(executed, success=False)
    with pytest.raises(ValueError, match="demonstrator's record"):
        est.update(executed, success=False, demonstrator=lambda r: np.zeros(3))
    with pytest.raises(TypeError, match="success"):
        est.update(executed, success="yes")


def test_select_input_errors(fitted):
    with pytest.raises(ValueError, match="object_dims"):
        fitted.select("delivery", [0.1, 0.1])
    with pytest.raises(ValueError, match="unknown task"):
        fitted.select("pouring", [0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="approach"):
        fitted.select(0, [0.1, 0.1, 0.1], approach=[0, 0, 0])
    with pytest.raises(ValueError, match="not fitted"):
        MultiStepSOM().select(0, [0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="iota_leaf"):
        MultiStepSOM(iota_leaf=(0.1,)).fit(np.zeros((3, GRASP_RECORD_DIM)))


def test_update_with_new_direction_grows_the_branch(dataset):
    est = MultiStepSOM().fit(dataset)
    n_dirs = est.codebook_.direction_weights.shape[0]
    cand = est.select("transportation", NOVEL_MUG_DIMENSIONS["sushi"], approach=[1, 0, 0])[0]
    # executed from a 45 degree direction that no training grasp used
    rec = novel_grasp_record(cand, NOVEL_MUG_DIMENSIONS["sushi"], approach=[1, 1, 0])
    res = est.update(rec, success=True)
    cb = est.codebook_
    assert cb.direction_weights.shape[0] == n_dirs + 1
    assert res.n_leaves_after == res.n_leaves_before + 1
    kt, kd, kl = cb.route(rec)
    np.testing.assert_allclose(cb.direction_weights[kd], [2**-0.5, 2**-0.5, 0.0], atol=1e-9)
    assert cb.leaf_counts[kl] == 1


def test_unknown_task_is_an_error(dataset):
    only_transport = dataset.records[np.argmax(dataset.records[:, :2], axis=1) == 0]
    est = MultiStepSOM().fit(only_transport)
    with pytest.raises(ValueError, match="no grasps for task"):
        est.select("delivery", NOVEL_MUG_DIMENSIONS["sushi"])
    with pytest.raises(ValueError, match="no grasps for task"):
        est.update(_record(), success=True)


def test_failed_save_keeps_the_old_file(tmp_path, dataset, monkeypatch):
    path = save_grasp_dataset(tmp_path / "grasps.npz", dataset)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        save_grasp_dataset(path, dataset.append(_record(), "sushi"))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["grasps.npz"]  # temp file cleaned up
