"""How the mug is presented to the WAM: the handle's azimuth, and why (the arm's reach)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.sim.mug_presentation import (
    WAM_HANDLE_AZIMUTH_RANGE,
    handle_azimuth_deg,
    mug_yaw,
    presentation_range,
)


@pytest.mark.parametrize("handle", [(1.0, 0.0, 0.0), (0.6, -0.8, 0.0)])
def test_mug_yaw_puts_the_handle_at_the_mapped_azimuth(handle) -> None:
    lo, hi = 30.0, 120.0
    for u in np.linspace(-math.pi, math.pi, 41):
        yaw = mug_yaw(float(u), handle, (lo, hi))
        az = handle_azimuth_deg(handle, yaw)
        want = math.copysign(lo + abs(u) / math.pi * (hi - lo), u if u != 0 else 1.0)
        assert az == pytest.approx(want, abs=1e-9)
        assert -math.pi <= yaw < math.pi
    # any yaw: the draw itself
    assert mug_yaw(0.7, handle, None) == 0.7


def test_presentation_settings_and_bad_values() -> None:
    assert presentation_range("wam") == WAM_HANDLE_AZIMUTH_RANGE
    assert presentation_range("floating") is None
    assert presentation_range("wam", None) is None
    assert presentation_range("floating", (10, 20)) == (10.0, 20.0)
    for bad in ((120, 30), (0, 190), (float("nan"), 10), (1, 2, 3), "sideways"):
        with pytest.raises(ValueError, match="handle_azimuth_range"):
            presentation_range("wam", bad)
    with pytest.raises(ValueError, match="uniform draw"):
        mug_yaw(4.0, (1, 0, 0), (30, 120))


def test_the_env_presents_the_handle_to_the_side_with_the_wam_and_anywhere_floating() -> None:
    """Same seeds, same draws: the WAM env turns each mug so that its handle is within
    +-[30, 120] deg; the floating env keeps the uniform yaw of the same draw."""
    wam = TaskGraspEnv(mugs="suite:test", action_type="raw")
    flo = TaskGraspEnv(mugs="suite:test", action_type="raw", arm="floating")
    assert wam.arm == "wam" and wam.handle_azimuth_range == WAM_HANDLE_AZIMUTH_RANGE
    azimuths, yaws = [], []
    try:
        for seed in range(12):
            _, info_w = wam.reset(seed=seed)
            _, info_f = flo.reset(seed=seed)
            assert info_w["mug"] == info_f["mug"]
            ep = wam._episode
            azimuths.append(handle_azimuth_deg(ep["obj"].handle_direction, ep["yaw"]))
            yaws.append(flo._episode["yaw"])
            u = flo._episode["yaw"]  # the floating env's yaw is the draw itself
            assert ep["yaw"] == pytest.approx(
                mug_yaw(u, ep["obj"].handle_direction, WAM_HANDLE_AZIMUTH_RANGE)
            )
    finally:
        wam.close()
        flo.close()
    assert all(30.0 - 1e-9 <= abs(a) <= 120.0 + 1e-9 for a in azimuths), azimuths
    assert any(a > 0 for a in azimuths) and any(a < 0 for a in azimuths)
    # an explicit yaw is kept as given
    env = TaskGraspEnv(mugs="novel", action_type="raw")
    try:
        env.reset(seed=0, options={"yaw": 0.25})
        assert env._episode["yaw"] == 0.25
    finally:
        env.close()


def test_the_wam_reaches_the_delivery_approach_only_with_the_handle_to_the_side() -> None:
    """The measured reason for the presentation: a demonstrated side grasp pointing at the handle
    is in the WAM's reach with the handle 75 deg to the side, not with the handle pointing straight
    away from the robot (the palm horizontal close to the arm's own base) nor at it (reaching
    round the mug and pointing back)."""
    from policies.grasping.demonstrator import demonstration_trial
    from tactile_envs.objects.grasp_mugs import grasp_mug
    from tactile_envs.rotations import quat_to_mat
    from tactile_envs.sim.grasp_scene import build_grasp_scene

    obj = grasp_mug("suite:9000")
    scene = build_grasp_scene(obj, arm="wam")
    try:
        reach = {}
        for az in (0.0, 75.0, -75.0, 180.0):
            yaw = math.radians(az) - math.atan2(obj.handle_direction[1], obj.handle_direction[0])
            _, g = demonstration_trial(obj, "delivery", np.random.default_rng(0), yaw=yaw)
            scene.place_object(yaw)
            mujoco.mj_forward(scene.model, scene.data)
            rot = quat_to_mat(g["hand_quaternion"])
            target = scene.object_centre() + g["hand_position"]
            pre = target - 0.08 * rot[:, 2]
            reach[az] = all(scene.solve_palm_ik(p, rot).success for p in (pre, target))
    finally:
        scene.close()
    assert reach == {0.0: False, 75.0: True, -75.0: True, 180.0: False}, reach
