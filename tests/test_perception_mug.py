"""Tactile mug perception (tactile_envs.perception.mug) and the multi-fidelity rule it uses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tactile_envs.estimation import EstimatorConfig
from tactile_envs.exploration import ExplorationTask, multi_fidelity_touch, yaw_pose
from tactile_envs.objects import grasp_mug, make_mug, make_object
from tactile_envs.perception import (
    MugPerception,
    estimate_mug,
    handle_angle_error_deg,
    true_handle_direction,
)
from tactile_envs.perception.mug import LIP_BISECTIONS, PROFILE_HEIGHTS, TANGENT_HEIGHTS

Z0 = 0.7  # table height of the synthetic contacts


def _synthetic_contacts(a, b, height, yaw, centre):
    """Exact contacts of an elliptic body (semi-axes a along the handle, b across), two on the
    faces of a handle at azimuth ``yaw`` and one on the lip, world frame."""
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    pts, nrm = [], []
    for k, z in ((8, 0.012), (5, 0.05)):
        for th in 2 * np.pi * (np.arange(k) + 0.25) / k:
            if z > 0.03 and math.cos(th) > 0.8:
                continue  # no body contacts beside the handle
            xy = np.array([a * math.cos(th), b * math.sin(th)])
            n = np.array([xy[0] / a**2, xy[1] / b**2])
            pts.append([*(centre + rot @ xy), Z0 + z])
            nrm.append([*(rot @ (n / np.linalg.norm(n))), 0.0])
    for side in (1.0, -1.0):  # both faces of a 11 mm thick handle, 15 mm out
        xy = np.array([a + 0.015, side * 0.0055])
        pts.append([*(centre + rot @ xy), Z0 + 0.4 * height])
        nrm.append([*(rot @ np.array([0.0, side])), 0.0])
    pts.append([*(centre + rot @ np.array([-(a - 0.002), 0.0])), Z0 + height])
    nrm.append([0.0, 0.0, 1.0])
    return np.array(pts), np.array(nrm)


def test_estimate_recovers_an_elliptic_body_and_handle_from_exact_contacts():
    a, b, height, yaw = 0.05, 0.046, 0.094, 2.2
    centre = np.array([0.51, -0.02])
    pts, nrm = _synthetic_contacts(a, b, height, yaw, centre)
    est = estimate_mug(pts, nrm, Z0)
    np.testing.assert_allclose(est.dims, [2 * a, 2 * b, height], atol=1e-4)
    assert handle_angle_error_deg(est.handle_direction, [math.cos(yaw), math.sin(yaw), 0]) < 0.5
    np.testing.assert_allclose(est.body_centre[:2], centre, atol=1e-4)
    assert est.handle_found and est.n_handle_contacts == 2
    assert np.linalg.norm(est.handle_direction) == pytest.approx(1.0)
    assert est.handle_direction[2] == 0.0


def test_estimate_refuses_too_few_side_contacts():
    pts, nrm = _synthetic_contacts(0.045, 0.045, 0.1, 0.0, np.zeros(2))
    with pytest.raises(ValueError, match="at least 3 side contacts"):
        estimate_mug(pts[:2], nrm[:2], Z0)
    with pytest.raises(ValueError, match="normals must match"):
        estimate_mug(pts, nrm[:-1], Z0)


def test_ray_perception_of_a_procedural_mug_within_a_millimetre_and_a_degree():
    """A procedural (synthetic) elliptic mug at an arbitrary yaw, the default protocol and 5
    sampler touches: measured errors ~0.2 mm and ~0.3 deg."""
    obj = make_mug((9.6, 8.8, 10.5), name="mug_synthetic")
    yaw = -2.0
    per = MugPerception(obj, yaw)
    est = per.run(5)
    err = per.errors()
    assert np.abs(err["dims_error_mm"]).max() < 1.0
    assert err["handle_angle_error_deg"] < 2.0
    assert handle_angle_error_deg(est.handle_direction, true_handle_direction(obj, yaw)) < 2.0
    assert err["n_touches"] == per.n_initial + 5
    # ring, lip bisection, two profile rings, lip; then tangent lines (2 + 2 once one hits)
    fixed = 6 + LIP_BISECTIONS + len(PROFILE_HEIGHTS) * 6 + 3
    assert fixed + 1 <= per.n_initial <= fixed + len(TANGENT_HEIGHTS) * 6 + 3
    assert per.n_initial - fixed <= per.handle_lines + 2


def test_sparse_rings_still_place_an_elliptic_body():
    """With sparse rings (3 touches each at three heights) the body fit of the initial touches
    alone places an elliptic body and its handle, and policy touches keep it there. Measured on
    Stormtrooper at yaw 0.5925: max |dims error| 0.10 mm and handle error 0.07 deg after the
    initial touches, 0.10 mm and 0.06 deg after 20 more."""
    obj = make_object("mug_stormtrooper")
    per = MugPerception(obj, 0.5925, n_ring=3)
    per.initial_touches()
    assert per.n_initial >= 3 * (1 + len(PROFILE_HEIGHTS)) + LIP_BISECTIONS + 3
    e0 = per.errors()
    per.run(20)
    e20 = per.errors()
    for e in (e0, e20):
        assert np.abs(e["dims_error_mm"]).max() < 0.5
        assert e["handle_angle_error_deg"] < 1.0
    assert per.task.touches_taken == 20


def test_multi_fidelity_touch_is_the_policies_rule():
    from policies import MultiFidelity

    obj = make_object("sphere")
    task = ExplorationTask(obj, yaw_pose(0.0, np.zeros(3)), EstimatorConfig(resolution=16))
    for p in obj.extreme_points():
        task.add_given_contact(p)
    k = multi_fidelity_touch(task)
    cand = task.candidates
    assert 0 <= k < len(cand) and cand.mask[k] == 1
    assert MultiFidelity()(task) == k


def test_bad_arguments_are_refused():
    obj = make_object("mug_sushi")
    with pytest.raises(ValueError, match="touch_model"):
        MugPerception(obj, touch_model="laser")
    with pytest.raises(TypeError, match="touch_policy"):
        MugPerception(obj, touch_policy=3)
    with pytest.raises(ValueError, match="n_ring"):
        MugPerception(obj, n_ring=2)
    with pytest.raises(ValueError, match="directions need a horizontal part"):
        handle_angle_error_deg([0, 0, 1], [1, 0, 0])


@pytest.mark.parametrize(
    ("mug_id", "yaw"),
    [
        (3, 0.86),  # rounded-square body, C handle, large gap, low handle
        (7, 1.97),  # tapered body (wide top), square handle, large gap, low handle
        (12, 2.73),  # barrel body, square handle, small gap, low handle
    ],
)
def test_ray_perception_of_family_mugs_of_other_profiles_and_handles(mug_id, yaw):
    """Train-split family mugs whose bodies are not circles nor cylinders: the superellipse body
    with a height profile gives the widest section's L and W and the lip height, the tangent lines
    at several heights find a low handle. Measured after 5 sampler touches: dims within 0.5 mm,
    handle within 2 deg (a single circle fitted at the foot: 31, 55 and 176 deg off and dims up to
    25 mm off, even after 20 touches)."""
    from tactile_envs.objects.mug_families import family_mug

    obj = family_mug(mug_id)
    per = MugPerception(obj, yaw)
    est = per.run(5)
    err = per.errors()
    assert np.abs(err["dims_error_mm"]).max() < 1.0
    assert err["handle_angle_error_deg"] < 4.0
    assert est.handle_found


def test_estimate_recovers_a_tapered_rounded_square_body_from_exact_contacts():
    """Exact contacts of a superellipse body (exponent 4, sides 2a x 2b at mid height) whose
    section grows linearly with height (k1 = 0.2: the lip section 1.1 times the mid one): L and W
    are the widest (lip) section's sides, the handle lies between its two faces."""
    a, b, height, k1, yaw = 0.042, 0.04, 0.11, 0.2, -0.7
    centre = np.array([0.5, 0.03])
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    pts, nrm = [], []
    for j, z in enumerate((0.012, 0.5 * height, height - 0.004)):
        s = 1.0 + k1 * (z / height - 0.5)
        for t in 2 * np.pi * (np.arange(12) + j / 3) / 12:
            if z > 0.03 and math.cos(t) > 0.8:
                continue
            ct, st = math.cos(t), math.sin(t)
            xy = s * np.array([a * np.sign(ct) * abs(ct) ** 0.5, b * np.sign(st) * abs(st) ** 0.5])
            g = np.array(
                [np.sign(xy[0]) * abs(xy[0] / (a * s)) ** 3 / a,
                 np.sign(xy[1]) * abs(xy[1] / (b * s)) ** 3 / b]
            )  # fmt: skip
            pts.append([*(centre + rot @ xy), Z0 + z])
            nrm.append([*(rot @ (g / np.linalg.norm(g))), 0.0])
    for side in (1.0, -1.0):  # both faces of the handle at mid height (section scale 1)
        xy = np.array([a + 0.02, side * 0.005])
        pts.append([*(centre + rot @ xy), Z0 + 0.5 * height])
        nrm.append([*(rot @ np.array([0.0, side])), 0.0])
    pts.append([*(centre + rot @ np.array([-(a * 1.1 - 0.002), 0.0])), Z0 + height])
    nrm.append([0.0, 0.0, 1.0])
    est = estimate_mug(np.array(pts), np.array(nrm), Z0)
    s_max = 1.0 + 0.5 * k1
    np.testing.assert_allclose(est.dims, [2 * a * s_max, 2 * b * s_max, height], atol=3e-4)
    assert handle_angle_error_deg(est.handle_direction, [math.cos(yaw), math.sin(yaw), 0]) < 0.5
    np.testing.assert_allclose(est.body_centre[:2], centre, atol=3e-4)
    assert est.n_handle_contacts == 2


def test_the_region_of_interest_is_the_workspace_box_not_the_mugs_box() -> None:
    """The perception's region is MUG_WORKSPACE about the presentation point, the same for a
    small and a large mug at any yaw (nothing of the mug's own box)."""
    from tactile_envs.exploration import TaskSettings
    from tactile_envs.perception.mug import MUG_WORKSPACE, MugPerception

    regions = []
    for name, yaw in (("mug_black", 0.3), ("mug_pluto", -2.0)):
        per = MugPerception(make_object(name), yaw, position=(0.5, 0.1, 0.7))
        regions.append((per.task.region.lo.copy(), per.task.region.hi.copy()))
    half, height = MUG_WORKSPACE
    for lo, hi in regions:
        np.testing.assert_allclose(lo, [0.5 - half, 0.1 - half, 0.7])
        np.testing.assert_allclose(hi, [0.5 + half, 0.1 + half, 0.7 + height])
    # centred on the presentation point the env names, wherever the mug's own origin stands
    per = MugPerception(
        make_object("mug_black"), 1.0, position=(0.53, 0.02, 0.7), workspace_centre=(0.5, 0.0)
    )
    np.testing.assert_allclose(per.task.region.lo, [0.5 - half, -half, 0.7])
    np.testing.assert_allclose(per.task.region.hi, [0.5 + half, half, 0.7 + height])
    with pytest.raises(ValueError, match="hi > lo"):
        TaskSettings(region=((0, 0, 0), (1, -1, 1)))
    with pytest.raises(ValueError, match="two points of 3 metres"):
        TaskSettings(region=((0, 0), (1, 1)))


def test_a_body_off_the_workspace_centre_is_found_by_a_second_ring() -> None:
    # a tall narrow test mug standing 2.9 cm off the centre, where every line of the first ring
    # (aimed at the workspace centre, 12 mm up) passes it but two: measured in TouchThenGrasp-v0
    obj = grasp_mug("suite:9305")
    pos = np.array([0.529251124, 1.26743542e-06, 0.7])
    per = MugPerception(
        obj, -2.441191071512945, position=pos, workspace_centre=(0.5, 0.0), fingertip_radius=0.0
    )
    per.run(0)
    e = per.errors()
    # measured: 0.18 deg, dims within 0.12 mm (before: no estimate, "need at least 3 side
    # contacts")
    assert e["handle_angle_error_deg"] < 2.0
    assert np.max(np.abs(e["dims_error_mm"])) < 1.0


def test_a_handle_at_the_workspace_centre_does_not_make_a_metres_wide_body():
    """suite:9814 (a rounded square) with its handle at the workspace centre: the first ring's
    lines meet the handle at nearly one point and one flat side nearly on a line. Their
    circumcircles (7 mm and 22 m) used to start the body fit, which ran away to dims of 22.6 m
    and a handle 106 deg off (TouchThenGrasp-v0, zero-radius lines); the circles are now held to
    the radii a mug can have. Measured after the fix: 0.1 mm and 0.3 deg."""
    import gymnasium as gym

    env = gym.make("TouchThenGrasp-v0", mugs="suite:test")
    try:
        _, info = env.reset(seed=579362555)
    finally:
        env.close()
    assert info["mug"] == "suite:9814"
    assert np.max(np.abs(info["dims_error_mm"])) < 3.0, info["dims_error_mm"]
    assert info["handle_angle_error_deg"] < 5.0


def test_a_barrel_body_grazed_by_a_tangent_line_is_not_taken_for_the_handle():
    """suite:9398 (a barrel profile, bulge 0.13): a tangent line meant to pass the body grazes
    its bulge, outside the first body fit by more than the handle margin, with the contact normal
    across the line. That contact used to end the handle search after two lines, the handle was
    then guessed from the GPIS surface and came out 62 deg off (TouchThenGrasp-v1); a handle
    contact must now face the line. Measured after the fix: 3.7 deg, after 7 lines."""
    import gymnasium as gym

    env = gym.make("TouchThenGrasp-v1", mugs="suite:test", K=32, touch_budget=10)
    try:
        _, info = env.reset(seed=1367864806)
    finally:
        env.close()
    assert info["mug"] == "suite:9398"
    assert info["handle_angle_error_deg"] < 10.0, info["handle_angle_error_deg"]
