"""The rehearsal planner (policies.grasping.RehearsalPlanner): the SOM's shortlist rehearsed on a
MuJoCo model of the perceived mug, never the mug itself."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from _grasp_trials import perceived

from policies.grasping import CodebookOracle, RehearsalPlanner
from tactile_envs.objects import grasp_mug


def test_the_model_mug_has_the_perceived_dims_and_handle_direction() -> None:
    trial = perceived("suite:9000", "delivery", 0.7)
    (dims, yaw) = RehearsalPlanner.model_of(trial)
    np.testing.assert_allclose(dims, trial["object_dims"])
    h0 = np.asarray(grasp_mug(dims).handle_direction, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    turned = np.array([c * h0[0] - s * h0[1], s * h0[0] + c * h0[1]])
    want = trial["handle_direction"][:2] / np.linalg.norm(trial["handle_direction"][:2])
    np.testing.assert_allclose(turned / np.linalg.norm(turned), want, atol=1e-9)
    with pytest.raises(ValueError, match="object_dims must be 3 positive metres"):
        RehearsalPlanner.model_of({**trial, "object_dims": np.array([0.1, -0.1, 0.1])})


def test_the_model_depends_only_on_what_wasperceived(codebook) -> None:
    """Another true mug, yaw and name behind the same perception: the same shortlist and model."""
    trial = perceived("suite:9000", "delivery", 0.7)
    hidden = {**trial, "mug": "suite:9001", "yaw": -2.0}
    planner = RehearsalPlanner(codebook, k=4)
    assert planner.model_of(trial) == planner.model_of(hidden)
    for a, b in zip(planner.shortlist(trial), planner.shortlist(hidden), strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_shortlist_is_the_soms_order_and_the_choice_its_best_mean_reward(
    codebook, monkeypatch
) -> None:
    trial = perceived("suite:9000", "transportation", 0.3)
    planner = RehearsalPlanner(codebook, k=5)
    oracle = CodebookOracle(codebook)
    short = planner.shortlist(trial)
    assert len(short) == 5
    for a, b in zip(short, oracle.ranked_records(trial)[:5], strict=True):
        np.testing.assert_array_equal(a, b)
    # (worst case, middle) rewards: the best mean, the earlier on ties
    outcomes = iter([(0.0, 0.75), (0.5, 1.0), (0.25, 0.75), (0.75, 0.75), (0.0, 0.0)])
    monkeypatch.setattr(planner, "rehearse", lambda tr, rec: next(outcomes))
    np.testing.assert_array_equal(planner.plan_trial(trial), short[1])
    assert len(planner.last_rehearsals) == 5
    # a full score under both conditions ends the rehearsals
    outcomes = iter([(0.5, 0.75), (1.0, 1.0), (1.0, 1.0), (0.0, 0.0), (0.0, 0.0)])
    np.testing.assert_array_equal(planner.plan_trial(trial), short[1])
    assert planner.last_rehearsals == [(0.5, 0.75), (1.0, 1.0)]


def test_settings_conditions_and_pickling(codebook) -> None:
    planner = RehearsalPlanner(
        codebook,
        k=3,
        env_kwargs={"friction_range": (0.6, 0.9), "mass_range": (0.9, 1.1), "arm": "floating"},
    )
    np.testing.assert_allclose(planner.conditions, [(0.6, 1.1), (0.75, 1.0)])
    assert planner.env_kwargs == {"arm": "floating"}
    envs = planner._rehearsal_envs()
    assert [e.friction_range for e in envs] == [(0.6, 0.6), (0.75, 0.75)]
    assert all(e.arm == "floating" for e in envs)
    back = pickle.loads(pickle.dumps(planner))  # to a worker: without its simulators
    assert back._envs == [] and back.k == 3 and back.conditions == planner.conditions
    planner.close()
    assert planner._envs == []
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="shortlist length"):
            RehearsalPlanner(codebook, k=bad)


@pytest.mark.slow
def test_rehearsal_beats_random_codebook_grasps_on_test_mugs(codebook) -> None:
    """The first 6 mugs of the mug families' test split x both tasks, one seeded trial each, the
    WAM, friction 0.5-1.0 and mass varied per trial, true perception; the same trials for both
    planners (measured: rehearsal 8 of 12, random 4)."""
    from policies.grasping.evaluation import evaluate, fit_planners, make_trials, trial_mugs
    from tactile_envs.grasp_records import TASK_NAMES
    from tactile_envs.sim.mug_presentation import WAM_HANDLE_AZIMUTH_RANGE

    mugs = trial_mugs("suite:test", 6)
    trials = make_trials(mugs, TASK_NAMES, 1, seed=0, azimuth_range=WAM_HANDLE_AZIMUTH_RANGE)
    kw = {"mugs": "suite:test"}
    planners = fit_planners(None, codebook, 0, ("random", "rehearsal"), env_kwargs=kw)
    res = evaluate(planners, trials, workers=2, env_kwargs=kw)
    wins = {name: sum(r["success"] for r in rows) for name, rows in res.items()}
    print(wins)
    assert wins["rehearsal"] > wins["random"], wins
