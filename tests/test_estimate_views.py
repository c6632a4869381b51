"""Estimates you can open and watch: the estimated mesh (PLY/GLB), ``tactile-explore
--save-mesh`` and ``--rerun``, and ``rgb_array`` frames with the estimate beside the scene."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tactile_envs  # noqa: F401 - registers the envs
from tactile_envs.estimation import EstimatorConfig
from tactile_envs.exploration import ExplorationTask, TaskSettings, yaw_pose
from tactile_envs.objects import make_object
from tactile_envs.sim.touch import RayTouch
from tactile_scripts import explore

HAS_RERUN = importlib.util.find_spec("rerun") is not None
ENV_ID = next(i for i in ("TactileExploration-v1", "TactileExploration-v0") if i in gym.registry)


def _sphere_env(**kwargs):
    kwargs = {"object": "sphere", "R": 16, "K": 16, "touch_budget": 3, **kwargs}
    return gym.make(ENV_ID, max_episode_steps=kwargs["touch_budget"], **kwargs)


def _inside(mesh, region, tol: float = 1e-9) -> bool:
    lo, hi = mesh.bounds
    return bool(np.all(lo >= region.lo - tol) and np.all(hi <= region.hi + tol))


# ---------------------------------------------------------------------- estimated_mesh
def test_estimated_mesh_is_closed_inside_the_region_and_loads_back(tmp_path: Path) -> None:
    import trimesh

    env = _sphere_env()
    env.reset(seed=0)
    for k in range(3):
        env.step(k)
    task = env.unwrapped.task
    mesh = task.estimated_mesh()
    env.close()
    assert isinstance(mesh, trimesh.Trimesh) and len(mesh.faces) > 100
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # faces wound outward
    assert _inside(mesh, task.region)
    np.testing.assert_allclose(mesh.vertices, task.estimator.surface_points)
    for suffix in ("ply", "glb"):
        path = tmp_path / f"estimate.{suffix}"
        mesh.export(path)
        back = trimesh.load(path, force="mesh")
        assert back.is_watertight, suffix
        assert len(back.faces) == len(mesh.faces), suffix
        np.testing.assert_allclose(back.bounds, mesh.bounds, atol=1e-6)
        assert back.volume == pytest.approx(mesh.volume, rel=1e-5)


def test_estimated_mesh_is_capped_where_the_level_set_meets_the_region_boundary() -> None:
    # No margin around the object and its true extreme points as contacts: the kept inside
    # region reaches the grid's boundary, where marching cubes alone leaves the surface open.
    obj = make_object("sphere")
    pose = yaw_pose(0.0, np.array([0.5, 0.0, 0.7]))
    settings = TaskSettings(n_candidates=16, region_margin=0.0)
    task = ExplorationTask(obj, pose, EstimatorConfig(resolution=16), settings)
    rng = np.random.default_rng(0)
    ray = RayTouch(obj.ray_caster, pose)
    task.make_initial_touches("extremes", lambda line: None)
    for k in range(3):
        line = task.line_for_candidate(k)
        hit = ray.touch(line.target, line.direction, rng, standoff=line.standoff)
        task.apply(line, hit)
    open_surface = task.estimator.surface.to_world(task.region).to_trimesh()
    assert not open_surface.is_watertight  # the case the padding is for
    mesh = task.estimated_mesh()
    assert mesh.is_watertight and mesh.volume > 0
    assert _inside(mesh, task.region)


# ---------------------------------------------------------------------- tactile-explore
def _tiny_run(tmp_path: Path, *extra: str) -> Path:
    out = tmp_path / "out"
    argv = ["--object", "sphere", "--policy", "random", "--budget", "2", "--R", "12"]
    argv += ["--K", "16", "--no-plots", "--no-progress", "--out", str(out), *extra]
    assert explore.main(argv) == 0
    return out


@pytest.mark.parametrize("fmt", ["ply", "glb"])
def test_explore_save_mesh_writes_each_policys_estimate(tmp_path: Path, fmt: str, capsys) -> None:
    import trimesh

    extra = ("--save-mesh",) if fmt == "ply" else ("--save-mesh", "--mesh-format", "glb")
    out = _tiny_run(tmp_path, *extra, "--policy", "max_variance")
    assert f"{fmt.upper()} meshes" in capsys.readouterr().out
    for name in ("random", "max_variance"):
        mesh = trimesh.load(out / f"estimate_{name}.{fmt}", force="mesh")
        assert mesh.is_watertight and len(mesh.faces) > 50
    assert not list(out.glob(".*"))  # atomic writes leave no temporary files
    assert not list(out.glob("*.ply" if fmt == "glb" else "*.glb"))


def test_explore_without_save_mesh_writes_no_mesh(tmp_path: Path) -> None:
    out = _tiny_run(tmp_path)
    assert not list(out.glob("estimate_*"))


def test_explore_rerun_without_rerun_sdk_is_a_one_line_error(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun raises ImportError
    with pytest.raises(SystemExit) as info:
        explore.main(["--rerun", str(tmp_path / "x.rrd"), "--out", str(tmp_path / "out")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("tactile-explore: error: argument --rerun: ")
    assert "pip install 'tactile-envs[viz]'" in err[-1]
    assert "Traceback" not in "\n".join(err)
    assert not (tmp_path / "out").exists() and not (tmp_path / "x.rrd").exists()


def _read_rrd(path: Path) -> dict[str, set[int]]:
    """Entity path -> the ``touch`` steps it was logged at (static entities: an empty set)."""
    from rerun.chunk import RrdReader

    steps: dict[str, set[int]] = {}
    for chunk in RrdReader(path).store().stream().to_chunks():
        seen = steps.setdefault(str(chunk.entity_path), set())
        batch = chunk.to_record_batch()
        if "touch" in batch.schema.names:
            seen.update(int(t) for t in batch.column("touch").to_pylist())
    return steps


@pytest.mark.skipif(not HAS_RERUN, reason="rerun-sdk not installed (pip install '.[viz]')")
def test_explore_rerun_logs_an_episode_per_policy_one_step_per_touch(tmp_path: Path) -> None:
    path = tmp_path / "rec" / "episodes.rrd"
    _tiny_run(tmp_path, "--policy", "multi_fidelity", "--rerun", str(path))
    assert path.is_file() and not list(path.parent.glob(".*"))
    steps = _read_rrd(path)
    for name in ("random", "multi_fidelity"):
        assert steps[f"/{name}/object"] == set()  # static
        for entity in ("estimate", "contacts", "candidates"):
            assert steps[f"/{name}/{entity}"] == {0, 1, 2}, (name, entity)
        for metric in ("chamfer_norm", "hausdorff_norm", "iou"):
            assert steps[f"/metrics/{metric}/{name}"] == {0, 1, 2}
        assert steps[f"/metrics/reward/{name}"] == {1, 2}
        assert not any(e.startswith(f"/{name}/arm") for e in steps)  # ray touches: no arm


@pytest.mark.skipif(not HAS_RERUN, reason="rerun-sdk not installed (pip install '.[viz]')")
def test_candidates_are_scored_by_the_policy_else_by_variance(tmp_path: Path) -> None:
    from policies.rollout import make_policy
    from tactile_envs.viz_rerun import EpisodeRecorder, candidate_scores

    env = _sphere_env()
    obs, _ = env.reset(seed=0)
    task = env.unwrapped.task
    mf = make_policy("multi_fidelity", env, seed=0)
    label, t = candidate_scores(mf, task, obs)
    assert label == "multi-fidelity objective T" and int(np.argmax(t)) == mf.act(obs)
    label, mi = candidate_scores(make_policy("mutual_information", env), task, obs)
    np.testing.assert_array_equal(mi, task.candidates.column("mi_gain"))
    label, v = candidate_scores(make_policy("random", env, seed=0), task, obs)
    assert label == "variance"
    np.testing.assert_array_equal(v, task.candidates.column("variance"))
    # a recorder closed on an error writes nothing
    target = tmp_path / "never.rrd"
    with pytest.raises(RuntimeError), EpisodeRecorder(target) as rec:
        rec.log_state("random", 0, env)
        raise RuntimeError("stop")
    env.close()
    assert not target.exists() and not list(tmp_path.glob(".*"))


# ---------------------------------------------------------------------- rgb_array frames
@pytest.mark.render
def test_frames_show_the_estimate_beside_the_scene(tmp_path: Path) -> None:
    w, h = 240, 180
    env = _sphere_env(render_mode="rgb_array", render_size=(w, h))
    env.reset(seed=0)
    first = env.render()
    for k in range(3):
        env.step(k)
    last = env.render()
    env.close()
    assert first.shape == last.shape == (h, w, 3) and last.dtype == np.uint8
    est0, est1 = first[:, w // 2 :].astype(int), last[:, w // 2 :].astype(int)
    orange = (est1[..., 0] > 150) & (est1[..., 1] > 60) & (est1[..., 1] < 180) & (est1[..., 2] < 90)
    assert orange.mean() > 0.02  # the shaded estimate fills part of the panel
    assert est1.std() > 10
    assert np.abs(est1 - est0).mean() > 0.5  # new contacts and a changed surface
    assert first[:, : w // 2 - 1].std() > 5  # the MuJoCo half is rendered
    from PIL import Image

    Image.fromarray(last).save(tmp_path / "frame.png")


@pytest.mark.render
def test_record_video_writes_a_watchable_video(tmp_path: Path) -> None:
    pytest.importorskip("moviepy", reason="gymnasium's RecordVideo needs moviepy")
    env = _sphere_env(render_mode="rgb_array", render_size=(160, 120))
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "video"), episode_trigger=lambda e: True)
    env.reset(seed=0)
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(0)
    env.close()
    videos = list((tmp_path / "video").glob("*.mp4"))
    assert len(videos) == 1
    from moviepy import VideoFileClip

    with VideoFileClip(str(videos[0])) as clip:
        frames = list(clip.iter_frames())
    assert len(frames) > 1 and frames[0].shape == (120, 160, 3)
