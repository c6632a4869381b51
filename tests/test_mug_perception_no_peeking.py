"""No peeking in the mug perception: with the touch results held fixed, the hidden truth can move.

A perception episode on one mug records every touch it makes (the line asked for and what came
back). The episode is then replayed on another mug, of another family, handle and size, turned
and moved on the table, with the executor answering each touch from the record: if the
perception or the grasp planner read anything of the true mug (its pose, its box, its dims or its
handle), a touch line, the estimate or the chosen grasp would differ. The robot's own knowledge
stays: where mugs are presented (the workspace centre) and the table height.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies.grasping import CodebookPlanner
from policies.som import GraspCodebook
from tactile_envs._paths import assets_dir
from tactile_envs.grasp_records import KINEMATICS_FIELDS, field_columns
from tactile_envs.objects import grasp_mug
from tactile_envs.perception import MugPerception
from tactile_envs.sim import DEFAULT_OBJECT_POSITION
from tactile_envs.sim.model_gen import FINGERTIP_RADIUS

WORKSPACE = np.asarray(DEFAULT_OBJECT_POSITION, dtype=float)[:2]


class _Recorder:
    """Wraps an executor: every touch's request and result, in order."""

    def __init__(self, executor) -> None:
        self.executor, self.log = executor, []

    def touch(self, target, direction, *, standoff, max_travel):
        res = self.executor.touch(target, direction, standoff=standoff, max_travel=max_travel)
        self.log.append(((np.array(target), np.array(direction), standoff, max_travel), res))
        return res


class _Replayer:
    """Answers each touch from a record, after checking that the same line is asked for."""

    def __init__(self, log) -> None:
        self.log, self.i = log, 0

    def touch(self, target, direction, *, standoff, max_travel):
        assert self.i < len(self.log), "the replayed episode asked for more touches"
        (t0, u0, s0, m0), res = self.log[self.i]
        np.testing.assert_allclose(target, t0, atol=1e-12, err_msg=f"touch {self.i}: target")
        np.testing.assert_allclose(direction, u0, atol=1e-12, err_msg=f"touch {self.i}: line")
        assert (standoff, max_travel) == pytest.approx((s0, m0), abs=1e-12)
        self.i += 1
        return res


def _episode(obj, yaw, position, executor_wrap, budget, radius):
    per = MugPerception(
        obj, yaw, position=position, workspace_centre=WORKSPACE, fingertip_radius=radius
    )
    per.executor = executor_wrap(per.executor)
    est = per.run(budget)
    return per, est


def _chosen_grasp(est, task: str) -> np.ndarray:
    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    trial = {"task": task, "object_dims": est.dims, "handle_direction": est.handle_direction}
    row = CodebookPlanner(codebook, "som").plan_trial(trial)
    return np.asarray(row[field_columns(KINEMATICS_FIELDS)], dtype=float)


@pytest.mark.parametrize("radius", [0.0, FINGERTIP_RADIUS], ids=["line", "fingertip"])
def test_the_estimate_and_the_grasp_do_not_change_when_the_hidden_mug_does(radius) -> None:
    truth = grasp_mug("suite:9001")
    other = grasp_mug("suite:9004")  # another family's body and handle, another size
    assert not np.allclose(truth.dims, other.dims, atol=0.005)
    pos = np.asarray(DEFAULT_OBJECT_POSITION, dtype=float)
    moved = pos + np.array([0.03, -0.02, 0.0])  # on the same table, 3.6 cm away
    rec = []
    per, est = _episode(
        truth, 0.4, pos, lambda ex: rec.append(_Recorder(ex)) or rec[0], budget=3, radius=radius
    )
    log = rec[0].log
    assert len(log) == per.n_touches and sum(r.status == "contact" for _, r in log) > 20
    replay = []
    per2, est2 = _episode(
        other,
        0.4 + math.radians(130.0),
        moved,
        lambda ex: replay.append(_Replayer(log)) or replay[0],
        budget=3,
        radius=radius,
    )
    assert replay[0].i == len(log), "the replayed episode made fewer touches"
    np.testing.assert_array_equal(est2.dims, est.dims)
    np.testing.assert_array_equal(est2.handle_direction, est.handle_direction)
    np.testing.assert_array_equal(est2.body_centre, est.body_centre)
    for task in ("delivery", "transportation"):
        np.testing.assert_array_equal(_chosen_grasp(est2, task), _chosen_grasp(est, task))
    # the scoring, which may read the truth, does see the change
    assert per2.errors()["centre_error_mm"] > 20.0
    assert not np.allclose(per2.errors()["true_dims"], per.errors()["true_dims"])
