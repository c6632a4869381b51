"""Training shapes of the learned prior: signed distances of suite objects in the region's frame.

The GPIS works in the normalised coordinates of the region of interest (the object's bounding box
on the table plus a margin, :class:`~tactile_envs.gpis.Region`): the longest side spans 2 units
and the box is centred at 0. A learned prior must therefore know shapes *as the estimator sees
them*: placed as an episode places them (a yaw about the vertical), boxed with the episode's
margin, and scaled by the region. :func:`region_frame_sdf` produces exactly that: the object's
signed distance, in normalised units (world distance times ``region.scale``), on a regular
``B^3`` lattice over the cube ``[-1, 1]^3``.

Yaw augmentation: every object is sampled at several yaws (drawn per object from a generator
seeded by its id, so a dataset is a function of its arguments).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..gpis.region import Region
from ..objects.shape import ShapeObject

__all__ = ["lattice_axis", "lattice_points", "object_yaws", "region_frame_sdf"]


def lattice_axis(resolution: int) -> np.ndarray:
    """The ``resolution`` node coordinates of the basis lattice along one axis: ``[-1, 1]``."""
    return np.linspace(-1.0, 1.0, int(resolution))


def lattice_points(resolution: int) -> np.ndarray:
    """All ``resolution^3`` lattice nodes, (B^3, 3), x slowest (C order of a (B, B, B) array)."""
    a = lattice_axis(resolution)
    g = np.stack(np.meshgrid(a, a, a, indexing="ij"), axis=-1)
    return g.reshape(-1, 3)


def _yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def region_frame_sdf(
    obj: ShapeObject, yaw: float, margin: float, resolution: int
) -> tuple[np.ndarray, Region]:
    """The object's signed distance on the ``resolution^3`` lattice of the region's frame.

    The object is turned by ``yaw`` about the vertical (the episode's placement; translation does
    not change the region's frame), its region is the bounding box of the turned mesh plus
    ``margin`` times its largest extent (as :class:`~tactile_envs.exploration.ExplorationTask`
    builds it), and the returned values are ``signed_distance * region.scale`` (< 0 inside), a
    float32 array of shape (B, B, B), together with that region (world frame of the turned
    object).
    """
    rot = _yaw_matrix(float(yaw))
    verts = np.asarray(obj.mesh.vertices, dtype=np.float64) @ rot.T
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    pad = float(margin) * float(np.max(hi - lo))
    region = Region(lo - pad, hi + pad)
    world = region.to_world(lattice_points(resolution))
    local = world @ rot  # back into the object's resting frame (rot^-1 = rot^T)
    sdf = np.asarray(obj.signed_distance(local), dtype=np.float64) * region.scale
    return sdf.reshape((resolution,) * 3).astype(np.float32), region


def object_yaws(object_id: int, n_yaws: int, seed: int = 0) -> np.ndarray:
    """``n_yaws`` yaws (rad) in [0, 2 pi) for object ``object_id``: stratified, randomly offset."""
    rng = np.random.default_rng([0x9A15, int(seed), int(object_id)])
    return (rng.uniform(0.0, 1.0) + np.arange(n_yaws)) * (2.0 * np.pi / n_yaws)


def sample_objects(
    objects: Sequence[ShapeObject],
    ids: Sequence[int],
    *,
    n_yaws: int,
    margin: float,
    resolution: int,
    seed: int = 0,
) -> np.ndarray:
    """Stacked lattices of several objects, ``n_yaws`` each: (len(objects) * n_yaws, B^3)."""
    out = []
    for obj, i in zip(objects, ids, strict=True):
        for yaw in object_yaws(i, n_yaws, seed):
            out.append(region_frame_sdf(obj, yaw, margin, resolution)[0].reshape(-1))
    return np.stack(out)
