"""Exploration episodes as a Rerun recording (``.rrd``), to open with ``rerun FILE.rrd``.

Needs the optional ``rerun-sdk`` (``pip install 'tactile-envs[viz]'``);
:func:`require_rerun` raises a one-line ``ImportError`` naming that extra when it is missing.
``tactile-explore --rerun FILE.rrd`` uses :class:`EpisodeRecorder`: one recording, one episode
per policy, on the timeline ``touch`` (a sequence: the touches the policy has taken, 0 = after the
initial touches). World coordinates in metres, z up. Entities:

===============================  ===========  ==================================================
entity                           archetype    content
===============================  ===========  ==================================================
``/POLICY/object``               Mesh3D       the true object (static)
``/POLICY/estimate``             Mesh3D       the estimated surface (GPIS zero level set) now
``/POLICY/contacts``             Points3D     every contact so far; the latest one larger
``/POLICY/candidates``           Points3D     the next decision's candidates, coloured by the
                                              policy's score (viridis: yellow = high; grey: a
                                              padding candidate), the score as ``score``
``/POLICY/arm/GEOM``             Mesh3D +     physics touches only: the WAM and hand geoms
                                 Transform3D  where the touch left them (ray touches move no
                                              arm, so none is logged)
``/metrics/METRIC/POLICY``       Scalars      the env's metrics (``chamfer_norm``, ...) and
                                              the reward; one plot per metric, a line per policy
===============================  ===========  ==================================================

The candidates' score (:func:`candidate_scores`): a policy's own ``candidate_scores(obs)`` when
it has one; else what the built-in policies maximise (the multi-fidelity objective ``T``, the MI
gain, the posterior variance) or a learned policy's logits; else (random touches, the look-ahead
oracle) the posterior variance, the candidate feature column ``variance``.

The file is written beside its target under a temporary name and renamed over it by
:meth:`EpisodeRecorder.close`: a failed run never leaves a partial ``.rrd``.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = [
    "RERUN_INSTALL_HINT",
    "EpisodeRecorder",
    "candidate_scores",
    "require_rerun",
]

#: What to install for :mod:`tactile_envs.viz_rerun`.
RERUN_INSTALL_HINT = "pip install 'tactile-envs[viz]'"
#: Metrics of the env's ``info`` logged as scalars (those present).
METRIC_KEYS = (
    "chamfer_norm",
    "hausdorff_norm",
    "featured_hausdorff_norm",
    "fscore",
    "iou",
    "nu",
    "alpha",
)
_OBJECT_RGBA = (200, 200, 205, 110)
_ESTIMATE_RGBA = (242, 140, 38, 255)
_CONTACT_RGB = (214, 25, 25)


def require_rerun() -> Any:
    """The ``rerun`` module, or an ``ImportError`` (one line) saying which extra to install."""
    try:
        import rerun
    except ImportError:
        raise ImportError(f"this needs rerun-sdk: {RERUN_INSTALL_HINT}") from None
    return rerun


def candidate_scores(
    policy: Any, task: Any, obs: dict[str, np.ndarray] | None = None
) -> tuple[str, np.ndarray]:
    """``(name, scores)`` of ``task``'s current candidates as ``policy`` ranks them (higher =
    preferred); the posterior variance where the policy has no score (see the module docstring).
    """
    cand = task.candidates
    variance = ("variance", np.asarray(cand.column("variance"), dtype=np.float64))
    hook = getattr(policy, "candidate_scores", None)
    if callable(hook):
        return "policy score", np.asarray(hook(obs), dtype=np.float64).reshape(-1)
    name = getattr(policy, "name", None)
    if name == "multi_fidelity" and callable(getattr(policy, "objective", None)):
        valid = cand.mask.astype(bool)
        kept = policy.last_alpha
        t, _ = policy.objective(
            cand.column("mi_gain"),
            cand.column("surface_variation"),
            valid if valid.any() else np.ones_like(valid),
            task.estimator.mean_variance(),
        )
        policy.last_alpha = kept  # reading the score changes nothing
        return "multi-fidelity objective T", np.asarray(t, dtype=np.float64)
    if name == "mutual_information":
        return "mi_gain", np.asarray(cand.column("mi_gain"), dtype=np.float64)
    if name == "max_variance":
        return variance
    logits = getattr(policy, "logits", None)
    action_space = getattr(policy, "action_space", None)
    if callable(logits) and obs is not None and isinstance(action_space, gym.spaces.Discrete):
        scores = np.asarray(logits(obs), dtype=np.float64).reshape(-1)
        if len(scores) == len(cand):
            return "logit", scores
    return variance


def _colours(scores: np.ndarray, mask: np.ndarray) -> np.ndarray:
    from matplotlib import colormaps

    s = np.asarray(scores, dtype=np.float64)
    ok = mask.astype(bool) & np.isfinite(s)
    out = np.tile(np.array([150, 150, 150, 255], dtype=np.uint8), (len(s), 1))
    if ok.any():
        lo, hi = float(s[ok].min()), float(s[ok].max())
        u = (s[ok] - lo) / (hi - lo) if hi > lo else np.full(int(ok.sum()), 0.5)
        out[ok] = (np.asarray(colormaps["viridis"](u)) * 255).round().astype(np.uint8)
    return out


def _primitive_mesh(geom_type: int, size: np.ndarray) -> Any:
    """A trimesh of a MuJoCo primitive geom in its own frame, or None for other types."""
    import mujoco
    import trimesh

    t = mujoco.mjtGeom
    if geom_type == t.mjGEOM_BOX:
        return trimesh.creation.box(extents=2.0 * size)
    if geom_type == t.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1], sections=24)
    if geom_type == t.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2.0 * size[1], radius=size[0], count=(12, 12))
    if geom_type == t.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    if geom_type == t.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        mesh.apply_scale(size)
        return mesh
    return None


class EpisodeRecorder:
    """A Rerun recording of exploration episodes written to ``path`` (see the module docstring).

    Use :meth:`wrap` around the env of each policy's episode (it logs after ``reset`` and every
    ``step``), or :meth:`log_state` directly; :meth:`close` (or the ``with`` block) writes the
    file.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        application_id: str = "tactile-envs",
        recording_id: str | None = None,
    ) -> None:
        self._rr = rr = require_rerun()
        self.path = Path(path)
        self._tmp = self.path.with_name(f".{self.path.name}.{uuid.uuid4().hex[:8]}.tmp")
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        self.rec.save(str(self._tmp))
        self.rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._objects: set[str] = set()
        self._arms: set[str] = set()
        self._closed = False

    # ------------------------------------------------------------------ logging
    def wrap(self, env: gym.Env, name: str, policy: Any = None) -> gym.Wrapper:
        """``env`` logging every state of its episodes as policy ``name`` (scores of ``policy``)."""
        return _Recording(env, self, name, policy)

    def log_state(
        self,
        name: str,
        step: int,
        env: Any,
        *,
        policy: Any = None,
        obs: dict[str, np.ndarray] | None = None,
        info: dict[str, Any] | None = None,
        reward: float | None = None,
    ) -> None:
        """Log the state of ``env`` (a ``TactileExplorationEnv``) after ``step`` touches."""
        rr, rec = self._rr, self.rec
        env = env.unwrapped
        task = env.task
        name = rr.escape_entity_path_part(name)
        rec.set_time("touch", sequence=int(step))
        if name not in self._objects:
            from tactile_envs.exploration import transform_points

            mesh = task.obj.mesh
            rec.log(
                f"{name}/object",
                rr.Mesh3D(
                    vertex_positions=transform_points(mesh.vertices, task.pose),
                    triangle_indices=np.asarray(mesh.faces, dtype=np.uint32),
                    albedo_factor=_OBJECT_RGBA,
                ),
                static=True,
            )
            self._objects.add(name)
        estimate = task.estimated_mesh()
        if len(estimate.faces):
            rec.log(
                f"{name}/estimate",
                rr.Mesh3D(
                    vertex_positions=np.asarray(estimate.vertices, dtype=np.float32),
                    triangle_indices=np.asarray(estimate.faces, dtype=np.uint32),
                    vertex_normals=np.asarray(estimate.vertex_normals, dtype=np.float32),
                    albedo_factor=_ESTIMATE_RGBA,
                ),
            )
        else:
            rec.log(f"{name}/estimate", rr.Clear(recursive=False))
        touches = task.estimator.touches
        radii = np.full(len(touches), 0.002, dtype=np.float32)
        if len(radii):
            radii[-1] = 0.004
        rec.log(f"{name}/contacts", rr.Points3D(touches, radii=radii, colors=_CONTACT_RGB))
        label, scores = candidate_scores(policy, task, obs)
        cand = task.candidates
        rec.log(
            f"{name}/candidates",
            rr.Points3D(cand.points, radii=0.0015, colors=_colours(scores, cand.mask)),
            rr.AnyValues(score=scores, score_name=label),
        )
        if getattr(env, "touch_model", "ray") != "ray":
            self._log_arm(name, env._scene())
        values = dict(info or task.summary())
        if reward is not None:
            values["reward"] = reward
        for key in (*METRIC_KEYS, "reward"):
            if key in values and values[key] is not None:
                rec.log(f"metrics/{key}/{name}", rr.Scalars(float(values[key])))

    def _log_arm(self, name: str, scene: Any) -> None:
        """The robot's geoms where the scene's state has them (meshes static, poses per touch)."""
        rr, rec = self._rr, self.rec
        m, d = scene.model, scene.data
        geoms = [int(g) for g in scene.robot_geom_ids if m.geom_rgba[g][3] > 0]
        if name not in self._arms:
            for g in geoms:
                mesh = _primitive_mesh(int(m.geom_type[g]), np.asarray(m.geom_size[g]))
                if mesh is None:
                    continue
                rgba = tuple(int(round(255 * c)) for c in m.geom_rgba[g])
                rec.log(
                    f"{name}/arm/g{g}",
                    rr.Mesh3D(
                        vertex_positions=np.asarray(mesh.vertices, dtype=np.float32),
                        triangle_indices=np.asarray(mesh.faces, dtype=np.uint32),
                        albedo_factor=rgba,
                    ),
                    static=True,
                )
            self._arms.add(name)
        for g in geoms:
            rec.log(
                f"{name}/arm/g{g}",
                rr.Transform3D(
                    translation=np.asarray(d.geom_xpos[g]),
                    mat3x3=np.asarray(d.geom_xmat[g]).reshape(3, 3),
                ),
            )

    # ------------------------------------------------------------------ file
    def close(self) -> Path:
        """Write the recording and move it to :attr:`path` (atomically); returns the path."""
        if not self._closed:
            self._closed = True
            self.rec.flush()
            self.rec.disconnect()
            os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the recording (nothing is written to :attr:`path`)."""
        if not self._closed:
            self._closed = True
            try:
                self.rec.disconnect()
            finally:
                self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> EpisodeRecorder:
        return self

    def __exit__(self, exc_type: Any, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


class _Recording(gym.Wrapper):
    """Logs the episode's state to an :class:`EpisodeRecorder` after ``reset`` and each step."""

    def __init__(self, env: gym.Env, recorder: EpisodeRecorder, name: str, policy: Any) -> None:
        super().__init__(env)
        self._recorder, self._name, self._policy = recorder, name, policy
        self._step = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._step = 0
        self._recorder.log_state(self._name, 0, self.env, policy=self._policy, obs=obs, info=info)
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._step += 1
        self._recorder.log_state(
            self._name,
            self._step,
            self.env,
            policy=self._policy,
            obs=obs,
            info=info,
            reward=float(reward),
        )
        return obs, reward, terminated, truncated, info
