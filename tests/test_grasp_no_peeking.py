"""No peeking at the mug: TaskGrasp-v0 places the grasp where the robot believes the mug is (its
perceived body centre), and the perception of ``perception="tactile"`` reports the body axis in
the grasp scene's world (the touches and the grasp act on one mug where it stands)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import mujoco
import numpy as np

from policies.grasping import CodebookPlanner
from policies.som import GraspCodebook
from tactile_envs._paths import assets_dir
from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.grasp_records import KINEMATICS_FIELDS, field_columns

OPTIONS = {"mug": "mug_black", "task": "delivery", "yaw": math.radians(90.0)}


def _true_centre(env: TaskGraspEnv) -> np.ndarray:
    """The true body centre of the episode's mug (test-side knowledge, never the planner's)."""
    ep = env._episode
    scene = env._scene(ep["mug"])
    scene.place_object(ep["yaw"])
    mujoco.mj_forward(scene.model, scene.data)
    return scene.object_centre()


def test_the_grasp_is_placed_at_the_perceived_body_centre() -> None:
    env = TaskGraspEnv(action_type="raw", mugs="training", friction_range=(1.0, 1.0))
    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    planner = CodebookPlanner(codebook, "som")
    obs, _ = env.reset(seed=3, options=OPTIONS)
    trial = {
        **OPTIONS,
        "object_dims": obs["object_dims"],
        "handle_direction": obs["handle_direction"],
    }
    action = planner.plan_trial(trial)[field_columns(KINEMATICS_FIELDS)].astype(np.float32)
    _, r_truth, _, _, truth = env.step(action)
    assert truth["lifted"], "the SOM's delivery grasp of the black mug lifts it at friction 1"

    def with_belief(offset: np.ndarray) -> dict:
        obs, _ = env.reset(seed=3, options=OPTIONS)
        centre = _true_centre(env) + offset
        base = centre - np.array([0.0, 0.0, 0.5 * float(obs["object_dims"][2])])
        env.set_perceived_mug(
            SimpleNamespace(
                dims=obs["object_dims"].astype(float),
                handle_direction=obs["handle_direction"].astype(float),
                body_centre=base,
            )
        )
        return env.step(action)[4]

    # believed where it is: the same trial as with the truth
    same = with_belief(np.zeros(3))
    assert same["lifted"] == truth["lifted"] and same["reward_lift"] == truth["reward_lift"]
    np.testing.assert_allclose(same["lift_height"], truth["lift_height"], atol=1e-6)
    # believed 25 cm higher: the hand closes on air there, whatever the true mug's place
    away = with_belief(np.array([0.0, 0.0, 0.25]))
    assert not away["lifted"] and away["lift_height"] < 0.01
    env.close()


def test_tactile_perception_reports_the_body_axis_where_the_grasp_scene_stands_the_mug() -> None:
    env = TaskGraspEnv(mugs="suite:test", perception="tactile", touch_budget=5)
    for seed in (0, 1):
        _, info = env.reset(seed=seed)
        est = env._episode["estimate"]
        believed = env._believed_centre()
        np.testing.assert_allclose(believed[:2], est.body_centre[:2])
        # the estimate is of this scene's mug: within a few mm of its true axis (ray touches)
        assert np.linalg.norm(believed[:2] - _true_centre(env)[:2]) < 0.003
        assert 0.0 <= info["centre_error_mm"] < 3.0
    env.close()
