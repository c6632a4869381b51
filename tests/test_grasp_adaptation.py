"""Fitting a retrieved grasp to the novel mug: agreement with the demonstrator's own rules, the
env's and planners' use of it, and its measured effect in MuJoCo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies.grasping.demonstrator import demonstration_trial
from tactile_envs.grasp_adaptation import adapt_grasp_record, body_radius_along
from tactile_envs.grasp_records import (
    GRASP_RECORD_DIM,
    KINEMATICS_FIELDS,
    TASK_NAMES,
    field_columns,
    grasp_record,
    preferred_approach,
    unpack_grasp_record,
)
from tactile_envs.objects import make_mug
from tactile_envs.perception import true_handle_direction
from tactile_envs.rotations import quat_to_mat


def _demo(obj, task: str, seed: int, yaw: float) -> np.ndarray:
    _, g = demonstration_trial(obj, task, np.random.default_rng(seed), yaw=yaw)
    return grasp_record(task, obj.dims, g, np.zeros(3))


def _palm(record: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    f = unpack_grasp_record(record)
    return f["hand_position"], quat_to_mat(f["hand_quaternion"])


def test_body_radius_along_an_ellipse() -> None:
    dims = (0.10, 0.06, 0.1)
    h = np.array([math.cos(0.4), math.sin(0.4), 0.0])
    assert body_radius_along(dims, h, h) == pytest.approx(0.05)
    perp = np.array([-h[1], h[0], 0.0])
    assert body_radius_along(dims, h, perp) == pytest.approx(0.03)
    d = np.array([math.cos(0.4 + 0.7), math.sin(0.4 + 0.7), 0.0])
    want = 1.0 / math.hypot(math.cos(0.7) / 0.05, math.sin(0.7) / 0.03)
    assert body_radius_along(dims, h, d) == pytest.approx(want)


@pytest.mark.parametrize("task", ["delivery", "transportation"])
def test_turning_a_grasp_keeps_its_pose_relative_to_the_approach_direction(task: str) -> None:
    """Same mug, another approach direction: the palm pose is the record's turned about the
    vertical by the angle between the two approaches (Rz(d) p, Rz(d) R), so it is unchanged in
    the frame of the approach direction (the thesis's stand-in for the mug's orientation)."""
    obj = make_mug((0.09, 0.085, 0.11), units="m", name="m")
    for seed, (y1, y2) in enumerate([(0.3, 1.9), (-2.5, 0.1), (1.0, -1.4)]):
        rec = _demo(obj, task, seed, y1)
        have = unpack_grasp_record(rec)["approach"]
        handle = true_handle_direction(obj, y2)
        want = preferred_approach(task, handle)
        got = adapt_grasp_record(rec, obj.dims, handle)
        d = math.atan2(want[1], want[0]) - math.atan2(have[1], have[0])
        c, s = math.cos(d), math.sin(d)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        p0, r0 = _palm(rec)
        p1, r1 = _palm(got)
        np.testing.assert_allclose(p1, rz @ p0, atol=1e-9)
        np.testing.assert_allclose(r1, rz @ r0, atol=1e-9)
        np.testing.assert_allclose(unpack_grasp_record(got)["approach"], want, atol=1e-12)

        def frame(a: np.ndarray) -> np.ndarray:
            x = np.array([a[0], a[1], 0.0]) / math.hypot(a[0], a[1])
            return np.stack([x, np.cross([0.0, 0.0, 1.0], x), [0.0, 0.0, 1.0]], axis=1)

        np.testing.assert_allclose(frame(want).T @ p1, frame(have).T @ p0, atol=1e-9)
        # the fingers are kept
        np.testing.assert_array_equal(
            unpack_grasp_record(got)["joint_init"], unpack_grasp_record(rec)["joint_init"]
        )


@pytest.mark.parametrize("task", ["delivery", "transportation"])
def test_resizing_a_grasp_is_the_demonstration_on_the_other_mug(task: str) -> None:
    """Same draws, same yaw, another size: the demonstrator's palm keeps its stand-off from the
    surface and its clearance over the lip (a top grasp rises so that the open fingertips clear
    the table), and so does the adapted grasp (palm pose; the demonstrator may widen the spread
    for a wider mug)."""
    # round bodies: the demonstrator's approach is within +-25 deg of the handle, and the
    # adaptation reads the radius along the approach as if it pointed at the handle
    big = make_mug((0.100, 0.100, 0.125), units="m", name="big")
    small = make_mug((0.090, 0.090, 0.095), units="m", name="small")  # shorter: fingers clear
    for seed, yaw in enumerate((0.2, -1.3, 2.6)):
        rec_big = _demo(big, task, seed, yaw)
        rec_small = _demo(small, task, seed, yaw)
        approach = unpack_grasp_record(rec_big)["approach"]
        handle = approach if task == "delivery" else -approach  # the record's own orientation
        got = adapt_grasp_record(rec_big, small.dims, handle)
        np.testing.assert_allclose(_palm(got)[0], _palm(rec_small)[0], atol=1e-9)
        np.testing.assert_allclose(_palm(got)[1], _palm(rec_small)[1], atol=1e-9)
        np.testing.assert_allclose(unpack_grasp_record(got)["object_dims"], small.dims)


def test_the_same_mug_and_approach_leave_the_grasp_as_it_is_and_bad_input_is_named() -> None:
    obj = make_mug((0.08, 0.08, 0.1), units="m", name="m")
    rec = _demo(obj, "delivery", 0, 0.5)
    f = unpack_grasp_record(rec)
    same = adapt_grasp_record(rec, obj.dims, f["approach"])  # delivery points at the handle
    np.testing.assert_allclose(same, rec, atol=1e-12)
    with pytest.raises(ValueError, match="record"):
        adapt_grasp_record(np.zeros(GRASP_RECORD_DIM - 1), obj.dims, f["approach"])
    with pytest.raises(ValueError, match="object_dims"):
        adapt_grasp_record(rec, (0.1, -0.1, 0.1), f["approach"])
    with pytest.raises(ValueError, match="handle_direction"):
        adapt_grasp_record(rec, obj.dims, (0.0, 0.0, 1.0))
    no_task = rec.copy()
    no_task[:2] = 0.0
    with pytest.raises(ValueError, match="names no task"):
        adapt_grasp_record(no_task, obj.dims, f["approach"])


def test_a_grasp_is_fitted_by_its_own_tasks_rule() -> None:
    """A side grasp stays a side grasp pointing at the handle, a top grasp keeps its thumb
    opposite it, whichever episode they are executed in."""
    obj = make_mug((0.09, 0.085, 0.11), units="m", name="m")
    handle = true_handle_direction(obj, 1.2)
    for task in ("delivery", "transportation"):
        got = adapt_grasp_record(_demo(obj, task, 1, -0.4), obj.dims, handle)
        want = preferred_approach(task, handle)
        np.testing.assert_allclose(unpack_grasp_record(got)["approach"], want, atol=1e-12)
        palm_normal = _palm(got)[1][:, 2]
        if task == "delivery":  # horizontal, pointing at the handle
            np.testing.assert_allclose(palm_normal, want, atol=1e-9)
        else:  # straight down
            assert palm_normal[2] < -0.99


def test_the_env_executes_the_codebook_grasp_fitted_to_what_it_observed() -> None:
    from tactile_envs.envs.task_grasp import TaskGraspEnv

    for adapt in (True, False):
        env = TaskGraspEnv(mugs="suite:test", adapt_grasps=adapt, friction_range=(1.0, 1.0))
        try:
            obs, _ = env.reset(seed=3, options={"task": "transportation"})
            # a delivery grasp in a transportation episode: fitted by the delivery rule
            k = int(np.flatnonzero(np.argmax(env.codebook_records[:, :2], axis=1) == 1)[0])
            assert TASK_NAMES[int(np.argmax(env.codebook_records[k, :2]))] == "delivery"
            _, _, _, _, info = env.step(k)
            rec = env.codebook_records[k]
            want = rec
            if adapt:
                dims, hw = obs["object_dims"].astype(float), obs["handle_direction"].astype(float)
                want = adapt_grasp_record(rec, dims, hw)
            cols = field_columns(KINEMATICS_FIELDS)
            np.testing.assert_allclose(info["executed_record"][cols], want[cols], atol=1e-6)
        finally:
            env.close()
    with pytest.raises(TypeError, match="adapt_grasps"):
        TaskGraspEnv(adapt_grasps="yes")


def test_fitting_the_retrieved_grasps_raises_the_som_planners_success_on_test_mugs() -> None:
    """The SOM planner on 40 trials of the mug families' test split (10 mugs x 2 tasks x 2 yaws,
    the WAM, friction 1.0), the same trials with and without the fit (measured: 20 vs 15)."""
    from policies.grasping.evaluation import evaluate, fit_planners, make_trials, trial_mugs
    from policies.som import GraspCodebook
    from tactile_envs._paths import assets_dir
    from tactile_envs.grasp_records import TASK_NAMES
    from tactile_envs.sim.mug_presentation import WAM_HANDLE_AZIMUTH_RANGE

    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    mugs = trial_mugs("suite:test", 10)
    trials = make_trials(mugs, TASK_NAMES, 2, seed=5, azimuth_range=WAM_HANDLE_AZIMUTH_RANGE)
    kw = {"mugs": "suite:test", "friction_range": (1.0, 1.0), "mass_range": (1.0, 1.0)}
    fitted = fit_planners(None, codebook, 0, ("som",), adapt_grasps=True)["som"]
    verbatim = fit_planners(None, codebook, 0, ("som",), adapt_grasps=False)["som"]
    res = evaluate({"fitted": fitted, "verbatim": verbatim}, trials, workers=1, env_kwargs=kw)
    n_fit = sum(r["success"] for r in res["fitted"])
    n_raw = sum(r["success"] for r in res["verbatim"])
    print(f"SOM on 40 test-family trials: fitted {n_fit}, as demonstrated {n_raw}")
    assert n_fit >= n_raw + 3, (n_fit, n_raw)
