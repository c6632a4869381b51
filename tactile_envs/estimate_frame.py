"""Rendered frames that show the shape estimate beside the scene (``TactileExplorationEnv``).

``env.render()`` with ``render_mode="rgb_array"`` returns one RGB frame of the env's
``render_size = (W, H)``, two views side by side::

    +-------------------------+---------------------------+
    | scene                   | estimate, N contacts      |
    |                         | Chamfer 0.0123            |
    |  MuJoCo, render_camera, |   grey: the true object's |
    |  the contacts as red    |   outline; orange: the    |
    |  markers                |   estimated surface; red: |
    |                         |   the contacts            |
    +-------------------------+---------------------------+
      W // 2 columns            W - W // 2 columns

* Left, ``W // 2`` columns: the MuJoCo scene (robot, table, object) seen by the env's
  ``render_camera``, the contacts as small red spheres.
* Right, the other ``W - W // 2`` columns: the estimate, looked at along the same camera
  direction but centred on the region of interest and zoomed so that the region fills the panel:
  the true object's silhouette in grey (what the estimate should cover), the estimated surface
  (the GPIS zero level set, Eq. 3.9) shaded orange, the contacts as red dots (dimmer where they
  lie on the far side), and the region's box in thin lines; a caption names the contacts and the
  Chamfer distance (a fraction of the object's bounding-box diagonal).

The estimate is drawn in software (NumPy projection, Pillow polygons, back faces culled and the
rest painted far to near): no second OpenGL pass, a few milliseconds at the default 480 x 360
(the MuJoCo half is then rendered at half width, which roughly halves its cost). The grey
silhouette is computed once per episode and frame size. ``gymnasium.wrappers.RecordVideo`` turns
these frames into a video in which the estimate grows touch by touch.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["EstimateFrame", "camera_frame", "draw_estimate"]

BACKGROUND = (236, 239, 243)
GHOST = (184, 192, 205)
ESTIMATE = np.array([242.0, 140.0, 38.0])  # matplotlib's tab:orange
CONTACT = (214, 25, 25)
CONTACT_FAR = (150, 70, 70)
BOX = (150, 155, 165)
TEXT = (30, 30, 35)


def camera_frame(model: Any, data: Any, camera: str | int) -> tuple[np.ndarray, float]:
    """``(R, fovy)`` of a MuJoCo camera: ``R`` (3, 3) has the camera's right, up and forward
    (viewing) axes as rows (world coordinates), ``fovy`` is its vertical field of view (deg)."""
    import mujoco

    cid = camera
    if isinstance(camera, str):
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cid < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise ValueError(f"unknown camera {camera!r}; available: {names}")
    mat = np.asarray(data.cam_xmat[int(cid)], dtype=np.float64).reshape(3, 3)
    # MuJoCo cameras look along their -z axis, y up
    return np.stack([mat[:, 0], mat[:, 1], -mat[:, 2]]), float(model.cam_fovy[int(cid)])


class _View:
    """A pinhole camera with axes ``rot`` (rows: right, up, forward), aimed at the centre of
    ``points`` from as close as keeps them all inside ``fill`` of the image's half-sizes."""

    def __init__(
        self, rot: np.ndarray, fovy: float, points: np.ndarray, size: tuple, fill: float = 0.9
    ) -> None:
        w, h = size
        self.rot, self.size = rot, (int(w), int(h))
        self.f = 0.5 * h / np.tan(np.deg2rad(fovy) / 2.0)
        pts = np.asarray(points, dtype=np.float64)
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        local = (pts - centre) @ rot.T  # x right, y up, z forward
        # |f x / (d + z)| <= fill w / 2 (and the same for y, h): the nearest such distance d
        dist = (
            np.maximum(
                self.f * np.abs(local[:, 0]) / (0.5 * w * fill),
                self.f * np.abs(local[:, 1]) / (0.5 * h * fill),
            )
            - local[:, 2]
        )
        self.eye = centre - rot[2] * max(float(dist.max()), 1e-6)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (n, 2) and depths (n,) of world ``points`` (n, 3)."""
        cam = (np.asarray(points, dtype=np.float64) - self.eye) @ self.rot.T
        depth = np.maximum(cam[:, 2], 1e-9)
        w, h = self.size
        uv = np.stack(
            [0.5 * w + self.f * cam[:, 0] / depth, 0.5 * h - self.f * cam[:, 1] / depth], axis=1
        )
        return uv, depth

    def towards_eye(self, points: np.ndarray) -> np.ndarray:
        return self.eye - points


def _front_faces(
    view: _View, verts: np.ndarray, faces: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The faces turned towards the camera and their unit normals (back faces culled)."""
    centroids = verts[faces].mean(axis=1)
    front = np.einsum("ij,ij->i", normals, view.towards_eye(centroids)) > 0.0
    return faces[front], normals[front]


def _paint(draw: Any, view: _View, verts: np.ndarray, faces: np.ndarray, colours: list) -> None:
    """Fill the triangles ``faces`` of ``verts`` far to near (painter's algorithm)."""
    if len(faces) == 0:
        return
    uv, depth = view.project(verts)
    order = np.argsort(-depth[faces].mean(axis=1), kind="stable")
    polygons = uv[faces[order]].reshape(-1, 6).tolist()
    for xy, k in zip(polygons, order.tolist()):
        draw.polygon(xy, fill=colours[k], outline=colours[k])


def _face_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    tri = verts[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)


def draw_estimate(
    view: _View,
    verts: np.ndarray,
    faces: np.ndarray,
    vertex_normals: np.ndarray,
    contacts: np.ndarray,
    *,
    base: Any = None,
    caption: tuple[str, ...] = (),
) -> Any:
    """A Pillow image of the estimated surface (world ``verts``, ``faces``, outward
    ``vertex_normals``) and the ``contacts`` seen by ``view``, drawn over ``base`` (an image of
    ``view.size``, e.g. the true object's silhouette) or the plain background."""
    from PIL import Image, ImageDraw

    img = base.copy() if base is not None else Image.new("RGB", view.size, BACKGROUND)
    draw = ImageDraw.Draw(img)
    verts = np.asarray(verts, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(faces):
        normals = vertex_normals[faces].sum(axis=1)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-15)
        faces, normals = _front_faces(view, verts, faces, normals)
        # a light over the viewer's left shoulder
        light = -view.rot[2] + 0.45 * view.rot[1] - 0.3 * view.rot[0]
        light /= np.linalg.norm(light)
        shade = 0.25 + 0.75 * np.clip(normals @ light, 0.0, 1.0)
        rgb = np.clip(shade[:, None] * ESTIMATE[None, :], 0, 255).astype(np.uint8)
        _paint(draw, view, verts, faces, [tuple(c) for c in rgb.tolist()])
    contacts = np.asarray(contacts, dtype=np.float64).reshape(-1, 3)
    if len(contacts):
        uv, depth = view.project(contacts)
        far = depth > float(np.median(depth)) if len(contacts) > 2 else np.zeros(len(uv), bool)
        r = max(2.0, view.size[1] / 120.0)
        for (x, y), is_far in zip(uv.tolist(), far.tolist()):
            rr = 0.75 * r if is_far else r
            draw.ellipse((x - rr, y - rr, x + rr, y + rr), fill=CONTACT_FAR if is_far else CONTACT)
    for i, line in enumerate(caption):
        draw.text((6, 4 + 13 * i), line, fill=TEXT)
    return img


def _box_edges(lo: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    return [
        (corners[i], corners[j])
        for i in range(8)
        for j in range(i + 1, 8)
        if int(np.sum(corners[i] != corners[j])) == 1
    ]


class EstimateFrame:
    """Composes the two-view frames of ``TactileExplorationEnv`` (see the module docstring).

    Holds the true object's silhouette for the current episode and frame size (one entry).
    """

    def __init__(self) -> None:
        self._ghost_key: tuple | None = None
        self._ghost: Any = None

    def view(self, scene: Any, task: Any, size: tuple[int, int], camera: str | int) -> _View:
        """The estimate panel's camera: ``camera``'s direction, framing the region of interest."""
        rot, fovy = camera_frame(scene.model, scene.data, camera)
        corners = [c for edge in _box_edges(task.region.lo, task.region.hi) for c in edge]
        return _View(rot, fovy, np.array(corners), size)

    def _background(self, view: _View, task: Any, camera: str | int) -> Any:
        from PIL import Image, ImageDraw

        key = (id(task), task.obj.name, task.pose.tobytes(), camera, view.size, view.eye.tobytes())
        if self._ghost_key != key:
            from tactile_envs.exploration import transform_points

            img = Image.new("RGB", view.size, BACKGROUND)
            draw = ImageDraw.Draw(img)
            region = task.region
            for a, b in _box_edges(np.asarray(region.lo), np.asarray(region.hi)):
                (p, q), _ = view.project(np.stack([a, b]))
                draw.line((*p, *q), fill=BOX, width=1)
            mesh = task.obj.mesh
            verts = transform_points(mesh.vertices, task.pose)
            faces = np.asarray(mesh.faces, dtype=np.int64)
            faces, _ = _front_faces(view, verts, faces, _face_normals(verts, faces))
            _paint(draw, view, verts, faces, [GHOST] * len(faces))
            self._ghost_key, self._ghost = key, img
        return self._ghost

    def estimate_panel(
        self, scene: Any, task: Any, size: tuple[int, int], camera: str | int
    ) -> np.ndarray:
        """The right-hand view alone: an RGB uint8 array (height, width, 3) of ``size``."""
        view = self.view(scene, task, size, camera)
        est = task.estimator
        surface = est.surface
        chamfer = task.metrics.get("chamfer_norm", float("nan"))
        caption = (f"estimate, {est.n_touches} contacts", f"Chamfer {chamfer:.4f}")
        img = draw_estimate(
            view,
            est.surface_points,
            surface.faces,
            surface.normals,
            est.touches,
            base=self._background(view, task, camera),
            caption=caption,
        )
        return np.asarray(img, dtype=np.uint8)

    def render(
        self, scene: Any, task: Any, size: tuple[int, int], camera: str | int = "closeup"
    ) -> np.ndarray:
        """A frame of ``size = (W, H)``: the scene (left) beside the estimate (right)."""
        from PIL import Image, ImageDraw

        w, h = int(size[0]), int(size[1])
        if w < 2:
            return scene.render(w, h, camera=camera)
        left = scene.render(w // 2, h, camera=camera)
        label = Image.fromarray(left)
        ImageDraw.Draw(label).text((6, 4), "scene", fill=(250, 250, 250))
        right = self.estimate_panel(scene, task, (w - w // 2, h), camera)
        frame = np.concatenate([np.asarray(label), right], axis=1)
        frame[:, w // 2 - 1] = (90, 90, 95)  # a divider
        return np.ascontiguousarray(frame, dtype=np.uint8)
