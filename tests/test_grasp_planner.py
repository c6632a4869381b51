"""The SOM grasp planner beats random codebook grasps on the novel mugs, measured in MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from policies.grasping.evaluation import evaluate, fit_planners, make_trials, wilson_interval
from policies.som import GraspCodebook, load_grasp_dataset
from tactile_envs._paths import assets_dir
from tactile_envs.grasp_records import TASK_NAMES
from tactile_envs.objects import NOVEL_MUGS
from tactile_envs.sim.mug_presentation import WAM_HANDLE_AZIMUTH_RANGE


def test_wilson_interval_matches_the_formula():
    lo, hi = wilson_interval(8, 10)
    # Wilson (1927) score interval, z = 1.96: 0.8 of 10 -> [0.490, 0.943]
    assert lo == pytest.approx(0.4902, abs=1e-3) and hi == pytest.approx(0.9433, abs=1e-3)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    with pytest.raises(ValueError):
        wilson_interval(6, 5)


def test_som_planner_beats_random_codebook_grasps_on_novel_mugs():
    dataset = load_grasp_dataset(assets_dir() / "grasps" / "dataset.npz")
    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    # the grasps executed as demonstrated (the thesis), where the choice is all that matters
    planners = fit_planners(dataset, codebook, seed=0, names=("som", "random"), adapt_grasps=False)
    # the same 12 trials (3 novel mugs x 2 tasks x 2 yaws, presented to the WAM as the env does)
    # for both planners, at the friction and mass the codebook was demonstrated with (at friction
    # 0.5-1.0 few top grasps hold)
    trials = make_trials(NOVEL_MUGS, TASK_NAMES, 2, seed=1, azimuth_range=WAM_HANDLE_AZIMUTH_RANGE)
    kw = {"mugs": "novel", "friction_range": (1.0, 1.0), "mass_range": (1.0, 1.0)}
    res = evaluate(planners, trials, workers=1, env_kwargs=kw)
    som = np.array([r["success"] for r in res["som"]])
    rnd = np.array([r["success"] for r in res["random"]])
    print(f"successes on 12 novel-mug trials (WAM): som {som.sum()}, random {rnd.sum()}")
    assert som.sum() >= 8, som
    assert som.sum() > rnd.sum() + 3, (som, rnd)


def test_codebook_oracle_tries_every_task_grasp_and_bounds_the_som():
    from policies.grasping import CodebookOracle, CodebookPlanner

    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    oracle = fit_planners(None, codebook, seed=0, names=("oracle",))["oracle"]
    assert isinstance(oracle, CodebookOracle)
    trials = make_trials(NOVEL_MUGS, TASK_NAMES, 1, seed=2, azimuth_range=WAM_HANDLE_AZIMUTH_RANGE)
    for tr in trials:
        recs = np.array(oracle.ranked_records(tr))
        # a record starts with the task one-hot psi^T (Eq. 4.5)
        one_hot = np.eye(2)[codebook.task_names.index(tr["task"])]
        n_task = int(np.all(codebook.leaf_records[:, :2] == one_hot, axis=1).sum())
        assert len(recs) == n_task and len(np.unique(recs, axis=0)) == n_task  # each leaf once
        som = CodebookPlanner(codebook)
        np.testing.assert_array_equal(recs[0], som.plan_trial(tr))  # the SOM's own choice first
        np.testing.assert_array_equal(oracle.plan_trial(tr), recs[0])
    # on the same trials the oracle succeeds wherever the SOM does, at its first attempt; on the
    # second the SOM's grasp fails and the oracle's second grasp holds (measured)
    res = evaluate(
        {"som": CodebookPlanner(codebook), "oracle": oracle},
        trials[2:4],
        workers=1,
        env_kwargs={"mugs": "novel"},
    )
    for s, o in zip(res["som"], res["oracle"]):
        assert o["success"] >= s["success"]
        if s["success"]:
            assert o["attempts"] == 1 and o["reward"] == s["reward"]
    assert [o["attempts"] > 1 and o["success"] for o in res["oracle"]] == [False, True]


def test_every_planner_has_the_one_planner_interface():
    from policies.grasping import CodebookOracle, CodebookPlanner, GraspPlanner
    from policies.grasping.evaluation import EXTRA_PLANNERS, PLANNERS

    dataset = load_grasp_dataset(assets_dir() / "grasps" / "dataset.npz")
    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    planners = fit_planners(dataset, codebook, seed=0, names=PLANNERS + EXTRA_PLANNERS)
    trial = make_trials(NOVEL_MUGS[:1], TASK_NAMES[:1], 1, seed=0)[0]
    for name, planner in planners.items():
        assert isinstance(planner, GraspPlanner), name
        rec = planner.plan_trial(trial)
        assert rec.shape == (25,) and np.argmax(rec[:2]) == 0, name  # a transportation grasp
    assert isinstance(planners["oracle"], CodebookOracle)
    with pytest.raises(TypeError, match="GraspPlanner"):
        evaluate({"som": codebook}, [trial])  # a bare codebook is not a planner
    with pytest.raises(TypeError, match="select"):
        CodebookPlanner(dataset)


def test_a_planner_queries_with_what_was_perceived_not_the_truth():
    """A trial with perceived dims and handle direction is planned from those (tactile
    perception); without them from the truth."""
    from policies.grasping import CodebookPlanner, handle_direction, trial_query
    from tactile_envs.grasp_records import preferred_approach

    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    som = CodebookPlanner(codebook, "som")
    trial = {"mug": NOVEL_MUGS[0], "task": "delivery", "yaw": 0.3}
    truth = handle_direction(trial["mug"], trial["yaw"])
    turned = np.array([-truth[1], truth[0], 0.0])  # the handle seen 90 degrees off
    perceived = {**trial, "object_dims": [0.12, 0.11, 0.16], "handle_direction": turned}
    task, dims, approach = trial_query(perceived)
    np.testing.assert_allclose(dims, [0.12, 0.11, 0.16])
    np.testing.assert_allclose(approach, preferred_approach("delivery", turned))
    _, dims0, approach0 = trial_query(trial)
    assert not np.allclose(dims0, dims) and approach0 @ approach < 0.5
    assert not np.array_equal(som.plan_trial(perceived), som.plan_trial(trial))


def test_trials_repeat_each_situation_at_every_touch_budget():
    trials = make_trials(NOVEL_MUGS, TASK_NAMES, 2, seed=3, touch_budgets=(5, 20))
    assert len(trials) == 2 * len(NOVEL_MUGS) * len(TASK_NAMES) * 2
    half = len(trials) // 2
    for a, b in zip(trials[:half], trials[half:]):
        assert (a["touch_budget"], b["touch_budget"]) == (5, 20)
        assert {k: a[k] for k in ("mug", "task", "yaw", "seed")} == {
            k: b[k] for k in ("mug", "task", "yaw", "seed")
        }
    assert len({t["seed"] for t in trials[:half]}) == half  # a seed of its own per situation


def test_tactile_trials_are_planned_from_the_touch_estimate(monkeypatch):
    """With a touch budget the worker's env perceives the mug by touch and the planner is asked
    with the estimate it observed (not the truth); the perception errors are in the result."""
    from policies.grasping import CodebookPlanner
    from policies.grasping.evaluation import budget_label

    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    asked = []

    class Spy(CodebookPlanner):
        def plan_trial(self, trial):
            asked.append(trial)
            return super().plan_trial(trial)

    trials = make_trials(NOVEL_MUGS[:1], TASK_NAMES[:1], 1, seed=2, touch_budgets=(0,))
    res = evaluate({"som": Spy(codebook, "som")}, trials, workers=1, env_kwargs={"mugs": "novel"})
    r = res["som"][0]
    assert len(r["dims_error_mm"]) == 3 and r["handle_angle_error_deg"] < 20.0
    est = np.asarray(r["estimated_dims"])
    np.testing.assert_allclose(asked[0]["object_dims"], est, atol=1e-6)
    assert not np.allclose(est, r["true_dims"], atol=1e-9)  # an estimate, not the truth
    assert budget_label(trials[0]["touch_budget"]) == "0 touches"


def test_a_random_planner_reseeded_per_trial_does_not_depend_on_the_order():
    """Workers plan trials in any order: reseeded by the trial's seed, the random baseline draws
    the same grasp for a trial whatever came before it (and different trials differ)."""
    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    rnd = fit_planners(None, codebook, seed=0, names=("random",))["random"]
    trials = make_trials(NOVEL_MUGS, TASK_NAMES, 2, seed=5)

    def plan(order):
        out = {}
        for i in order:
            rnd.reseed(trials[i]["seed"])
            out[i] = rnd.plan_trial(trials[i])
        return out

    forward, backward = plan(range(len(trials))), plan(reversed(range(len(trials))))
    for i in range(len(trials)):
        np.testing.assert_array_equal(forward[i], backward[i])
    assert len({forward[i].tobytes() for i in forward}) > len(trials) // 2
