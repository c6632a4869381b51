"""Pictures of shape estimates (matplotlib, headless): estimated surface beside the ground truth."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from tactile_envs.io import atomic_savefig

if TYPE_CHECKING:
    from tactile_envs.estimation import ShapeEstimator
    from tactile_envs.exploration import ExplorationTask

__all__ = [
    "atomic_savefig",
    "mesh_panel",
    "plot_error_curves",
    "plot_estimate",
    "save_episode_png",
    "save_reconstruction_png",
]


def _equal_axes(ax, pts: np.ndarray) -> None:
    from matplotlib.ticker import MaxNLocator

    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    # 3-4 ticks per axis: seen edge-on (the second view) more labels run into each other
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=3))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def plot_estimate(
    ax,
    estimator: ShapeEstimator,
    *,
    touches: bool = True,
    color: str = "tab:orange",
    view: tuple[float, float] = (20.0, -60.0),
    limits_from: np.ndarray | None = None,
) -> None:
    """Draw the estimated surface (Eq. 3.9) of ``estimator`` on a 3-D axis, contacts in red."""
    surf = estimator.surface
    pts = estimator.surface_points
    if not surf.is_empty and len(surf.faces):
        ax.plot_trisurf(
            pts[:, 0],
            pts[:, 1],
            pts[:, 2],
            triangles=surf.faces,
            color=color,
            alpha=0.85,
            linewidth=0.0,
            antialiased=True,
            shade=True,
        )
    if touches and estimator.n_touches:
        t = estimator.touches
        ax.scatter(t[:, 0], t[:, 1], t[:, 2], c="red", s=14, depthshade=False, label="contacts")
    ax.view_init(*view)
    ref = limits_from if limits_from is not None else (pts if len(pts) else estimator.touches)
    if len(ref):
        _equal_axes(ax, ref)


def save_reconstruction_png(
    path: str | os.PathLike,
    estimator: ShapeEstimator,
    reference_points: np.ndarray,
    *,
    title: str = "",
    views: Sequence[tuple[float, float]] = ((20.0, -60.0), (20.0, 120.0)),
    dpi: int = 110,
    contacts_label: str = "contact points",
) -> str:
    """Save a PNG: the ground-truth surface points, then the estimate from each of ``views``.

    A legend under the panels says what the red dots (``contacts_label``) and the surface are.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    ref = np.asarray(reference_points, dtype=np.float64)
    n = 1 + len(views)
    fig = plt.figure(figsize=(4.2 * n, 4.4))
    ax = fig.add_subplot(1, n, 1, projection="3d")
    ax.scatter(ref[:, 0], ref[:, 1], ref[:, 2], s=0.6, c=ref[:, 2], cmap="viridis")
    ax.set_title("ground truth")
    ax.view_init(*views[0])
    _equal_axes(ax, ref)
    for i, view in enumerate(views):
        ax = fig.add_subplot(1, n, i + 2, projection="3d")
        plot_estimate(ax, estimator, view=view, limits_from=ref)
        ax.set_title(f"estimate (view {i + 1})")
    if title:
        fig.suptitle(title)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Patch(color="tab:orange", label="estimated surface (GPIS zero level set)"),
        Line2D([], [], ls="", marker="o", color="red", label=contacts_label),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=2, frameon=False)
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    try:
        return atomic_savefig(fig, path, dpi=dpi)
    finally:
        plt.close(fig)


def save_episode_png(
    path: str | os.PathLike, task: ExplorationTask, *, policy: str | None = None
) -> str:
    """:func:`save_reconstruction_png` of an exploration episode, its counts in the title."""
    est = task.estimator
    who = f", policy {policy}" if policy else ""
    title = (
        f"{task.obj.name}{who}: {task.touches_taken} touches; Hausdorff "
        f"{task.metrics['hausdorff_norm']:.3f}, Chamfer {task.metrics['chamfer_norm']:.4f} "
        "(of the bounding-box diagonal)"
    )
    label = (
        f"{est.n_touches} contact points: {task.initial_contacts} initial + "
        f"{est.n_touches - task.initial_contacts} from the touches"
    )
    return save_reconstruction_png(
        path, est, task.reference.points, title=title, contacts_label=label
    )


def plot_error_curves(
    path: str | os.PathLike,
    curves: dict[str, np.ndarray],
    *,
    x: np.ndarray | None = None,
    ylabel: str = "error",
    title: str = "",
    dpi: int = 110,
) -> str:
    """Save mean +- std curves: ``curves[name]`` is (runs, steps); ``x`` the touch counts."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for name, values in curves.items():
        v = np.atleast_2d(np.asarray(values, dtype=np.float64))
        xs = np.arange(v.shape[1]) if x is None else np.asarray(x)
        m, s = np.nanmean(v, axis=0), np.nanstd(v, axis=0)
        ax.plot(xs, m, label=name)
        ax.fill_between(xs, m - s, m + s, alpha=0.2)
    ax.set_xlabel("touches")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    try:
        return atomic_savefig(fig, path, dpi=dpi)
    finally:
        plt.close(fig)


def mesh_panel(
    ax: Any,
    vertices: np.ndarray,
    faces: np.ndarray,
    colour: Sequence[float],
    *,
    half: float,
    elev: float,
    azim: float,
    x_offset: float = 0.0,
    cull_back_faces: bool = False,
    xticks: Sequence[float] = (-0.05, 0.0, 0.05),
    yticks: Sequence[float] = (-0.05, 0.0, 0.05),
) -> None:
    """Draw a triangle mesh on a 3-D matplotlib axis, Lambert-shaded by one light, in a cube of
    side ``2 half`` (metres) standing on z = 0 with unlabelled 5 cm grid ticks (a gallery panel).

    ``cull_back_faces`` drops the faces turned away from the view (matplotlib sorts faces, not
    pixels, so a concave mesh otherwise shows its inside through its front).
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    light = np.array([0.4, -0.5, 0.75])
    light /= np.linalg.norm(light)
    tri = np.asarray(vertices, dtype=float)[np.asarray(faces)]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    if cull_back_faces:
        el, az = np.radians(elev), np.radians(azim)
        eye = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        front = normal @ eye > 0.0
        tri, normal = tri[front], normal[front]
    shade = 0.35 + 0.65 * np.clip(normal @ light, 0.0, 1.0)
    rgb = np.clip(shade[:, None] * np.asarray(colour, dtype=float)[None, :], 0, 1)
    collection = Poly3DCollection(tri, linewidths=0.0, antialiased=False)
    collection.set_facecolor(rgb)
    collection.set_edgecolor(rgb)
    ax.add_collection3d(collection)
    ax.set_xlim(-half + x_offset, half + x_offset)
    ax.set_ylim(-half, half)
    ax.set_zlim(0.0, 2 * half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_xticks(list(xticks))
    ax.set_yticks(list(yticks))
    ax.set_zticks(np.arange(0.0, 0.151, 0.05))
    ax.set_xticklabels([])
    ax.set_yticklabels([])
    ax.set_zticklabels([])
