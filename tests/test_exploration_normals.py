"""Contact normals and free-space segments as touch evidence: helpers, task, env, policies."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tactile_envs  # noqa: F401
from tactile_envs.exploration import TaskSettings
from tactile_envs.exploration.evidence import (
    check_normal_noise_deg,
    measured_normal,
    perturb_normal,
    segment_points,
)
from tactile_envs.exploration.lines import ApproachLine

SMALL = dict(object="sphere", R=16, K=32, touch_budget=6)
CHECKPOINT = Path(__file__).resolve().parent.parent / "assets/checkpoints/exploration_ppo.zip"


def make(**kw) -> gym.Env:
    return gym.make("TactileExploration-v0", **{**SMALL, **kw})


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, axis=-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


# ---------------------------------------------------------------- helpers
def test_measured_normal_is_unit_and_flipped_against_the_approach():
    u = np.array([0.0, 0.0, -1.0])  # approaching from above
    np.testing.assert_allclose(measured_normal([0.0, 0.0, 2.0], u), [0.0, 0.0, 1.0])
    # Pointing into the object (along the approach): flipped, not refused.
    np.testing.assert_allclose(measured_normal([0.0, 0.6, -0.8], u), [0.0, -0.6, 0.8])


@pytest.mark.parametrize(
    "normal, match",
    [
        (None, "needs the touch result's normal"),
        ([np.nan, 0.0, 1.0], "finite 3-vector"),
        ([np.inf, 0.0, 1.0], "finite 3-vector"),
        ([0.0, 1.0], "finite 3-vector"),
        ([0.0, 0.0, 0.0], "non-zero length"),
    ],
)
def test_measured_normal_refuses_bad_input(normal, match):
    with pytest.raises(ValueError, match=match):
        measured_normal(normal, np.array([0.0, 0.0, -1.0]))


@pytest.mark.parametrize("bad", [-1.0, 90.0, 120.0, float("nan")])
def test_normal_noise_deg_outside_0_90_is_refused(bad):
    with pytest.raises(ValueError, match="normal_noise_deg"):
        check_normal_noise_deg(bad)
    with pytest.raises(ValueError, match="normal_noise_deg"):
        make(contact_normals=True, normal_noise_deg=bad)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="approach_evidence"):
        TaskSettings(approach_evidence="everywhere")
    with pytest.raises(TypeError, match="contact_normals"):
        TaskSettings(contact_normals="yes")
    with pytest.raises(ValueError, match="gradient_scale"):
        TaskSettings(gradient_scale=0.0)


def test_perturbed_normal_angles_follow_the_half_normal_and_are_seeded():
    n = np.array([0.3, -0.4, np.sqrt(1 - 0.25)])
    rng = np.random.default_rng(0)
    out = np.array([perturb_normal(n, 10.0, rng) for _ in range(4000)])
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-12)
    ang = angle_deg(out, n)
    # |N(0, 10 deg)|: mean 10 sqrt(2 / pi) deg, rms 10 deg; deviation directions uniform.
    assert ang.mean() == pytest.approx(10.0 * np.sqrt(2.0 / np.pi), rel=0.05)
    assert np.sqrt(np.mean(ang**2)) == pytest.approx(10.0, rel=0.05)
    assert np.linalg.norm((out - n).mean(axis=0)) < 0.2 * np.mean(np.linalg.norm(out - n, axis=1))
    again = perturb_normal(n, 10.0, np.random.default_rng(0))
    np.testing.assert_array_equal(again, out[0])
    np.testing.assert_array_equal(perturb_normal(n, 0.0, rng), n)


def test_segment_points_lie_on_the_free_part_at_the_spacing():
    u = np.array([1.0, 0.0, 0.0])
    line = ApproachLine(np.zeros(3), u, np.array([-1.0, 0.0, 0.0]), 1.0, 2.0)
    pts, d = segment_points(line, np.array([0.05, 0.0, 0.0]), 0.25)
    np.testing.assert_allclose(d, [0.25, 0.5, 0.75, 1.0])  # all before the start, 1.05 back
    np.testing.assert_allclose(pts[:, 0], 0.05 - d)
    assert segment_points(line, np.array([-0.9, 0.0, 0.0]), 0.25)[0].shape == (0, 3)


# ---------------------------------------------------------------- task
@dataclass
class FakeTouch:
    status: str
    point: np.ndarray | None
    normal: np.ndarray | None = None


def _task(**settings):
    env = make(**settings)
    env.reset(seed=0)
    return env.unwrapped.task, env


def test_apply_adds_a_gradient_block_and_flips_inward_normals():
    task, env = _task(contact_normals=True)
    post = task.estimator.posterior
    n0, g0 = post.n_observations, post.n_gradient_observations
    line = task.line_for_candidate(0)
    hit = env.unwrapped.simulate_touch(line)
    assert hit.status == "contact"
    task.apply(line, FakeTouch("contact", hit.point, -hit.normal))  # reported inward
    assert post.n_gradient_observations == g0 + 3
    assert post.n_observations == n0 + 4 + 1  # the block and the line's start
    np.testing.assert_allclose(task.last_normal, hit.normal, atol=1e-12)
    # The observed gradient (slope s along the normal) is the last block's value.
    _, y = post.observations
    np.testing.assert_allclose(y[-4:-1], task.gradient_scale * hit.normal, atol=1e-12)


@pytest.mark.parametrize("normal", [None, [np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]])
def test_apply_refuses_a_bad_normal_and_leaves_the_estimate(normal):
    task, env = _task(contact_normals=True)
    line = task.line_for_candidate(0)
    hit = env.unwrapped.simulate_touch(line)
    n0, t0 = task.estimator.posterior.n_observations, task.estimator.n_touches
    with pytest.raises(ValueError, match="normal"):
        task.apply(line, FakeTouch("contact", hit.point, normal))
    assert task.estimator.posterior.n_observations == n0
    assert task.estimator.n_touches == t0


def test_segment_evidence_adds_exterior_points_along_the_approach():
    task, env = _task(approach_evidence="segment")
    post = task.estimator.posterior
    line = task.line_for_candidate(0)
    hit = env.unwrapped.simulate_touch(line)
    ext0 = len(post.exterior_points)
    task.apply(line, hit)
    expected, _ = segment_points(line, hit.point, task.segment_spacing / task.region.scale)
    inside = task.region.contains(expected)
    assert len(post.exterior_points) == ext0 + 1 + int(inside.sum())  # + the line's start
    _, y = post.observations
    assert np.all((y[-int(inside.sum()) :] > 0) & (y[-int(inside.sum()) :] <= 1.0))
    assert post.n_gradient_observations == 0  # composes: no normals unless asked


# ---------------------------------------------------------------- env
def test_default_env_has_no_gradient_rows_and_zero_normals():
    env = make()
    obs, _ = env.reset(seed=0)
    obs, *_, info = env.step(0)
    assert env.unwrapped.estimator.posterior.n_gradient_observations == 0
    assert not np.any(obs["touch_normals"])
    np.testing.assert_array_equal(info["contact_normal"], np.zeros(3))
    assert env.observation_space["touch_normals"].contains(obs["touch_normals"])


def test_ray_normals_are_the_true_surface_normals():
    env = make(contact_normals=True)
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    for k in range(4):
        obs, *_, info = env.step(k)
        if info["miss"]:
            continue
        task = base.task
        local = (info["contact_point"] - task.pose[:3, 3]) @ task.pose[:3, :3]
        true = task.obj.surface_normal(local[None, :])[0] @ task.pose[:3, :3].T
        assert angle_deg(info["contact_normal"], true) < 5.0  # facets of the sphere's mesh
    n = int(obs["touch_count"][0])
    rows = obs["touch_normals"][:n]
    given = np.all(rows == 0, axis=1)  # the bottom point is given, without a normal
    np.testing.assert_allclose(np.linalg.norm(rows[~given], axis=1), 1.0, atol=1e-6)
    assert env.observation_space.contains(obs)


def test_normal_noise_is_drawn_from_the_env_rng_deterministically():
    def initial_normals(deg, seed):
        env = make(contact_normals=True, normal_noise_deg=deg)
        env.reset(seed=seed)
        return env.unwrapped.estimator.touch_normals

    clean = initial_normals(0.0, 3)
    noisy = initial_normals(15.0, 3)
    np.testing.assert_array_equal(noisy, initial_normals(15.0, 3))
    has = np.any(clean != 0, axis=1)
    ang = angle_deg(noisy[has], clean[has])
    assert np.all(ang > 0.0) and np.all(ang < 89.0)
    assert not np.array_equal(noisy, initial_normals(15.0, 4))


@pytest.mark.parametrize("policy", ["multi_fidelity", "mutual_information", "random"])
@pytest.mark.parametrize(
    "kw",
    [{}, {"contact_normals": True, "approach_evidence": "segment", "normal_noise_deg": 5.0}],
)
def test_policies_run_unchanged_with_either_setting(policy, kw):
    from policies.rollout import make_policy, run_episode

    env = make(touch_budget=3, max_episode_steps=3, **kw)
    rows = run_episode(env, make_policy(policy, env, seed=0), seed=0)
    assert len(rows) == 4 and all(np.isfinite(r["chamfer_norm"]) for r in rows)


def test_learned_checkpoint_loads_and_runs_with_normals():
    from policies.learned import LearnedPolicy

    env = make(
        object="cylinder",
        R=24,
        K=64,
        touch_budget=3,
        contact_normals=True,
        approach_evidence="segment",
    )
    policy = LearnedPolicy.load(CHECKPOINT, env=env.unwrapped, seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, *_, info = env.step(policy.act(obs))
    assert env.unwrapped.estimator.posterior.n_gradient_observations > 0
    assert np.isfinite(info["chamfer_norm"])


def test_normals_help_on_average_over_seeds():
    """Measured ordering: with normals the duck's Chamfer after 8 touches is lower on average."""
    from policies.rollout import make_policy, run_episode

    final = {}
    for normals in (False, True):
        vals = []
        for seed in range(3):
            env = make(object="duck", R=20, K=48, touch_budget=8, max_episode_steps=8,
                       randomize_pose=True, contact_normals=normals)  # fmt: skip
            rows = run_episode(env, make_policy("multi_fidelity", env, seed=seed), seed=seed)
            vals.append(rows[-1]["chamfer_norm"])
        final[normals] = float(np.mean(vals))
    assert final[True] < final[False]


def test_physics_normals_are_the_contact_frame_and_face_outwards():
    env = make(contact_normals=True, touch_model="physics", touch_budget=2)
    env.reset(seed=0)
    task = env.unwrapped.task
    checked = 0
    for k in range(2):
        *_, info = env.step(k)
        if info["miss"] or info["unreachable"]:
            continue
        local = (info["contact_point"] - task.pose[:3, 3]) @ task.pose[:3, :3]
        true = task.obj.surface_normal(local[None, :])[0] @ task.pose[:3, :3].T
        assert angle_deg(info["contact_normal"], true) < 10.0
        checked += 1
    # The initial side and top touches are physics touches too: outward from the centre.
    normals = task.estimator.touch_normals
    has = np.any(normals != 0, axis=1)
    centre = task.pose[:3, 3] + [0.0, 0.0, 0.06]  # the 0.12 m sphere stands on the table
    radial = task.estimator.touches[has] - centre
    assert has.sum() >= 4 and checked >= 1
    assert np.all(angle_deg(normals[has], radial) < 10.0)
