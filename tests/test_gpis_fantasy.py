"""Batched fantasy posteriors (fantasy_predict) against a direct solve and against copy + add."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_envs.gpis import (
    GPISPosterior,
    RegularGrid,
    SquaredExponentialKernel,
    fantasy_predict,
)

KERNEL = SquaredExponentialKernel(1.0, 0.25, 0.05)
GRID = RegularGrid((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0), 10)


def sphere_points(rng, n, r=0.6):
    d = rng.normal(size=(n, 3))
    return r * d / np.linalg.norm(d, axis=1)[:, None]


def touch_block(rng):
    """A contact (y = 0) plus one free-space point (y = +1) outside it, as the env queues them."""
    p = sphere_points(rng, 1)[0]
    pts = np.stack([p, 1.6 * p])
    return pts, np.array([0.0, 1.0]), np.full(2, KERNEL.noise_var), np.zeros(2, np.int8)


def posterior(prior_mean, rng, n_touches=8) -> GPISPosterior:
    post = GPISPosterior(KERNEL, GRID, prior_mean=prior_mean)
    post.add_surface_points(sphere_points(rng, n_touches))
    return post


def direct_mean(post: GPISPosterior, block, q: np.ndarray) -> np.ndarray:
    """Eq. (3.7) by np.linalg.solve on all observations (zero prior mean, value rows only)."""
    x0, y0 = post.observations
    x = np.concatenate([x0, block[0]])
    y = np.concatenate([y0, block[1]])
    noise = np.concatenate([post.noise_variances + post.jitter, block[2]])
    k = KERNEL(x) + np.diag(noise)
    return KERNEL(q, x) @ np.linalg.solve(k, y)


def test_fantasy_mean_and_gradient_match_a_direct_solve_per_block() -> None:
    rng = np.random.default_rng(0)
    post = posterior(0.0, rng)
    blocks = [touch_block(rng) for _ in range(5)]
    q = rng.uniform(-0.9, 0.9, (40, 3))
    mean, grad = fantasy_predict(post, blocks, q)
    assert mean.shape == (5, 40) and grad.shape == (5, 40, 3)
    h = 1e-5
    for b, block in enumerate(blocks):
        np.testing.assert_allclose(mean[b], direct_mean(post, block, q), atol=1e-9)
        for c in range(3):
            e = np.zeros(3)
            e[c] = h
            fd = (direct_mean(post, block, q + e) - direct_mean(post, block, q - e)) / (2 * h)
            np.testing.assert_allclose(grad[b, :, c], fd, atol=1e-5)
    # the blocks really differ, and an empty block is the current posterior
    assert np.ptp(mean[:, 0]) > 1e-3
    empty = (np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, np.int8))
    m0, _ = fantasy_predict(post, [empty], q, gradient=False)
    np.testing.assert_allclose(m0[0], post.predict(q, return_var=False), atol=1e-12)


def test_fantasy_equals_copy_add_predict_with_sphere_refits_and_normals() -> None:
    rng = np.random.default_rng(1)
    post = posterior("sphere", rng)
    post.add_surface_normals(sphere_points(rng, 2), sphere_points(rng, 2))

    def contact(r):
        p = sphere_points(rng, 1, r)

        def add(target: GPISPosterior) -> None:
            target.add_surface_point(p[0])
            target.add_exterior_points(1.5 * p)

        return add

    p_normal = sphere_points(rng, 1)

    def contact_with_normal(target: GPISPosterior) -> None:
        target.add_surface_normals(p_normal, p_normal, normal_noise_var=0.02)
        target.add_exterior_points(1.5 * p_normal)

    # touches off the fitted sphere refit it, one on it does not
    updates = [contact(0.85), contact(0.6), contact(0.4), contact_with_normal]
    blocks = []
    for add in updates:
        view = post.queue_view()
        add(view)
        blocks.append(view.pending_observations())
    q = rng.uniform(-0.9, 0.9, (30, 3))
    mean, grad = fantasy_predict(post, blocks, q)
    refits = 0
    for b, add in enumerate(updates):
        after = post.copy()
        add(after)
        refits += after.prior_mean != post.prior_mean
        np.testing.assert_allclose(mean[b], after.predict(q, return_var=False), atol=1e-10)
        np.testing.assert_allclose(grad[b], after.predict_gradient(q), atol=1e-9)
    assert refits >= 2  # the refit path was exercised
    # refit=False keeps the prior: then it differs where a refit happened
    kept, _ = fantasy_predict(post, blocks, q, refit=False)
    assert np.abs(kept - mean).max() > 1e-6


def test_queue_view_shares_state_and_refuses_queries() -> None:
    rng = np.random.default_rng(2)
    post = posterior("sphere", rng)
    before = post.mean_grid()
    view = post.queue_view()
    view.add_surface_point(np.array([0.1, 0.2, 0.55]))
    pts, vals, noise, kinds = view.pending_observations()
    assert pts.shape == (1, 3) and vals.tolist() == [0.0] and kinds.tolist() == [0]
    with pytest.raises(RuntimeError, match="queue_view"):
        view.mean_grid()
    np.testing.assert_array_equal(post.mean_grid(), before)
    assert post.n_observations == view.n_observations - 1


def test_fantasy_rejects_bad_blocks() -> None:
    rng = np.random.default_rng(3)
    post = posterior(0.0, rng)
    with pytest.raises(TypeError, match="GPISPosterior"):
        fantasy_predict("posterior", [], np.zeros((1, 3)))
    bad = (np.zeros((2, 3)), np.zeros(3), np.zeros(2), np.zeros(2, np.int8))
    with pytest.raises(ValueError, match="block 0"):
        fantasy_predict(post, [bad], np.zeros((1, 3)))


def test_marching_cubes_normals_keep_the_vertices_and_point_outward() -> None:
    from tactile_envs.gpis import estimate_surface

    rng = np.random.default_rng(4)
    post = posterior("sphere", rng, n_touches=12)
    grad = estimate_surface(post)
    mc = estimate_surface(post, normals="marching_cubes")
    np.testing.assert_array_equal(mc.vertices, grad.vertices)
    np.testing.assert_allclose(np.linalg.norm(mc.normals, axis=1), 1.0)
    assert np.mean(np.einsum("ij,ij->i", mc.normals, grad.normals)) > 0.9  # both outward
    with pytest.raises(ValueError, match="normals must be"):
        estimate_surface(post, normals="sobel")


def test_fantasy_equals_the_update_under_the_learned_prior_mean() -> None:
    """With ``prior_mean="learned"`` each block refits the learned shape mean (not a sphere):
    the fantasised mean and gradient equal those of the episode's own copy after the touch."""
    import gymnasium as gym

    import tactile_envs  # noqa: F401

    env = gym.make("TactileExploration-v1", object="suite:8001", R=16, K=16, prior_mean="learned")
    env.reset(seed=0)
    for k in (0, 5, 9):
        env.step(k)
    task, base = env.unwrapped.task, env.unwrapped
    blocks, afters = [], []
    for k in range(0, 16, 3):
        line = task.line_for_candidate(k)
        queued = task.copy(queue_only=True)
        queued.apply(line, base.simulate_touch(line))
        blocks.append(queued.estimator.posterior.pending_observations())
        after = task.copy()
        after.apply(line, base.simulate_touch(line))
        afters.append(after.estimator.posterior)
    q = np.random.default_rng(0).uniform(-0.8, 0.8, (20, 3))
    mean, grad = fantasy_predict(task.estimator.posterior, blocks, q)
    for b, after in enumerate(afters):
        np.testing.assert_allclose(mean[b], after.predict(q, return_var=False), atol=1e-8)
        np.testing.assert_allclose(grad[b], after.predict_gradient(q), atol=1e-7)
    assert np.ptp(mean[:, 0]) > 1e-4  # the touches differ
    env.close()
