"""The grasp-success predictor and its planner (policies.grasping.SuccessPredictor,
PredictorPlanner) and the grasp outcomes they learn from (policies.grasping.evaluation.outcomes)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _grasp_trials import perceived
from scipy.spatial.transform import Rotation

from policies.grasping import (
    CodebookPlanner,
    PredictorPlanner,
    SuccessPredictor,
    grasp_features,
)
from policies.grasping.evaluation import check_planner_name, fit_planners, make_trials
from policies.grasping.evaluation.outcomes import (
    OUTCOME_KEY_FIELDS,
    OUTCOMES_KIND,
    collect_outcomes,
    outcome_jobs,
    outcome_table,
    read_outcome_records,
)
from policies.grasping.predictor import FEATURE_NAMES
from policies.som import GraspCodebook
from tactile_envs._paths import assets_dir
from tactile_envs.grasp_records import FIELD_SLICES, TASK_NAMES
from tactile_envs.objects import grasp_mug
from tactile_envs.results import ResultsFile
from tactile_envs.sim.mug_presentation import presentation_range

_POS, _QUAT = FIELD_SLICES["hand_position"], FIELD_SLICES["hand_quaternion"]


def _turned(records: np.ndarray, yaw: float) -> np.ndarray:
    """Records whose palm pose is turned by ``yaw`` about the vertical through the body centre."""
    out = records.copy()
    rz = Rotation.from_euler("z", yaw)
    out[:, _POS] = rz.apply(records[:, _POS])
    q = (rz * Rotation.from_quat(records[:, _QUAT], scalar_first=True)).as_quat(scalar_first=True)
    out[:, _QUAT] = q
    return out


def test_features_follow_the_formula_and_the_handle_frame_turns_with_the_mug(codebook) -> None:
    rec = codebook.leaf_records[:20]
    dims, handle = np.array([0.08, 0.082, 0.1]), np.array([0.6, 0.8, 0.0])
    x = grasp_features(rec, dims, handle)
    assert x.shape == (20, len(FEATURE_NAMES))
    col = {n: i for i, n in enumerate(FEATURE_NAMES)}
    az = math.atan2(0.8, 0.6)
    np.testing.assert_allclose(x[:, col["handle_azimuth_cos"]], 0.6)
    np.testing.assert_allclose(x[:, col["dims_H"]], 0.1)
    pos = rec[:, _POS]
    want = Rotation.from_euler("z", -az).apply(pos)
    got = x[:, [col[f"position_handle_{c}"] for c in "xyz"]]
    np.testing.assert_allclose(got, want, atol=1e-12)
    normal = Rotation.from_quat(rec[:, _QUAT], scalar_first=True).as_matrix()[:, :, 2]
    np.testing.assert_allclose(x[:, [col[f"palm_normal_world_{c}"] for c in "xyz"]], normal)
    # the mug and the grasp turned together: the handle-frame part is unchanged
    yaw = 1.1
    h2 = Rotation.from_euler("z", yaw).apply(handle)
    x2 = grasp_features(_turned(rec, yaw), dims, h2)
    local = [i for n, i in col.items() if "_handle_" in n]
    np.testing.assert_allclose(x2[:, local], x[:, local], atol=1e-12)
    world = [col[f"position_world_{c}"] for c in "xy"]
    assert not np.allclose(x2[:, world], x[:, world])


def test_features_refuse_bad_records() -> None:
    with pytest.raises(ValueError, match=r"finite \(n, 25\) array, got shape \(2, 24\)"):
        grasp_features(np.zeros((2, 24)), (0.08, 0.08, 0.1), (1, 0, 0))
    with pytest.raises(ValueError, match="non-zero hand quaternions"):
        grasp_features(np.zeros((1, 25)), (0.08, 0.08, 0.1), (1, 0, 0))
    rec = np.zeros((1, 25))
    rec[0, _QUAT] = (1, 0, 0, 0)
    with pytest.raises(ValueError, match="must be finite"):
        grasp_features(rec, (0.08, np.nan, 0.1), (1, 0, 0))
    with pytest.raises(
        ValueError, match=r"object_dims must be \(3,\) or \(1, 3\), got shape \(2,\)"
    ):
        grasp_features(rec, (0.08, 0.1), (1, 0, 0))
    with pytest.raises(ValueError, match="target must be 'success' or 'reward', got 'lift'"):
        SuccessPredictor(target="lift")


def _synthetic_table(codebook: GraspCodebook, n: int, seed: int) -> dict[str, np.ndarray]:
    """Delivery grasps on random handle directions; success iff the thumb closes faster than the
    median of the codebook's delivery grasps and the handle points into the half-plane x > 0: a
    rule of two features, one of the grasp and one of the mug's pose."""
    rng = np.random.default_rng(seed)
    leaves = np.flatnonzero(codebook.leaf_records[:, FIELD_SLICES["task"]][:, 1] > 0.5)
    rec = codebook.leaf_records[rng.choice(leaves, n)]
    az = rng.uniform(-math.pi, math.pi, n)
    handle = np.column_stack([np.cos(az), np.sin(az), np.zeros(n)])
    thumb = FIELD_SLICES["finger_velocity"].start + 2
    ok = (rec[:, thumb] > np.median(codebook.leaf_records[leaves, thumb])) & (handle[:, 0] > 0)
    return {
        "record": rec,
        "object_dims": np.tile([0.08, 0.08, 0.1], (n, 1)),
        "handle_direction": handle,
        "task": np.full(n, TASK_NAMES.index("delivery")),
        "success": ok,
        "reward": ok.astype(float),
        "group": np.array([f"m{i % 10}" for i in range(n)]),
    }


def test_the_predictor_learns_a_rule_and_round_trips_through_its_file(codebook, tmp_path) -> None:
    from sklearn.metrics import roc_auc_score

    train, test = _synthetic_table(codebook, 600, 0), _synthetic_table(codebook, 300, 1)
    model = SuccessPredictor(max_iter=100).fit(train)
    p = model.predict_proba(test["record"], test["object_dims"][0], test["handle_direction"],
                            "delivery")  # fmt: skip
    assert roc_auc_score(test["success"], p) > 0.95
    # transportation has no rows: a constant, so the SOM's order decides
    q = model.predict_proba(test["record"][:3], (0.08, 0.08, 0.1), (1, 0, 0), "transportation")
    np.testing.assert_array_equal(q, 0.0)
    path = model.save(tmp_path / "pred.npz", source={"made": "synthetic"})
    again = SuccessPredictor.load(path)
    p2 = again.predict_proba(test["record"], test["object_dims"][0], test["handle_direction"],
                             "delivery")  # fmt: skip
    np.testing.assert_array_equal(p2, p)
    assert again.params == model.params
    # the reward target ranks by the expected reward, here the same rule
    by_reward = SuccessPredictor(target="reward", max_iter=100).fit(train)
    r = by_reward.predict_proba(test["record"], test["object_dims"][0], test["handle_direction"],
                                "delivery")  # fmt: skip
    assert roc_auc_score(test["success"], r) > 0.95


def test_a_bad_predictor_file_is_named(tmp_path, codebook) -> None:
    bad = tmp_path / "codebook_copy.npz"
    bad.write_bytes((assets_dir() / "grasps" / "codebook.npz").read_bytes())
    with pytest.raises(ValueError, match="codebook_copy.npz.*not a grasp success predictor"):
        SuccessPredictor.load(bad)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz.*not a readable"):
        SuccessPredictor.load(junk)
    with pytest.raises(FileNotFoundError, match="missing.npz"):
        SuccessPredictor.load(tmp_path / "missing.npz")
    with pytest.raises(RuntimeError, match="not fitted"):
        SuccessPredictor().predict_proba(codebook.leaf_records[:1], (0.08,) * 3, (1, 0, 0), 0)


def test_the_planner_executes_the_most_probable_grasp_and_otherwise_the_soms(codebook) -> None:
    trial = perceived("suite:9000", "delivery", 0.7)
    model = SuccessPredictor(max_iter=50).fit(_synthetic_table(codebook, 400, 2))
    planner = PredictorPlanner(codebook, model)
    records, p = planner.scores(trial)
    np.testing.assert_array_equal(planner.plan_trial(trial), records[int(np.argmax(p))])
    assert p.max() > 0.9 and p.min() < 0.1  # the rule separates this trial's grasps
    # the choice depends only on what was perceived: another true mug behind the same perception
    hidden = {**trial, "mug": "suite:9003", "yaw": -2.0}
    np.testing.assert_array_equal(planner.plan_trial(hidden), planner.plan_trial(trial))
    # a predictor that knows nothing (one class) leaves the SOM's choice
    flat = _synthetic_table(codebook, 100, 3)
    flat["success"][:] = False
    som = CodebookPlanner(codebook, "som").plan_trial(trial)
    np.testing.assert_array_equal(PredictorPlanner(codebook, SuccessPredictor().fit(flat))
                                  .plan_trial(trial), som)  # fmt: skip


def test_planner_names_are_checked_with_the_allowed_ones(tmp_path) -> None:
    with pytest.raises(ValueError, match="unknown planner 'bogus'; choose from som,.*predictor"):
        check_planner_name("bogus")
    with pytest.raises(ValueError, match="no grasp success predictor at .*nothing.npz"):
        check_planner_name(f"predictor:{tmp_path / 'nothing.npz'}")
    with pytest.raises(ValueError, match="unknown planner 'bogus'"):
        fit_planners(None, None, 0, ["bogus"])


def test_outcomes_are_collected_resumed_and_tabled(codebook, tmp_path) -> None:
    """One train-family mug, both tasks, two codebook grasps each, in the WAM's physics."""
    trials = make_trials(("suite:0",), TASK_NAMES, 1, 5, (None,), presentation_range("wam"))
    jobs = outcome_jobs(codebook, trials, 2)
    assert len(jobs) == 4
    # a trial's grasps follow its own seed, not the other trials
    alone = outcome_jobs(codebook, trials[1:], 2)
    assert [j[0][1] for j in alone] == [j[0][1] for j in jobs[2:]]

    def results(resume: bool) -> ResultsFile:
        return ResultsFile(
            tmp_path / "outcomes.jsonl", kind=OUTCOMES_KIND, key_fields=OUTCOME_KEY_FIELDS,
            config={"test": 1}, resume=resume,
        )  # fmt: skip

    env_kwargs = {"mugs": "suite:train", "arm": "wam"}
    with results(False) as first:
        assert collect_outcomes(codebook, trials, 2, first, env_kwargs=env_kwargs) == 0
    lines = (tmp_path / "outcomes.jsonl").read_text().splitlines()
    assert len(lines) == 1 + 4
    with results(True) as again:
        assert collect_outcomes(codebook, trials, 2, again, env_kwargs=env_kwargs) == 0
        table = outcome_table(again.records)
    assert (tmp_path / "outcomes.jsonl").read_text().splitlines() == lines  # nothing rerun
    assert table["record"].shape == (4, 25) and table["success"].dtype == bool
    assert sorted(table["task"].tolist()) == [0, 0, 1, 1]
    rows = [json.loads(x) for x in lines[1:]]
    np.testing.assert_allclose(table["object_dims"][0], grasp_mug("suite:0").dims)
    assert {r["leaf"] for r in rows} == {j[0][1] for j in jobs}
    with pytest.raises(ValueError, match="no finished grasp outcomes"):
        outcome_table([])
    # another collection read only, as --fit-with reads it: a torn last line is left out
    with open(tmp_path / "outcomes.jsonl", "ab") as fh:
        fh.write(b'{"trial": 9, "le')
    config, read = read_outcome_records(tmp_path)
    assert config == {"test": 1} and read == rows
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "outcomes.jsonl").write_text('{"kind": "something else"}\n')
    with pytest.raises(ValueError, match="other/outcomes.jsonl' is not a grasp-outcome file"):
        read_outcome_records(tmp_path / "other")
    with pytest.raises(FileNotFoundError, match="no grasp outcomes at"):
        read_outcome_records(tmp_path / "missing")


def test_the_shipped_predictor_beats_random_choice_on_held_out_mugs() -> None:
    """Fitted on the shipped table's rows of train-family mugs 0-119, the predictor's
    first-ranked grasp of each situation (mug, yaw, task: its grasps executed in physics under one
    friction and mass) of the other mugs succeeds more often than a random one of them (their
    mean success). Measured: 258 of 480 situations against 210.5 expected of random choice."""
    from policies.grasping.predictor import PREDICTOR_KIND, PREDICTOR_VERSION, situation_keys
    from tactile_envs.io import load_versioned_npz

    path = assets_dir() / "grasps" / "success_outcomes.npz"
    _, t = load_versioned_npz(path, PREDICTOR_KIND, PREDICTOR_VERSION, ())
    ids = np.array([int(g.split(":")[1]) for g in t["group"]])
    held = ids >= 120
    model = SuccessPredictor().fit({k: v[~held] for k, v in t.items()})
    situation = situation_keys(t)
    top = expected = 0.0
    for s in sorted(set(situation[held])):
        m = np.flatnonzero(situation == s)
        k = int(t["task"][m[0]])
        p = model.predict_proba(t["record"][m], t["object_dims"][m], t["handle_direction"][m], k)
        top += t["success"][m][int(np.argmax(p))]
        expected += t["success"][m].mean()
    assert top >= expected + 20, (top, expected)
