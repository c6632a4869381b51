"""scripts/oracle_regret.py: the share of the oracle's one-step gain a choice captures."""

from __future__ import annotations

import numpy as np

from tactile_scripts.oracle_regret import main, regret_table

KW = {"object": "cylinder", "R": 12, "K": 8, "touch_budget": 3, "randomize_pose": True}


def test_the_oracle_captures_all_of_its_gain_and_every_other_choice_at_most_that(capsys) -> None:
    res = regret_table(KW, ["greedy_oracle", "multi_fidelity", "random"], episodes=1, seed=3)
    assert res["states"] >= 2
    # the oracle (all 8 candidates evaluated) picks the best one-step touch: all of its gain
    np.testing.assert_allclose(res["greedy_oracle"]["captured"], 1.0, atol=1e-12)
    assert res["greedy_oracle"]["agreement"] == 1.0
    for name in ("multi_fidelity", "random"):
        c = np.asarray(res[name]["captured"])
        assert c.shape == (res["states"],) and np.all(c <= 1.0 + 1e-12), name
    # a uniform valid choice captures less than the best one unless all candidates tie
    near = np.asarray(res["near_best"])
    assert np.all(np.asarray(res["random"]["captured"])[near < 1.0] < 1.0)
    # deterministic under the seed, and the command prints one row per policy
    again = regret_table(KW, ["multi_fidelity"], episodes=1, seed=3)
    assert again["multi_fidelity"]["captured"] == res["multi_fidelity"]["captured"]
    assert (
        main(
            [
                "--object",
                "cylinder",
                "--R",
                "12",
                "--K",
                "8",
                "--budget",
                "2",
                "--episodes",
                "1",
                "--policies",
                "multi_fidelity",
                "random",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "multi_fidelity" in out and "(expectation)" in out
