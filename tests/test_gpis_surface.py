"""Estimated surface (Eq. 3.9) and surface variation (Eq. 3.15-3.18)."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_envs.gpis import (
    GPISPosterior,
    Region,
    RegularGrid,
    SquaredExponentialKernel,
    estimate_surface,
    hausdorff,
    surface_variation,
)

GRID = RegularGrid([-1, -1, -1], [1, 1, 1], 41)


def fibonacci_sphere(n, r=0.6):
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    th = np.pi * (1 + 5**0.5) * i
    return r * np.c_[np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)]


def test_sphere_from_30_touches_within_5_percent_of_diameter():
    post = GPISPosterior(SquaredExponentialKernel(1.0, 0.25, 0.05), GRID)  # default anchors, prior
    post.add_surface_points(fibonacci_sphere(30))
    surf = estimate_surface(post)
    reference = fibonacci_sphere(5000)
    assert not surf.is_empty
    assert hausdorff(reference, surf.vertices) < 0.05 * 1.2
    # Outward normals: along the radius for a sphere centred at the origin.
    radial = surf.vertices / np.linalg.norm(surf.vertices, axis=1)[:, None]
    assert np.min(np.sum(surf.normals * radial, axis=1)) > 0.9
    np.testing.assert_allclose(np.linalg.norm(surf.normals, axis=1), 1.0, atol=1e-12)
    assert surf.faces.shape[1] == 3 and surf.faces.max() < surf.n_points


def test_field_input_gives_same_vertices_and_outward_normals():
    post = GPISPosterior(SquaredExponentialKernel(), GRID)
    post.add_surface_points(fibonacci_sphere(30))
    a = estimate_surface(post)
    b = estimate_surface(
        post.mean_grid(),
        GRID,
        interior_points=post.interior_points,
        contact_points=post.contact_points,
    )
    np.testing.assert_allclose(a.vertices, b.vertices)
    assert np.mean(np.sum(a.normals * b.normals, axis=1)) > 0.99


def test_no_zero_crossing_gives_empty_surface():
    empty = estimate_surface(np.ones(GRID.shape), GRID)
    assert empty.is_empty and empty.vertices.shape == (0, 3) and empty.faces.shape == (0, 3)
    post = GPISPosterior(SquaredExponentialKernel(), GRID, prior_mean=0.0, anchors=None)
    assert estimate_surface(post).is_empty  # mean identically 0: no crossing


def two_blob_field():
    p = GRID.points
    main = np.linalg.norm(p, axis=1) - 0.5
    blob = np.linalg.norm(p - 0.8, axis=1) - 0.12
    return np.minimum(main, blob).reshape(GRID.shape)


def test_keep_modes_drop_or_keep_the_far_piece():
    field = two_blob_field()
    centre = np.zeros((1, 3))
    full = estimate_surface(field, GRID, keep="all")
    kept = estimate_surface(field, GRID, keep="enclosing", interior_points=centre)
    assert np.linalg.norm(full.vertices - 0.8, axis=1).min() < 0.2
    assert np.linalg.norm(kept.vertices - 0.8, axis=1).min() > 0.5
    assert kept.n_points < full.n_points
    largest = estimate_surface(field, GRID, keep="largest")
    np.testing.assert_allclose(largest.vertices, kept.vertices)
    touch_on_blob = np.array([[0.8, 0.8, 0.8 + 0.12]])
    sup = estimate_surface(
        field, GRID, keep="supported", interior_points=centre, contact_points=touch_on_blob
    )
    assert sup.n_points == full.n_points
    sup_none = estimate_surface(
        field, GRID, keep="supported", interior_points=centre, contact_points=np.zeros((0, 3))
    )
    assert sup_none.n_points == kept.n_points


def test_to_world_and_subsample():
    region = Region([0.0, 0.0, 0.0], [0.2, 0.2, 0.2])
    post = GPISPosterior.for_region(region, 21)
    post.add_surface_points(fibonacci_sphere(20))
    surf = estimate_surface(post)
    world = surf.to_world(region)
    np.testing.assert_allclose(world.vertices, surf.vertices / 10 + 0.1)
    idx = surf.subsample(50)
    assert len(idx) == 50 and len(np.unique(idx)) == 50
    idx2 = surf.subsample(50, np.random.default_rng(0))
    np.testing.assert_array_equal(idx2, surf.subsample(50, np.random.default_rng(0)))


def test_bad_arguments():
    with pytest.raises(ValueError, match="keep"):
        estimate_surface(np.ones(GRID.shape), GRID, keep="some")
    with pytest.raises(ValueError, match="shape"):
        estimate_surface(np.ones((3, 3, 3)), GRID)
    with pytest.raises(ValueError, match="k=20"):
        surface_variation(np.zeros((10, 3)), 20)


def cube_surface(n=21):
    g = np.linspace(-0.5, 0.5, n)
    a, b = (m.ravel() for m in np.meshgrid(g, g, indexing="ij"))
    h = np.full_like(a, 0.5)
    faces = [np.c_[a, b, s * h] for s in (1, -1)] + [np.c_[a, s * h, b] for s in (1, -1)]
    faces += [np.c_[s * h, a, b] for s in (1, -1)]
    return np.unique(np.round(np.vstack(faces), 12), axis=0)


def test_surface_variation_zero_on_plane_high_at_cube_corner():
    rng = np.random.default_rng(0)
    plane = np.c_[rng.uniform(-1, 1, (400, 2)), np.zeros(400)]
    gamma, normals = surface_variation(plane, 16, return_normals=True)
    assert gamma.max() < 1e-12
    np.testing.assert_allclose(np.abs(normals[:, 2]), 1.0, atol=1e-9)
    cube = cube_surface()
    g = surface_variation(cube, 16)
    corner = np.argmin(np.linalg.norm(cube - 0.5, axis=1))
    edge = np.argmin(np.linalg.norm(cube - [0.0, 0.5, 0.5], axis=1))
    face = np.argmin(np.linalg.norm(cube - [0.0, 0.0, 0.5], axis=1))
    # Measured: corner 0.61, edge 0.94, face 0 (Eq. 3.15 centres on x_o itself).
    assert g[face] < 1e-12
    assert g[corner] > 0.5 and g[edge] > 0.5
    gc = surface_variation(cube, 16, centre="centroid")
    assert gc[face] < 1e-12 and gc[corner] > 0.3


def test_surface_variation_with_query_points_matches_loop():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(200, 3))
    q = pts[:10] + 0.01
    gamma = surface_variation(pts, 8, query_points=q)
    for i in range(10):
        idx = np.argsort(np.linalg.norm(pts - q[i], axis=1))[:8]
        d = pts[idx] - q[i]
        lam = np.linalg.eigvalsh(d.T @ d / 8)
        assert gamma[i] == pytest.approx(3 * lam[0] / lam.sum(), rel=1e-10)


def test_normals_are_computed_for_the_vertices_asked_for_and_frozen_with_the_surface():
    """A posterior's surface computes its analytic normals lazily: ``normals_at(idx)`` equals
    rows of the full array, is the normalised gradient of the mean that was extracted, and a
    later touch does not change the normals of a surface taken before it."""
    post = GPISPosterior(SquaredExponentialKernel(1.0, 0.25, 0.05), GRID)
    post.add_surface_points(fibonacci_sphere(20))
    surf = estimate_surface(post)
    idx = np.array([5, 0, len(surf) - 1, 17])
    grad = post.predict_gradient(surf.vertices[idx])
    expected = grad / np.linalg.norm(grad, axis=1)[:, None]
    np.testing.assert_allclose(surf.normals_at(idx), expected, rtol=0, atol=1e-12)
    post.add_surface_points(np.array([[0.0, 0.0, 0.9]]))  # moves the mean near the top
    post.mean_grid()
    full = surf.normals  # computed now, from the mean at extraction
    np.testing.assert_allclose(full[idx], expected, rtol=0, atol=1e-12)
    moved = post.predict_gradient(surf.vertices)
    moved /= np.linalg.norm(moved, axis=1)[:, None]
    assert np.max(np.abs(moved - full)) > 1e-3  # the new touch did change the mean's gradient
    world = surf.to_world(Region([0, 0, 0], [2, 2, 2]))
    np.testing.assert_array_equal(world.normals, full)
    import pickle

    again = pickle.loads(pickle.dumps(estimate_surface(post)))
    np.testing.assert_allclose(again.normals, estimate_surface(post).normals, atol=1e-12)
