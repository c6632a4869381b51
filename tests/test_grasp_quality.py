"""Analytic grasp quality (friction cones, wrench hull, force closure, Ferrari-Canny epsilon)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tactile_envs.sim.grasp_quality import (
    contact_wrenches,
    ferrari_canny,
    friction_cone_edges,
)

# a cube of half-size A touched at its six face centres, inward normals
A = 0.05
CUBE_N = np.vstack([np.eye(3), -np.eye(3)])
CUBE_P = -A * CUBE_N


def _random_grasp(rng, n):
    """n contacts on a sphere of radius 4 cm about the origin, inward normals."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return 0.04 * d, -d


def test_friction_cone_edges_have_unit_normal_part_and_mu_tangent():
    n = np.array([[0.0, 0.0, 2.0], [1.0, 1.0, 0.0]])
    e = friction_cone_edges(n, [0.5, 0.3], 6)
    unit = n / np.linalg.norm(n, axis=1, keepdims=True)
    for i, mu in enumerate((0.5, 0.3)):
        np.testing.assert_allclose(e[i] @ unit[i], 1.0)
        tang = e[i] - unit[i]
        np.testing.assert_allclose(np.linalg.norm(tang, axis=1), mu)
        np.testing.assert_allclose(tang.sum(axis=0), 0.0, atol=1e-12)  # evenly spread round
    w = contact_wrenches([[0.1, 0.0, 0.0]], [[-1.0, 0.0, 0.0]], 0.0, np.zeros(3), 0.1, 4)
    np.testing.assert_allclose(w, [[-1, 0, 0, 0, 0, 0]] * 4, atol=1e-12)  # through the centre


def test_frictionless_contacts_never_close_with_fewer_than_seven():
    rng = np.random.default_rng(0)
    for n in range(1, 7):
        for _ in range(20):
            p, nrm = _random_grasp(rng, n)
            q = ferrari_canny(p, nrm, 0.0, np.zeros(3))
            assert not q.force_closure and q.epsilon == 0.0 and q.rank <= n - 1


def test_antipodal_grasp_with_friction_is_force_closure_and_without_is_not():
    p = np.array([[0.04, 0.0, 0.0], [-0.04, 0.0, 0.0]])
    nrm = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    # two point contacts cannot resist a torque about their common line: never closure
    assert not ferrari_canny(p, nrm, 0.8, np.zeros(3)).force_closure
    # three fingers round a sphere (120 deg apart, each pushing towards the centre) and a palm
    # contact: closure with friction, not without
    ang = np.radians([0.0, 120.0, 240.0])
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], axis=1)
    p3 = np.vstack([0.04 * ring, [[0.0, 0.0, 0.04]]])
    n3 = -p3 / 0.04
    good = ferrari_canny(p3, n3, 0.5, np.zeros(3))
    assert good.force_closure and good.epsilon > 0.01 and good.rank == 6
    assert not ferrari_canny(p3, n3, 0.0, np.zeros(3)).force_closure


def test_epsilon_is_invariant_to_moving_the_whole_grasp():
    rng = np.random.default_rng(1)
    p, nrm = _random_grasp(rng, 5)
    c = np.array([0.003, -0.002, 0.001])
    base = ferrari_canny(p, nrm, 0.7, c, torque_length=0.05, n_edges=32)
    assert base.force_closure
    for seed in range(3):
        rot = Rotation.random(random_state=seed).as_matrix()
        t = rng.normal(size=3)
        moved = ferrari_canny(
            p @ rot.T + t, nrm @ rot.T, 0.7, rot @ c + t, torque_length=0.05, n_edges=32
        )
        # the cone edges turn with the grasp only up to their phase about the normal, so compare
        # with many edges (the linearisation error shrinks as 1 - cos(pi / m))
        assert moved.force_closure
        assert moved.epsilon == pytest.approx(base.epsilon, rel=0.01)
    # the cube grasp: its edges are axis aligned in both frames for a 90 deg turn, so exactly equal
    rot = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    e0 = ferrari_canny(CUBE_P, CUBE_N, 0.5, np.zeros(3), torque_length=A, n_edges=4).epsilon
    e1 = ferrari_canny(
        CUBE_P @ rot.T + 1.0, CUBE_N @ rot.T, 0.5, np.ones(3), torque_length=A, n_edges=4
    ).epsilon
    assert e1 == pytest.approx(e0, rel=1e-9)


def test_epsilon_grows_with_friction():
    rng = np.random.default_rng(2)
    p, nrm = _random_grasp(rng, 4)
    eps = [ferrari_canny(p, nrm, mu, np.zeros(3)).epsilon for mu in (0.2, 0.4, 0.6, 0.8, 1.0)]
    assert all(b > a for a, b in zip(eps, eps[1:])), eps


@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0, 1.5])
def test_cube_face_centre_grasp_matches_the_hand_computed_epsilon(mu):
    # With L = A, a face-centre edge f = n + mu t at p = -A n has torque
    # (p x f) / A = -mu (n x t): mu times a unit axis. With 4 axis-aligned edges every axis gets
    # torque +-mu, so the pure-torque support function is mu * max_k |v_k|, smallest along
    # (1, 1, 1) / sqrt(3): mu / sqrt(3). Force-carrying directions have support >= 1 + ... (the
    # unit normal forces), so epsilon = mu / sqrt(3). With 8 edges the torques fill an octagon of
    # radius mu in each coordinate plane; along (1, 1, 1) / sqrt(3) the support is
    # mu * |(1, 1) / sqrt(3)| = mu * sqrt(2 / 3).
    q4 = ferrari_canny(CUBE_P, CUBE_N, mu, np.zeros(3), torque_length=A, n_edges=4)
    q8 = ferrari_canny(CUBE_P, CUBE_N, mu, np.zeros(3), torque_length=A, n_edges=8)
    assert q4.force_closure and q8.force_closure
    assert q4.epsilon == pytest.approx(mu / math.sqrt(3.0), rel=1e-9)
    assert q8.epsilon == pytest.approx(mu * math.sqrt(2.0 / 3.0), rel=1e-9)
    # the torque scaling is L: doubling L halves every torque, so the torque-limited epsilon halves
    q = ferrari_canny(CUBE_P, CUBE_N, mu, np.zeros(3), torque_length=2 * A, n_edges=4)
    assert q.epsilon == pytest.approx(0.5 * mu / math.sqrt(3.0), rel=1e-9)


def test_no_contacts_and_bad_inputs():
    q = ferrari_canny(np.zeros((0, 3)), np.zeros((0, 3)), 0.5, np.zeros(3))
    assert not q.force_closure and q.epsilon == 0.0 and q.n_contacts == 0
    with pytest.raises(ValueError, match=r"positions must have shape \(N, 3\)"):
        ferrari_canny(np.zeros((2, 2)), np.zeros((2, 3)), 0.5, np.zeros(3))
    with pytest.raises(ValueError, match="mu must be finite and >= 0"):
        ferrari_canny(CUBE_P, CUBE_N, -0.1, np.zeros(3))
    with pytest.raises(ValueError, match="6 numbers"):
        ferrari_canny(CUBE_P, CUBE_N, [0.5, 0.5], np.zeros(3))
    with pytest.raises(ValueError, match="non-zero"):
        ferrari_canny(CUBE_P, np.zeros((6, 3)), 0.5, np.zeros(3))
    with pytest.raises(ValueError, match="integer >= 3"):
        ferrari_canny(CUBE_P, CUBE_N, 0.5, np.zeros(3), n_edges=2)
    with pytest.raises(ValueError, match="torque_length must be a positive length"):
        ferrari_canny(CUBE_P, CUBE_N, 0.5, np.zeros(3), torque_length=0.0)
    with pytest.raises(ValueError, match="NaN"):
        ferrari_canny(CUBE_P, CUBE_N, 0.5, [np.nan, 0.0, 0.0])
