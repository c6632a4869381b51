"""Scene assembly: WAM + BarrettHand + table + object, composed with :mod:`dm_control.mjcf`.

The arm (``assets/wam7.xml``) is attached at the workcell's ``robot_mount`` site, the hand
(``assets/bhand.xml``) at the arm's ``flange`` site, the table (``assets/table.xml``) at
``table_mount``, and the object (a mesh from the object library)
at its pose on the table; dm_control prefixes every name with its model's name (``wam/j1``,
``wam/bhand/f3_tip``: the hand is attached inside the arm, ``object/visual``).

Object collision (the concave-object question)
    MuJoCo collides a ``mesh`` geom through its convex hull, which for a mug would put physics
    contacts on the hull across the handle opening and the cup mouth. MuJoCo 4 compiles a
    signed-distance octree for a mesh referenced by a ``type="sdf"`` geom and collides it natively
    (no plugin) against primitives and meshes without convexifying. With ``collision="auto"``
    (default) an object whose mesh fills its convex hull (volume ratio >= 0.995) collides as a
    convex mesh (exact and fastest), any other as an SDF geom. Limits: the SDF is an interpolated
    octree (on the mug its contacts lie within 0.3 mm of the true surface, but their force-weighted
    mean can sit up to ~3 mm along the surface from the ray point; tests/test_sim_touch.py) and its
    narrow phase is gradient descent from a few seeds, so it is slower (~0.1-0.5 ms per colliding
    pair per step) and meant for the fingertip's light touches, not for stacking. Every object also
    has a non-colliding visual mesh geom in geom group 1 (``object_geom_id``): rendering and
    :func:`mujoco.mj_rayMesh` (the ``ray`` touch mode) use its exact triangles.

Contacts: robot geoms have ``contype=1, conaffinity=2``, the workcell and object ``contype=2,
conaffinity=1``, so the robot touches the table and the object but not itself, and the fixed object
does not collide with the table.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
import trimesh
from dm_control import mjcf

from tactile_envs._paths import assets_dir
from tactile_envs.sim.model_gen import PAD_SHAPE

__all__ = [
    "DEFAULT_OBJECT_POSITION",
    "HOME_ARM_Q",
    "PADS",
    "SITE_ALIASES",
    "TABLE_TOP_Z",
    "TOUCH_HAND_Q",
    "Scene",
    "build_scene",
]

TABLE_TOP_Z = 0.70
#: Default object position (bottom centre, world frame): on the table in front of the shoulder,
#: chosen so that F3's tip reaches the object's top and all four sides (test_sim_kinematics.py).
DEFAULT_OBJECT_POSITION = np.array([0.50, 0.0, TABLE_TOP_Z])
#: A ready posture above the table (elbow up, hand pointing down).
HOME_ARM_Q = np.array([0.0, 0.6, 0.0, 2.0, 0.0, 0.55, 0.0])
#: Hand posture for touching ("hooked F3"): F3's proximal joint at 67.5 deg, so with the 1/3
#: distal coupling its distal link is at 90 deg to the palm normal and its rounded tip points across
#: the palm (+y of the hand) at 111 mm from the flange; F1 and F2 (spread 0) curl 1.2 rad towards F3
#: and pass on either side of it. The tip then leads everything else of the hand along +y_hand by
#: >= 10 mm, so a convex object can be touched anywhere its tangent plane is reachable, and the hand
#: stays within 10 mm below the tip when the palm points down (low side touches clear the table).
TOUCH_HAND_Q = {"spread": 0.0, "f1": 1.2, "f2": 1.2, "f3": 3 * np.pi / 8}
#: Short site names accepted by :meth:`Scene.site_id` and the IK.
SITE_ALIASES = {
    "fingertip": "wam/bhand/f3_tip",
    "f1_tip": "wam/bhand/f1_tip",
    "f2_tip": "wam/bhand/f2_tip",
    "f3_tip": "wam/bhand/f3_tip",
    "palm_centre": "wam/bhand/palm_centre",
    "flange": "wam/flange",
}
PADS = ("f1", "f2", "f3", "palm")

_ROBOT_CONTYPE, _ROBOT_CONAFFINITY = 1, 2
_ENV_CONTYPE, _ENV_CONAFFINITY = 2, 1


#: Colour of an object's visual mesh (RGBA).
OBJECT_RGBA = (0.93, 0.93, 0.95, 1.0)


def _as_mesh(obj: Any) -> tuple[trimesh.Trimesh, str]:
    """Accept a trimesh, a ShapeObject-like (has ``.mesh``), or an object-library name / path."""
    if isinstance(obj, str | os.PathLike):
        from tactile_envs.objects import make_object

        obj = make_object(obj)
    if isinstance(obj, trimesh.Trimesh):
        return obj, "object"
    mesh = getattr(obj, "mesh", None)
    if isinstance(mesh, trimesh.Trimesh):
        return mesh, str(getattr(obj, "name", "object"))
    raise TypeError(
        "obj must be a trimesh.Trimesh, an object with a .mesh trimesh (a ShapeObject) or an "
        "object "
        f"name/path for tactile_envs.objects.make_object, got {type(obj).__name__}"
    )


def _as_pose(object_pose: Any) -> np.ndarray:
    if object_pose is None:
        t = np.eye(4)
        t[:3, 3] = DEFAULT_OBJECT_POSITION
        return t
    a = np.asarray(object_pose, dtype=float)
    if a.shape == (3,):
        t = np.eye(4)
        t[:3, 3] = a
        a = t
    if a.shape != (4, 4):
        raise ValueError(
            "object_pose must be a position (3,) or a homogeneous transform (4, 4), "
            f"got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(
            "object_pose must hold finite numbers (a NaN or infinite yaw or position gives "
            f"this), got {a.tolist()}"
        )
    r = a[:3, :3]
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise ValueError("object_pose rotation block must be a proper rotation matrix")
    return a


def _is_convex(mesh: trimesh.Trimesh) -> bool:
    try:
        return float(mesh.volume) >= 0.995 * float(mesh.convex_hull.volume)
    except Exception:
        return False


class RendererOwner:
    """Mixin for scenes that render with a lazily created ``mujoco.Renderer`` in ``_renderer``.

    The renderer (an OpenGL context) is made on the first ``render`` call and released by
    :meth:`close`, or when the scene is garbage-collected.
    """

    _renderer: mujoco.Renderer | None

    def close(self) -> None:
        """Release the renderer (OpenGL context)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


@dataclass
class Scene(RendererOwner):
    """A compiled workcell. Build it with :func:`build_scene`.

    Attributes:
        mjcf_root: the composed dm_control MJCF model.
        model, data: the compiled MuJoCo model and its simulation state.
        kin_data: a second MjData used for kinematic queries (IK) so they never disturb ``data``.
        object_mesh: the object mesh in its resting frame; ``object_pose`` its (4, 4) world pose.
        object_geom_id: the object's visual mesh geom (exact triangles; rays hit it).
        object_collision_geom_id: the geom the physics collides with (convex mesh or SDF).
    """

    mjcf_root: mjcf.RootElement
    model: mujoco.MjModel
    data: mujoco.MjData
    kin_data: mujoco.MjData
    object_mesh: trimesh.Trimesh
    object_name: str
    object_pose: np.ndarray
    object_geom_id: int
    object_collision_geom_id: int
    object_body_id: int
    collision: str
    arm_qpos_adr: np.ndarray = field(init=False)
    arm_dof_adr: np.ndarray = field(init=False)
    arm_actuator_ids: np.ndarray = field(init=False)
    hand_actuator_ids: dict[str, int] = field(init=False)
    joint_range: np.ndarray = field(init=False)
    robot_geom_ids: np.ndarray = field(init=False)
    _pad_sensor_adr: dict[str, np.ndarray] = field(init=False)
    _strain_sensor_adr: np.ndarray = field(init=False)
    _strain_axis_sign: float = field(init=False, default=-1.0)
    _renderer: mujoco.Renderer | None = field(init=False, default=None)
    _markers: list[tuple[np.ndarray, float, np.ndarray]] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        m = self.model
        jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"wam/j{i}") for i in range(1, 8)]
        self.arm_qpos_adr = np.array([m.jnt_qposadr[j] for j in jids])
        self.arm_dof_adr = np.array([m.jnt_dofadr[j] for j in jids])
        self.joint_range = np.array([m.jnt_range[j] for j in jids])
        self.arm_actuator_ids = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"wam/a{i}") for i in range(1, 8)]
        )
        self.hand_actuator_ids = {
            k: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"wam/bhand/{k}")
            for k in TOUCH_HAND_Q
        }
        self._pad_sensor_adr = {}
        for pad in PADS:
            n = int(np.prod(PAD_SHAPE["palm" if pad == "palm" else "finger"]))
            ids = [
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"wam/bhand/{pad}_pad_{c:02d}")
                for c in range(n)
            ]
            self._pad_sensor_adr[pad] = np.array([m.sensor_adr[i] for i in ids])
        self._strain_sensor_adr = np.array(
            [
                m.sensor_adr[
                    mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"wam/bhand/f{k}_strain")
                ]
                for k in (1, 2, 3)
            ]
        )
        robot_bodies = {
            b
            for b in range(m.nbody)
            if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) is not None
            and mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b).startswith("wam/")
        }
        self.robot_geom_ids = np.array(
            [g for g in range(m.ngeom) if m.geom_bodyid[g] in robot_bodies], dtype=int
        )
        self.reset()

    # ------------------------------------------------------------------ names and state
    def site_id(self, site: str) -> int:
        """Id of a site from its full name (``wam/bhand/f3_tip``) or a :data:`SITE_ALIASES` key."""
        if not isinstance(site, str):
            raise TypeError(f"site must be a site name (str), got {type(site).__name__}")
        name = SITE_ALIASES.get(site, site)
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ValueError(
                f"unknown site {site!r}; use one of {sorted(SITE_ALIASES)} or a full site name"
            )
        return sid

    def geom_name(self, geom_id: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, int(geom_id)) or ""

    @property
    def arm_q(self) -> np.ndarray:
        """Current WAM joint angles (7,)."""
        return self.data.qpos[self.arm_qpos_adr].copy()

    def set_hand(self, posture: dict[str, float] | None = None, data: mujoco.MjData | None = None):
        """Put the hand in ``posture`` (spread, f1, f2, f3 proximal angles; couplings applied)."""
        d = self.data if data is None else data
        posture = dict(TOUCH_HAND_Q if posture is None else posture)
        unknown = set(posture) - set(TOUCH_HAND_Q)
        if unknown:
            raise ValueError(
                f"unknown hand joints {sorted(unknown)}; allowed: {sorted(TOUCH_HAND_Q)}"
            )
        m = self.model

        def _set(joint: str, value: float) -> None:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"wam/bhand/{joint}")
            d.qpos[m.jnt_qposadr[jid]] = value

        s = posture.get("spread", 0.0)
        _set("f1_spread", s)
        _set("f2_spread", s)
        for k in (1, 2, 3):
            a = posture.get(f"f{k}", 0.0)
            _set(f"f{k}_prox", a)
            _set(f"f{k}_dist", a / 3.0)
        for key, aid in self.hand_actuator_ids.items():
            d.ctrl[aid] = posture.get(key, 0.0)

    def reset(self, arm_q: np.ndarray | None = None, hand: dict[str, float] | None = None) -> None:
        """Reset to ``arm_q`` (default :data:`HOME_ARM_Q`) at rest, the hand in ``hand`` posture."""
        q = HOME_ARM_Q if arm_q is None else np.asarray(arm_q, dtype=float)
        if q.shape != (7,):
            raise ValueError(f"arm_q must have shape (7,), got {q.shape}")
        for d in (self.data, self.kin_data):
            mujoco.mj_resetData(self.model, d)
            d.qpos[self.arm_qpos_adr] = q
            d.ctrl[self.arm_actuator_ids] = q
            self.set_hand(hand, d)
            mujoco.mj_forward(self.model, d)

    # ------------------------------------------------------------------ sensors
    def pad_readings(self, data: mujoco.MjData | None = None) -> dict[str, np.ndarray]:
        """Normal force (N) on every tactile cell: ``{"f1"|"f2"|"f3"|"palm": (24,)}``."""
        d = self.data if data is None else data
        return {pad: d.sensordata[adr].copy() for pad, adr in self._pad_sensor_adr.items()}

    def strain_gauges(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """Torque (N m) about each distal joint axis (F1, F2, F3): the strain-gauge readings."""
        d = self.data if data is None else data
        # torque sensor: 3 values per site, in the site frame; the distal axis is the site's -y.
        return np.array([-d.sensordata[a + 1] for a in self._strain_sensor_adr])

    # ------------------------------------------------------------------ object helpers
    def object_to_world(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        return p @ self.object_pose[:3, :3].T + self.object_pose[:3, 3]

    def world_to_object(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        return (p - self.object_pose[:3, 3]) @ self.object_pose[:3, :3]

    def set_object_pose(self, pose: np.ndarray) -> None:
        """Move the (static) object to ``pose`` (a position (3,) or a (4, 4) transform) in place.

        Edits the compiled model's body pose, so no recompilation is needed (the exploration env
        randomises the object's yaw and position per episode this way).
        """
        t = _as_pose(pose)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(t[:3, :3]).ravel())
        self.model.body_pos[self.object_body_id] = t[:3, 3]
        self.model.body_quat[self.object_body_id] = quat
        self.object_pose = t
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_kinematics(self.model, self.kin_data)

    @property
    def object_centre(self) -> np.ndarray:
        """World position of the centre of the object's bounding box."""
        return self.object_to_world(self.object_mesh.bounds.mean(axis=0))

    # ------------------------------------------------------------------ rendering
    def set_markers(
        self,
        points: np.ndarray | None,
        radius: float = 0.004,
        rgba: tuple[float, float, float, float] = (0.9, 0.1, 0.1, 1.0),
    ) -> None:
        """Show small spheres at ``points`` (N, 3) in later renders (user geoms, no physics)."""
        self._markers = []
        if points is None:
            return
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(p)):
            raise ValueError("marker points must be finite")
        if radius <= 0:
            raise ValueError(f"marker radius must be > 0, got {radius}")
        c = np.asarray(rgba, dtype=np.float32)
        self._markers = [(x, float(radius), c) for x in p]

    def render(
        self,
        width: int = 640,
        height: int = 480,
        camera: str | int | mujoco.MjvCamera = "overview",
        show_pads: bool = False,
    ) -> np.ndarray:
        """Render ``data`` headless to an RGB uint8 array (height, width, 3)."""
        if not (0 < width <= self.model.vis.global_.offwidth):
            raise ValueError(f"width must be in 1..{self.model.vis.global_.offwidth}, got {width}")
        if not (0 < height <= self.model.vis.global_.offheight):
            raise ValueError(
                f"height must be in 1..{self.model.vis.global_.offheight}, got {height}"
            )
        if self._renderer is None or (self._renderer.width, self._renderer.height) != (
            width,
            height,
        ):
            if self._renderer is not None:
                self._renderer.close()
            self._renderer = mujoco.Renderer(self.model, height=height, width=width)
        opt = mujoco.MjvOption()
        if show_pads:
            opt.sitegroup[5] = 1
        if isinstance(camera, str):
            cid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            if cid < 0:
                names = [self.model.camera(i).name for i in range(self.model.ncam)]
                raise ValueError(f"unknown camera {camera!r}; available: {names}")
            camera = cid
        self._renderer.update_scene(self.data, camera=camera, scene_option=opt)
        scn = self._renderer.scene
        for pos, r, rgba in self._markers:
            if scn.ngeom >= scn.maxgeom:
                break
            mujoco.mjv_initGeom(
                scn.geoms[scn.ngeom],
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([r, r, r]),
                pos,
                np.eye(3).ravel(),
                rgba,
            )
            scn.ngeom += 1
        return self._renderer.render().copy()

    def __enter__(self) -> Scene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def add_visual_mesh(
    root: mjcf.RootElement, parent: Any, mesh: trimesh.Trimesh, mesh_name: str, **geom_attrs: Any
) -> None:
    """Add ``mesh`` to ``root``'s assets as ``mesh_name`` and a render-only geom ``"visual"`` of
    it to ``parent`` (no contacts, geom group 1, the objects' light grey); ``geom_attrs`` are
    further geom attributes (e.g. ``mass=0`` so that it adds no inertia)."""
    root.asset.add(
        "mesh",
        name=mesh_name,
        vertex=np.asarray(mesh.vertices, dtype=float).ravel(),
        face=np.asarray(mesh.faces, dtype=int).ravel(),
    )
    parent.add(
        "geom",
        name="visual",
        type="mesh",
        mesh=mesh_name,
        contype=0,
        conaffinity=0,
        group=1,
        rgba=OBJECT_RGBA,
        **geom_attrs,
    )


def _object_mjcf(mesh: trimesh.Trimesh, collision: str) -> mjcf.RootElement:
    root = mjcf.RootElement(model="object")
    add_visual_mesh(root, root.worldbody, mesh, "shape")
    root.worldbody.add(
        "geom",
        name="collision",
        type="sdf" if collision == "sdf" else "mesh",
        mesh="shape",
        contype=_ENV_CONTYPE,
        conaffinity=_ENV_CONAFFINITY,
        group=3,
        condim=3,
        friction=(0.8, 0.005, 0.0001),
        rgba=(0.4, 0.6, 0.9, 0.3),
    )
    return root


def build_scene(
    obj: Any = None,
    object_pose: Any = None,
    *,
    collision: str = "auto",
    timestep: float | None = None,
) -> Scene:
    """Compose the workcell with ``obj`` on the table and compile it.

    Args:
        obj: a ``trimesh.Trimesh`` in the object's resting frame (x, y centred, bottom at z = 0, +z
            up), a ShapeObject of :mod:`tactile_envs.objects` (anything with ``.mesh``), or a name
            or
            path for ``make_object``. ``None`` gives a 40 mm-radius icosphere resting on the table.
        object_pose: world pose of the object's resting frame: a position (3,) or a (4, 4)
            transform; default :data:`DEFAULT_OBJECT_POSITION` (on the table, upright).
        collision: ``"auto"`` (convex mesh if the mesh is convex, else SDF), ``"convex"`` or
            ``"sdf"``; see the module docstring.
        timestep: physics step (s); default 0.002 from ``assets/scene.xml``.
    """
    if collision not in ("auto", "convex", "sdf"):
        raise ValueError(f"collision must be 'auto', 'convex' or 'sdf', got {collision!r}")
    if obj is None:
        mesh = trimesh.creation.icosphere(subdivisions=4, radius=0.04)
        mesh.apply_translation([0.0, 0.0, 0.04])
        name = "sphere"
    else:
        mesh, name = _as_mesh(obj)
    if len(mesh.faces) == 0:
        raise ValueError("object mesh has no faces")
    pose = _as_pose(object_pose)
    if collision == "auto":
        collision = "convex" if _is_convex(mesh) else "sdf"

    adir = assets_dir()
    root = mjcf.from_path(str(adir / "scene.xml"))
    wam = mjcf.from_path(str(adir / "wam7.xml"))
    hand = mjcf.from_path(str(adir / "bhand.xml"))
    wam.find("site", "flange").attach(hand)
    root.find("site", "robot_mount").attach(wam)
    root.find("site", "table_mount").attach(mjcf.from_path(str(adir / "table.xml")))
    frame = root.worldbody.attach(_object_mjcf(mesh, collision))
    frame.pos = pose[:3, 3]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, pose[:3, :3].ravel())
    frame.quat = quat
    if timestep is not None:
        if not (0 < timestep <= 0.01):
            raise ValueError(f"timestep must be in (0, 0.01] s, got {timestep}")
        root.option.timestep = timestep

    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), assets=root.get_assets())
    data = mujoco.MjData(model)
    kin = mujoco.MjData(model)
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "object/visual")
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "object/collision")
    return Scene(
        mjcf_root=root,
        model=model,
        data=data,
        kin_data=kin,
        object_mesh=mesh,
        object_name=name,
        object_pose=pose,
        object_geom_id=gid,
        object_collision_geom_id=cid,
        object_body_id=int(model.geom_bodyid[gid]),
        collision=collision,
    )
