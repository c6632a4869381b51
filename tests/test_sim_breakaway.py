"""The BarrettHand's TorqueSwitch breakaway in a grasp trial (tactile_envs.sim.grasp): a finger
stopped at its proximal link keeps closing its distal link; a finger closing freely keeps its
distal link at 1/3 of the proximal angle (measured joint angles)."""

from __future__ import annotations

import numpy as np
import pytest

from policies.grasping import collect_demonstrations
from tactile_envs.objects import make_object
from tactile_envs.sim.grasp import (
    BREAKAWAY_TORQUE,
    DIST_MAX,
    GraspConfig,
    execute_grasp,
    with_config,
)
from tactile_envs.sim.grasp_scene import build_grasp_scene
from tactile_envs.sim.hand import PROX_MAX

FAST = GraspConfig(hold_time=0.5, disturbance_time=0.2)  # the coupled finger (the default)
BREAKAWAY = with_config(FAST, breakaway_torque=BREAKAWAY_TORQUE)


@pytest.fixture(scope="module")
def delivery():
    """The black mug's scene and a demonstrated delivery grasp (record, yaw)."""
    mug = make_object("mug_black")
    scene = build_grasp_scene(mug)
    recs, stats = collect_demonstrations(mug, "delivery", 1, seed=5, config=FAST)
    yield scene, recs[0], stats["yaws"][0]
    scene.close()


def _angles(out) -> tuple[np.ndarray, np.ndarray]:
    j = out.final_joints
    return (
        np.array([j[f"f{k}_prox"] for k in (1, 2, 3)]),
        np.array([j[f"f{k}_dist"] for k in (1, 2, 3)]),
    )


def test_fingers_stopped_at_the_proximal_link_break_away_and_wrap(delivery):
    scene, rec, yaw = delivery
    out = execute_grasp(scene, rec, "delivery", yaw=yaw, config=BREAKAWAY)
    prox, dist = _angles(out)
    broken = np.array(out.info["breakaway"])
    # a side grasp of the mug body: every finger's proximal link is stopped well short of its
    # limit, breaks away, and its distal link closes far past the coupled 1/3
    assert broken.all() and np.all(prox < 0.5 * PROX_MAX)
    assert np.all(dist - prox / 3.0 > 0.3), (prox, dist)
    assert out.lifted
    # the same grasp with the coupled finger (the default): the distal links stay near 1/3
    rigid = execute_grasp(scene, rec, "delivery", yaw=yaw, config=FAST)
    prox, dist = _angles(rigid)
    assert not any(rigid.info["breakaway"])
    np.testing.assert_allclose(dist, prox / 3.0, atol=0.06)  # the coupling is a soft equality


def test_a_finger_closing_freely_stays_coupled(delivery):
    scene, rec, yaw = delivery
    miss = np.array(rec, dtype=float)
    miss[16] += 0.25  # hand_position y: the hand closes beside the mug, on air
    out = execute_grasp(scene, miss, "delivery", yaw=yaw, config=BREAKAWAY)
    prox, dist = _angles(out)
    broken = np.array(out.info["breakaway"])
    free = ~broken
    # F1 and F2 close to their limit untouched (F3, the thumb, closing against them, may break
    # away and then curls its distal link to its limit)
    assert free[:2].all()
    np.testing.assert_allclose(prox[free], PROX_MAX, atol=0.01)
    np.testing.assert_allclose(dist[free], prox[free] / 3.0, atol=0.02)
    assert np.all(dist[broken] > DIST_MAX - 0.03)
    assert out.n_contacts == 0 and not out.lifted


def test_breakaway_torque_is_validated():
    with pytest.raises(ValueError, match="breakaway_torque"):
        GraspConfig(breakaway_torque=-1.0)
    with pytest.raises(ValueError, match="early_stop"):
        GraspConfig(early_stop=1)
