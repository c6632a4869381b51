"""The grasp-evaluation engine (policies.grasping.evaluation): the same trials give the same
results, run after run (what makes planners comparable on paired trials and a run resumable)."""

from __future__ import annotations

import math

import numpy as np

from policies.grasping.evaluation import (
    evaluate,
    fit_planners,
    make_trials,
    summary_json,
    summary_table,
    trial_mugs,
)
from policies.som import GraspCodebook
from tactile_envs._paths import assets_dir
from tactile_envs.grasp_records import TASK_NAMES
from tactile_envs.sim.mug_presentation import WAM_HANDLE_AZIMUTH_RANGE


def test_an_evaluation_gives_the_same_results_run_after_run() -> None:
    """Two mugs of the test split x both tasks, the SOM and the random planner, one worker."""
    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    mugs = trial_mugs("suite:test", 2)
    trials = make_trials(mugs, TASK_NAMES, 1, seed=0, azimuth_range=WAM_HANDLE_AZIMUTH_RANGE)
    kw = {"mugs": "suite:test"}

    def run() -> dict:  # planners fitted afresh: the random one draws as it plans
        planners = fit_planners(None, codebook, 0, ("som", "random"))
        return evaluate(planners, trials, workers=1, env_kwargs=kw)

    first, second = run(), run()
    assert list(first) == list(second) == ["som", "random"]
    for name, results in first.items():
        assert len(results) == len(second[name]) == len(trials) == 4
        for i, (a, b) in enumerate(zip(results, second[name])):
            assert a is not None and a.keys() == b.keys(), (name, i)
            for key, value in a.items():
                np.testing.assert_array_equal(value, b[key], err_msg=f"{name} trial {i}: {key}")
    assert summary_json(trials, first) == summary_json(trials, second)
    assert summary_table(trials, first) == summary_table(trials, second)


def test_friction_bins_cover_the_range_and_sort_in_order() -> None:
    from policies.grasping.evaluation.reports import _bin_order, friction_bin

    assert [friction_bin(f) for f in (0.5, 0.599, 0.6, 0.85, 0.9, 1.0)] == [
        "0.5-0.6", "0.5-0.6", "0.6-0.7", "0.8-0.9", "0.9-1.0", "0.9-1.0",
    ]  # fmt: skip
    assert friction_bin(0.45) == "<0.5" and friction_bin(1.2) == ">1.0"
    labels = [">1.0", "0.9-1.0", "<0.5", "0.5-0.6", "0.7-0.8"]
    assert sorted(labels, key=_bin_order) == ["<0.5", "0.5-0.6", "0.7-0.8", "0.9-1.0", ">1.0"]


def test_mcnemar_p_is_the_exact_two_sided_binomial_test() -> None:
    from scipy.stats import binomtest

    from policies.grasping.evaluation import mcnemar_p

    for wins, losses in ((34, 12), (12, 34), (5, 5), (0, 7), (59, 12)):
        want = binomtest(wins, wins + losses, 0.5).pvalue
        assert math.isclose(mcnemar_p(wins, losses), want, rel_tol=1e-9)
    assert mcnemar_p(0, 0) == 1.0


def test_paired_lines_count_the_discordant_trials() -> None:
    from policies.grasping.evaluation import paired_lines

    ok = {"success": True}
    no = {"success": False}
    results = {
        "a": [ok, ok, ok, no, None, ok],
        "b": [no, no, ok, ok, ok, no],
    }
    (line,) = paired_lines(results, range(6), "truth")
    assert "a vs b on 5 trials: 3 wins, 1 losses" in line  # trial 4 did not run for a
    assert "p = 0.62" in line  # 2 * P(X <= 1 | n = 4) = 2 * 5 / 16
