"""Mug collision primitives: they follow every family's profile and handle, rest still, and tip
onto the table rather than through it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from _family_mugs import first_family_mug

from tactile_envs.objects import make_object
from tactile_envs.objects import mug_families as F
from tactile_envs.sim.grasp_scene import build_grasp_scene
from tactile_envs.sim.scene import TABLE_TOP_Z

COARSE = {"spacing": 0.002, "max_faces": None, "n_points": 200}


# every profile, every handle shape
CASES = [
    ("cylinder", "square"),
    ("tapered_wide_top", "ring"),
    ("tapered_wide_bottom", "D"),
    ("barrel", "C"),
    ("rounded_square", "ring"),
]


@pytest.fixture(scope="module")
def scenes():
    out = {}
    for profile, handle in CASES:
        mug = F.make_family_mug(
            F.family_mug_parameters(first_family_mug(profile, handle)), **COARSE
        )
        out[(profile, handle)] = (mug, build_grasp_scene(mug))
    out[("thesis", "C")] = (m := make_object("mug_black", **COARSE), build_grasp_scene(m))
    yield out
    for _, sc in out.values():
        sc.close()


def _geoms(scene, part):
    return [g for g, p in scene.part_of_geom.items() if p == part]


def _placed(sc, yaw: float):
    """Reset ``sc``, place its mug at ``yaw`` and return the mug's pose ``(p, r)``."""
    mujoco.mj_resetData(sc.model, sc.data)
    sc.place_object(yaw)
    mujoco.mj_forward(sc.model, sc.data)
    return sc.object_pose()


@pytest.mark.parametrize("case", [*CASES, ("thesis", "C")])
def test_mug_left_alone_rests_still_on_its_foot(scenes, case) -> None:
    mug, sc = scenes[case]
    m, d = sc.model, sc.data
    p0, _ = _placed(sc, 0.7)
    for _ in range(int(round(1.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    p1, r1 = sc.object_pose()
    tilt = np.degrees(np.arccos(np.clip(r1[2, 2], -1.0, 1.0)))
    assert np.linalg.norm(p1 - p0) < 1e-3 and tilt < 1.0
    # only the foot touches the table: 4 contacts, none from the wall or handle
    foot = set(_geoms(sc, "bottom"))
    mug_contacts = [
        k
        for k in range(d.ncon)
        if int(d.contact.geom1[k]) in sc.part_of_geom or int(d.contact.geom2[k]) in sc.part_of_geom
    ]
    assert len(mug_contacts) == 4
    assert all({int(d.contact.geom1[k]), int(d.contact.geom2[k])} & foot for k in mug_contacts)


@pytest.mark.parametrize("case", CASES)
def test_wall_boxes_lie_on_the_outer_surface_and_capsules_in_the_handle(scenes, case) -> None:
    mug, sc = scenes[case]
    m, d = sc.model, sc.data
    p, r = _placed(sc, 0.0)
    faces = []
    for g in _geoms(sc, "wall"):
        axes = d.geom_xmat[g].reshape(3, 3)
        faces.append(d.geom_xpos[g] + axes[:, 1] * m.geom_size[g, 1])  # outer face centre
    local = (np.asarray(faces) - p) @ r
    # on the true outer wall within 0.7 mm (chord sagitta and the lift off the sole), away from
    # the handle's blend into the wall
    to_handle = np.linalg.norm(local[:, None] - mug.handle_curve[None], axis=2).min(axis=1)
    clear = to_handle > mug.handle_radius + 0.01
    assert clear.sum() >= len(local) - 4
    assert np.abs(mug.signed_distance(local[clear])).max() < 7e-4
    assert local[:, 2].min() > 0 and local[:, 2].max() < mug.dims[2]
    ends = []
    for g in _geoms(sc, "handle"):
        axes = d.geom_xmat[g].reshape(3, 3)
        half = m.geom_size[g, 1]
        ends += [d.geom_xpos[g] + axes[:, 2] * half, d.geom_xpos[g] - axes[:, 2] * half]
        assert m.geom_size[g, 0] == pytest.approx(mug.handle_radius)
    ends = (np.asarray(ends) - p) @ r
    assert mug.signed_distance(ends).max() < 0  # every capsule end inside the solid
    reach = ends[:, 0].max() - mug.body_center[0]
    assert reach == pytest.approx(mug.handle_reach - mug.handle_radius, abs=1.5e-3)
    if mug.profile in ("tapered_wide_bottom", "tapered_wide_top"):
        assert len(_geoms(sc, "wall")) == 24  # a straight taper: one band of tilted boxes
    if mug.profile == "barrel":
        assert len(_geoms(sc, "wall")) >= 72  # a curved profile: several bands


def test_a_mug_on_its_side_rests_on_wall_and_handle(scenes) -> None:
    mug, sc = scenes[("barrel", "C")]
    m, d = sc.model, sc.data
    mujoco.mj_resetData(m, d)
    a = sc.object_qpos_adr
    radius = max(mug.body_radii)
    d.qpos[a : a + 3] = sc.rest_position + [0.0, 0.0, radius + 0.01]
    d.qpos[a + 3 : a + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]  # on its side
    for _ in range(int(round(1.5 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    touching = {
        sc.part_of_geom.get(int(g))
        for k in range(d.ncon)
        for g in (d.contact.geom1[k], d.contact.geom2[k])
    }
    assert touching & {"wall", "handle"}
    # the body axis stays above the table top by about the body radius
    assert sc.object_centre()[2] - TABLE_TOP_Z > 0.6 * min(mug.body_radii)
