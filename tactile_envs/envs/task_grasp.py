"""``TaskGrasp-v0``: task-oriented grasping of mugs with a BarrettHand (thesis Chapter 4)."""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from tactile_envs._paths import assets_dir
from tactile_envs.grasp_adaptation import adapt_grasp_record
from tactile_envs.grasp_records import (
    RAW_GRASP_HIGH,
    RAW_GRASP_LOW,
    TASK_NAMES,
    grasp_from_record,
    grasp_record,
)
from tactile_envs.io import GRASP_CODEBOOK_KIND, GRASP_CODEBOOK_VERSION, load_versioned_npz
from tactile_envs.objects import (
    NOVEL_MUGS,
    TRAINING_MUGS,
)
from tactile_envs.objects.grasp_mugs import grasp_mug, mug_key, mug_label
from tactile_envs.objects.mug_families import mug_suite_ids, parse_mug_suite_spec
from tactile_envs.perception import (
    check_perception,
    fingertip_radius_for,
    perceive_mug,
    true_handle_direction,
)
from tactile_envs.sim.grasp import (
    DEFAULT_GRASP_CONFIG,
    GraspConfig,
    execute_grasp,
    simulation_warnings,
)
from tactile_envs.sim.grasp_scene import (
    ARMS,
    GRASP_OBJECT_POSITION,
    GraspScene,
    build_grasp_scene,
)
from tactile_envs.sim.model_gen import FINGERTIP_RADIUS
from tactile_envs.sim.mug_presentation import mug_yaw, presentation_range
from tactile_envs.sim.scene import HOME_ARM_Q
from tactile_envs.sim.scene_cache import SceneCache
from tactile_envs.validation import positive_int, value_range

from .arguments import can_render

__all__ = [
    "CODEBOOK_KIND",
    "DEFAULT_CODEBOOK_PATH",
    "SHIPPED_CODEBOOKS",
    "DEFAULT_FRICTION_RANGE",
    "DEFAULT_MASS_RANGE",
    "MAX_DISTURBANCE_SCALE",
    "PROCEDURAL_DIM_RANGES",
    "TaskGraspEnv",
    "load_codebook_records",
]

#: The shipped codebook (``scripts/collect_grasps.py`` output, see ``assets/grasps/README.md``).
DEFAULT_CODEBOOK_PATH = Path("grasps") / "codebook.npz"
#: The shipped codebooks by name: ``"families"`` (the default: demonstrations on the train split
#: of the mug families) and ``"thesis"`` (demonstrations on the thesis's 8 training mugs, Table
#: 4.5, before the upright test; the codebook the shipped TaskGrasp-v0 agent was trained with).
SHIPPED_CODEBOOKS = {
    "families": DEFAULT_CODEBOOK_PATH,
    "thesis": Path("grasps") / "codebook_thesis.npz",
}
#: File kind written by :meth:`policies.som.GraspCodebook.save`.
CODEBOOK_KIND = GRASP_CODEBOOK_KIND
_CODEBOOK_VERSION = GRASP_CODEBOOK_VERSION
#: Largest ``disturbance_scale`` (disturbance force / mug weight) accepted.
MAX_DISTURBANCE_SCALE = 100.0

#: Sliding friction of the hand-mug contacts, drawn per episode: glazed ceramic against the
#: BarrettHand's rubber pads, dry to slightly greasy (about 0.5-1.0).
DEFAULT_FRICTION_RANGE = (0.5, 1.0)
#: Largest friction coefficient accepted in ``friction_range`` (rubber on a rough glaze is about
#: 1; a range beyond 2 is a typo, not a material).
MAX_FRICTION = 2.0
#: Mug mass as a multiple of the nominal one (the mesh volume at 2000 kg/m^3), drawn per episode:
#: stoneware and porcelain are 1.8-2.5 g/cm^3 and glaze and wall thickness vary, so 0.8-1.25.
DEFAULT_MASS_RANGE = (0.8, 1.25)

#: Ranges (m) of a procedural mug's length, width / length and height.
PROCEDURAL_DIM_RANGES = {"length": (0.078, 0.110), "aspect": (0.9, 1.0), "height": (0.088, 0.155)}


def load_codebook_records(path: str | os.PathLike[str]) -> np.ndarray:
    """The representative grasps ``(K, 25)`` of a codebook file written by ``GraspCodebook.save``.

    Reads the versioned ``.npz`` directly (the env layer does not import :mod:`policies`). Raises
    ``FileNotFoundError`` for a missing file and ``ValueError`` naming the file and the problem for
    anything else (not an npz, another kind of file, another schema version, bad records).
    """
    header, arrays = load_versioned_npz(
        path, CODEBOOK_KIND, _CODEBOOK_VERSION, ("leaf_records",), label="grasp codebook"
    )
    return _check_codebook_records(arrays["leaf_records"], str(Path(path)))


#: Allowed ranges of the first 22 numbers of a record psi (Table 4.6 order; the 3 strain gauges
#: are an output): task code, approach direction (unit), object dims (m, as the observations),
#: then the grasp parameters with the bounds of a raw action (RAW_GRASP_LOW / RAW_GRASP_HIGH).
_RECORD_FIELDS = (
    ("task code", 2),
    ("approach direction", 3),
    ("object_dims (m)", 3),
    ("joint_init (rad)", 4),
    ("finger_velocity (rad/s)", 3),
    ("hand_position (m, from the body centre)", 3),
    ("hand_quaternion", 4),
)
_RECORD_LOW = np.concatenate([[0.0, 0.0], [-1.0] * 3, [0.0] * 3, RAW_GRASP_LOW])
_RECORD_HIGH = np.concatenate([[1.0, 1.0], [1.0] * 3, [0.5] * 3, RAW_GRASP_HIGH])


def _check_codebook_records(records: Any, where: str) -> np.ndarray:
    try:
        r = np.asarray(records, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{where}: codebook records must be a numeric (K, 25) array") from None
    if r.ndim != 2 or r.shape[1] != 25 or r.shape[0] < 1:
        raise ValueError(f"{where}: codebook records must have shape (K >= 1, 25), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError(f"{where}: codebook records contain NaN or infinite values")
    head = r[:, :22]
    bad = (head < _RECORD_LOW - 1e-6) | (head > _RECORD_HIGH + 1e-6)
    if np.any(bad):
        i, j = (int(x) for x in np.argwhere(bad)[0])
        ends = np.cumsum([w for _, w in _RECORD_FIELDS])
        k = int(np.searchsorted(ends, j, side="right"))
        name, width = _RECORD_FIELDS[k]
        start = int(ends[k]) - width
        lo, hi = _RECORD_LOW[start : start + width], _RECORD_HIGH[start : start + width]
        raise ValueError(
            f"{where}: codebook grasp {i} has {name} {head[i, start : start + width].tolist()}, "
            f"outside the allowed range [{', '.join(f'{v:.4g}' for v in lo)}] to "
            f"[{', '.join(f'{v:.4g}' for v in hi)}]"
        )
    code = r[:, 0:2]
    bad_code = np.flatnonzero(~np.isin(code, (0.0, 1.0)).all(axis=1) | (code.sum(axis=1) != 1))
    if len(bad_code):
        i = int(bad_code[0])
        raise ValueError(
            f"{where}: codebook grasp {i} has task code {code[i].tolist()}; allowed: [1, 0] "
            "(transportation) or [0, 1] (delivery)"
        )
    for i, rec in enumerate(r):
        try:
            grasp_from_record(rec)
        except ValueError as exc:
            raise ValueError(f"{where}: codebook grasp {i} is invalid ({exc})") from None
    return r


def _set_physics(scene: GraspScene, friction: float, mass_scale: float) -> None:
    """The episode's hand-mug friction and mug mass (``mass_scale`` x the nominal mass)."""
    scene.set_contact_friction(friction)
    scene.set_object_mass(scene.nominal_mass * mass_scale)


def _rest_state(scene: GraspScene, yaw: float) -> None:
    """Mug at rest at ``yaw``; the open hand parked 30 cm above and 25 cm behind it (the WAM in
    its home posture)."""
    mujoco.mj_resetData(scene.model, scene.data)
    scene.place_object(yaw)
    mujoco.mj_forward(scene.model, scene.data)
    if scene.arm == "wam":
        scene.set_arm_joints(HOME_ARM_Q, teleport=True)
    else:
        scene.set_palm_pose(
            scene.object_centre() + np.array([-0.25, 0.0, 0.30]),
            np.diag([1.0, -1.0, -1.0]),
            teleport=True,
        )
    scene.set_hand_joints(0.0, (0.0, 0.0, 0.0))
    mujoco.mj_forward(scene.model, scene.data)


def _resolve_mugs(mugs: Any) -> tuple[Any, ...] | str | range:
    """The env's mug pool: a tuple of mug keys, ``"procedural"`` or a range of family ids."""
    if isinstance(mugs, str):
        if mugs == "training":
            return TRAINING_MUGS
        if mugs == "novel":
            return NOVEL_MUGS
        if mugs == "procedural":
            return "procedural"
        if mugs.strip().lower().startswith("suite:"):
            split, mug_id = parse_mug_suite_spec(mugs)
            return mug_suite_ids(split) if mug_id is None else (("suite", mug_id),)
        return (mug_key(mugs),)
    if isinstance(mugs, os.PathLike):
        return (mug_key(mugs),)
    if isinstance(mugs, Sequence) and len(mugs) > 0:
        return tuple(mug_key(m) for m in mugs)
    raise ValueError(
        "mugs must be 'training', 'novel', 'procedural', 'suite:train' / 'suite:val' / "
        f"'suite:test', a mug name, a mug mesh path or a non-empty list of those; got {mugs!r}"
    )


class TaskGraspEnv(gym.Env):
    r"""Grasp a mug with a BarrettHand so that a task can be done with it (thesis Chapter 4).

    ## Description
    A mug stands on a table at a random yaw; the task is *delivery* (hand the mug to a person: grasp
    the body from the side and leave the handle free) or *transportation* (pick and place: grasp
    from the top, touching neither the lip nor the handle, the thumb opposite the handle), Section
    4.7.3. The agent chooses one grasp: an entry of a codebook of representative grasps (the
    multi-step SOM of Sections 4.5-4.6, :class:`policies.som.GraspCodebook`) or raw grasp
    parameters. The grasp is executed in MuJoCo by a BarrettHand BH8-282 (position-servoed fingers,
    1/3 distal coupling, tactile pads, strain gauges) on the 7-DOF WAM (default, as in the thesis:
    IK along the palm path, reach and joint limits enforced, the arm's servos in the loop) or on
    a free-floating wrist (``arm="floating"``: a welded mocap wrist),
    :mod:`tactile_envs.sim.grasp_scene`: approach along the palm normal, close the
    fingers at their velocities, lift 10 cm, hold 2 s (the mug must stay upright), then disturbance
    pushes (:func:`tactile_envs.sim.grasp.execute_grasp`). One grasp per episode.

    Grasp parameters are those of the grasp record psi (Eq. 4.5, Table 4.6): initial joints (spread,
    F1, F2, F3), finger closing velocities, palm position relative to the centre of the mug's main
    body and palm orientation (quaternion w, x, y, z), in the world (= WAM base) axes. Codebook
    grasps are therefore tied to the orientation of the mug they came from; a planner selects one
    whose approach direction suits the observed handle direction (see
    :func:`tactile_envs.grasp_records.preferred_approach`).

    The recommended planner is :class:`policies.grasping.PredictorPlanner`
    (``scripts/evaluate_grasp.py --planners predictor``): every codebook grasp of the task, fitted
    to the observed dims and handle direction, ranked by a success predictor learned from grasps
    executed on train-family mugs. On 240 trials of 40 ``suite:test`` mugs it succeeded in 0.58
    [0.52, 0.64] (95% Wilson CI) against 0.34 for the thesis's SOM choice and 0.44 for a random
    codebook grasp of the task.

    ## Action Space
    | action_type | space | meaning |
    |---|---|---|
    | codebook (default) | Discrete(K) | index of a representative grasp of the codebook |
    | raw | Box(14,) float32 | joint_init (4), finger_velocity (3), hand_position (3), quat (4) |

    Raw bounds: spread [0, pi], proximal [0, 2.443], velocity [0.2, 4], position [-0.3, 0.3],
    quaternion components [-1, 1] (normalised; a zero quaternion is an error). Out-of-range,
    non-integer or non-finite actions raise ``ValueError``/``TypeError``.

    ## Observation Space
    ``Dict`` of float32 ``Box``es:

    | key | shape | content |
    |---|---|---|
    | task | (2,) | one-hot task psi^T: transportation [1, 0], delivery [0, 1] |
    | object_dims | (3,) | main-body length, width, height (m), psi^O |
    | handle_direction | (3,) | unit vector from the body axis to the handle (world) |

    ## Rewards
    ``reward = reward_lift + reward_task + reward_disturbance``: ``reward_lift = 0.5`` if the mug
    was lifted more than 4 cm and held for 2 s (robosuite's lift test); ``reward_task = 0.25`` if
    lifted, the task constraint was kept and the mug stayed upright (its tilt within the task's
    limit during the hold: 15 deg transportation, 20 deg delivery, ``GraspConfig``);
    ``reward_disturbance = 0.25 x`` the share of the six disturbance forces
    (``disturbance_scale`` x the mug's weight along +-x, +-y, +-z, DexGraspBench) the held grasp
    resisted. ``info["is_success"]``: lifted, task kept, upright and all six resisted (1.0
    reward). The parts are in ``info`` as ``reward_*``.

    ## Starting State
    ``reset`` draws (from ``self.np_random``) a mug from ``mugs``, a task from ``tasks`` and a yaw
    (any, or one presenting the handle within ``handle_azimuth_range``); ``options`` may fix any
    of them: ``{"mug": name, "task": name, "yaw": rad}``
    (``mug`` may also be ``(L, W, H)`` metres for a procedural mug, ``"suite:<id>"`` for a family
    mug or the path of a mug mesh file). Procedural mugs have length 7.8-11 cm, width 0.9-1 x
    length, height 8.8-15.5 cm (rounded to 1 mm); they share the thesis mugs' shape.

    ``mugs="suite:train"`` (or ``"suite:val"``, ``"suite:test"``) draws a family mug id of that
    split per reset (:mod:`tactile_envs.objects.mug_families`: cylinder, tapered, barrel and
    rounded-square bodies; C, D, ring and square handles; small and large gaps; high and low
    handles; 6-12 cm across, 8-17 cm tall). The test split holds out profile x handle
    combinations and the sizes outside the training range. ``info["mug"]`` is then
    ``"suite:<id>"``. A mug mesh file (metres, z up, standing on z = 0) is read by
    :func:`tactile_envs.objects.mug_mesh.load_mug_mesh`, which finds its body, dims and handle
    direction from the shape.

    ## Episode End
    The episode terminates after the one grasp (``terminated=True``); it is never truncated. Call
    ``reset`` before the next ``step``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | mugs | "training" | "training" (Table 4.5), "novel" (4.7), "procedural", "suite:train", |
    |  |  | "suite:val", "suite:test", name(s), "suite:<id>", mug mesh path(s) |
    | tasks | both | subset of ("transportation", "delivery") |
    | codebook | None | shipped ("families"; "thesis": the 8 thesis mugs'), a path, an object |
    |  |  | with ``leaf_records``, a (K, 25) array |
    | action_type | "codebook" | "codebook" or "raw" |
    | disturbance_scale | 2.0 | disturbance force / mug weight (0 disables the test) |
    | grasp_config | None | a :class:`~tactile_envs.sim.grasp.GraspConfig` (overrides timing) |
    |  |  | or a mapping of its fields |
    | render_mode | None | "rgb_array" |
    | render_size | (480, 360) | width, height of rendered frames |
    | scene_cache_size | 8 | mugs (MuJoCo scene + object) kept per env, least recently used go |
    | friction_range | (0.5, 1.0) | sliding friction of the hand-mug contacts, drawn per reset |
    | mass_range | (0.8, 1.25) | mug mass / nominal (2000 kg/m^3 ceramic), drawn per reset |
    | arm | "wam" | "wam" (the hand on the 7-DOF WAM) or "floating" (mocap-welded wrist) |
    | handle_azimuth_range | "auto" | handle azimuths the mug is presented at: (lo, hi) deg |
    |  |  | either side of straight ahead, None = any yaw; "auto" = (30, 120) with the WAM, |
    |  |  | None with the floating wrist |
    | adapt_grasps | True | fit a codebook grasp to the observed mug before executing it |
    | perception | "truth" | "truth" (observe the true dims / handle) or "tactile" (by touch) |
    | touch_budget | 20 | "tactile": policy touches after the initial ones |
    | touch_policy | None | "tactile": ``policy(task) -> candidate``; None: the thesis sampler |
    | fingertip_radius | 0.009 | "tactile": the fingertip swept along each ray touch (m), the |
    |  |  | BarrettHand's; 0 = a zero-radius line (idealised, the first release's) |

    With ``perception="tactile"`` ``reset`` explores the mug by touch
    (:class:`tactile_envs.perception.MugPerception`: ray touches, handle-seeking initial touches,
    then ``touch_budget`` touches of ``touch_policy``) and the observation's ``object_dims`` and
    ``handle_direction`` are the estimates; the grasp is placed relative to the *estimated* body
    centre (the touches and the grasp act on the mug where it stands); ``info`` (reset and step)
    also holds ``estimated_dims``, ``true_dims``, ``dims_error_mm`` (3,),
    ``handle_angle_error_deg``, ``centre_error_mm`` and ``n_touches`` (every touch, initial ones
    included).

    With ``arm="wam"`` (the default) the grasp is executed by the WAM arm (IK along the palm path,
    servoed joints, :mod:`tactile_envs.sim.grasp_scene`); a grasp the arm cannot reach (or only
    through the table) fails with ``info["reachable"] = False``. The mug is then presented at
    orientations the arm can serve (the thesis's experiments record a finite set of approach
    directions, Section 4.4.2; :mod:`tactile_envs.sim.mug_presentation`): its yaw is drawn so
    that the handle points 30-120 deg to either side of straight ahead
    (``handle_azimuth_range``), where the delivery
    approach, which points at the handle, is in the WAM's reach; with the handle pointing at the
    robot or straight away from it, most side grasps are not. ``arm="floating"`` draws any yaw.

    Friction and mass are drawn uniformly from ``self.np_random`` at every reset (after the mug,
    task and yaw) and set on the compiled model (no recompilation); a fixed value is a range with
    equal ends, e.g. ``friction_range=(1.0, 1.0)``. They are in the reset and step ``info``
    (``friction``, ``mass`` in kg).

    With ``adapt_grasps=True`` (the default) a codebook grasp is fitted to the mug as observed
    before it is executed (:func:`tactile_envs.grasp_adaptation.adapt_grasp_record`): turned
    about the body axis from its demonstrated approach direction to the one its own task asks
    for given the observed handle direction, and moved so that the palm keeps its stand-off from the
    body surface and its clearance over the lip for the observed dims. ``False`` executes the
    demonstrated hand pose as recorded (the thesis). ``info["executed_record"]`` is what ran.

    ## Info (step)
    Besides the reward parts: ``is_success``, ``lifted``, ``lift_height``, ``task_ok``,
    ``approach_ok``, ``handle_contact``, ``lip_contact``, ``thumb_ok``, ``disturbance_resisted``,
    ``contact_fingers``, ``executed_record``; ``max_tilt_deg`` (largest tilt of the mug's axis from
    vertical during the hold) and ``upright_ok`` (within the task's limit, part of success);
    ``force_closure`` and ``epsilon`` (Ferrari-Canny L1 quality of the held grasp's contacts,
    :mod:`tactile_envs.sim.grasp_quality`); ``simulation_unstable`` ('' or the MuJoCo warnings /
    error that make the trial a failure); ``reachable``, ``ik_error`` (largest palm position
    error of the IK along the path, m) and ``joint_limit_margin`` (smallest distance of the WAM's
    joints to their limits along the path, rad; infinite with the floating wrist).

    ## Version History
    * v0: the first release: the free-floating wrist at any yaw, primitive mug collision, the
      codebook of 576 scripted demonstrations on the thesis mugs, friction 1.0, the nominal mug
      mass, no upright test, grasps executed as demonstrated. ``TaskGrasp-v0`` registers these
      settings as kwargs (:data:`tactile_envs.env_versions.TASK_GRASP_V0_KWARGS`:
      ``arm="floating"``, ``handle_azimuth_range=None``, ``codebook="thesis"``,
      ``friction_range=(1.0, 1.0)``, ``mass_range=(1.0, 1.0)``, ``adapt_grasps=False`` and a
      ``grasp_config`` whose 180 deg tilt limits turn the upright test off); no kwarg restores
      the primitive mug collision (wall and handle now collide with the table). A
      ``grasp_config`` given to ``make`` replaces the registered one (and the upright test is
      back unless its tilt limits are 180 deg).
    * v1: today's defaults: friction and mass drawn per episode, the upright test, the analytic
      grasp quality, mug-table collisions of wall and handle, the mug families and their
      codebook (``codebook="thesis"`` is v0's), tactile perception, the WAM as the executor (the
      mug presented with its handle to the side; ``arm="floating"`` is v0's executor) and
      codebook grasps fitted to the observed mug (``adapt_grasps``). Results are not comparable
      with v0's.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        mugs: str | os.PathLike[str] | Sequence[str] = "training",
        tasks: Sequence[str] = TASK_NAMES,
        codebook: Any = None,
        action_type: str = "codebook",
        disturbance_scale: float = 2.0,
        grasp_config: GraspConfig | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 360),
        scene_cache_size: int = 8,
        friction_range: tuple[float, float] = DEFAULT_FRICTION_RANGE,
        mass_range: tuple[float, float] = DEFAULT_MASS_RANGE,
        arm: str = "wam",
        perception: str = "truth",
        touch_budget: int = 20,
        touch_policy: Any = None,
        handle_azimuth_range: Any = "auto",
        adapt_grasps: bool = True,
        fingertip_radius: float = FINGERTIP_RADIUS,
    ) -> None:
        self.perception = check_perception(perception, touch_budget, touch_policy)
        self.touch_budget, self.touch_policy = touch_budget, touch_policy
        self.fingertip_radius = fingertip_radius_for("ray", fingertip_radius)
        self._kwargs = {
            "mugs": mugs,
            "tasks": tasks,
            "codebook": codebook,
            "action_type": action_type,
            "disturbance_scale": disturbance_scale,
            "grasp_config": grasp_config,
            "render_mode": render_mode,
            "render_size": render_size,
            "scene_cache_size": scene_cache_size,
            "friction_range": friction_range,
            "mass_range": mass_range,
            "arm": arm,
            "perception": perception,
            "touch_budget": touch_budget,
            "touch_policy": touch_policy,
            "handle_azimuth_range": handle_azimuth_range,
            "adapt_grasps": adapt_grasps,
            "fingertip_radius": fingertip_radius,
        }
        if not isinstance(adapt_grasps, bool):
            raise TypeError(f"adapt_grasps must be True or False, got {adapt_grasps!r}")
        self.adapt_grasps = adapt_grasps
        if arm not in ARMS:
            raise ValueError(f"arm must be one of {ARMS}, got {arm!r}")
        self.arm = arm
        self.handle_azimuth_range = presentation_range(arm, handle_azimuth_range)
        self.friction_range = value_range(friction_range, "friction_range", 0.0, MAX_FRICTION)
        self.mass_range = value_range(mass_range, "mass_range", 0.0, 10.0)
        self.scene_cache_size = positive_int(scene_cache_size, "scene_cache_size")
        self._touch_scenes = SceneCache(self.scene_cache_size)  # perception="tactile"
        self.mug_pool = _resolve_mugs(mugs)
        if isinstance(tasks, str):
            tasks = (tasks,)
        tasks = tuple(tasks)
        bad = [t for t in tasks if t not in TASK_NAMES]
        if not tasks or bad:
            raise ValueError(f"tasks must be a non-empty subset of {TASK_NAMES}, got {tasks!r}")
        self.tasks = tasks
        if action_type not in ("codebook", "raw"):
            raise ValueError(f"action_type must be 'codebook' or 'raw', got {action_type!r}")
        self.action_type = action_type
        if not (isinstance(disturbance_scale, int | float) and math.isfinite(disturbance_scale)):
            raise ValueError(
                f"disturbance_scale must be a finite number, got {disturbance_scale!r}"
            )
        if not 0 <= disturbance_scale <= MAX_DISTURBANCE_SCALE:
            raise ValueError(
                f"disturbance_scale must be in [0, {MAX_DISTURBANCE_SCALE:g}] (times the mug's "
                f"weight; no grasp resists even 100), got {disturbance_scale!r}"
            )
        cfg = DEFAULT_GRASP_CONFIG if grasp_config is None else grasp_config
        if isinstance(cfg, Mapping):  # fields of a GraspConfig (a registered spec, a YAML file)
            unknown = sorted(set(cfg) - set(DEFAULT_GRASP_CONFIG.__dict__))
            if unknown:
                raise ValueError(f"grasp_config: {unknown} are not GraspConfig fields")
            cfg = GraspConfig(**cfg)
        if not isinstance(cfg, GraspConfig):
            raise TypeError(
                f"grasp_config must be a GraspConfig or a mapping of its fields, got "
                f"{type(cfg).__name__}"
            )
        self.grasp_config = GraspConfig(
            **{**cfg.__dict__, "disturbance_scale": float(disturbance_scale)}
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        w, h = render_size
        if not (isinstance(w, int) and isinstance(h, int) and 0 < w <= 1600 and 0 < h <= 1200):
            raise ValueError(
                f"render_size must be (width, height) ints <= (1600, 1200): {render_size}"
            )
        self.render_size = (w, h)
        self.codebook_records = self._load_codebook(codebook) if action_type == "codebook" else None

        self.observation_space = spaces.Dict(
            {
                "task": spaces.Box(0.0, 1.0, (2,), np.float32),
                "object_dims": spaces.Box(0.0, 0.5, (3,), np.float32),
                "handle_direction": spaces.Box(-1.0, 1.0, (3,), np.float32),
            }
        )
        if action_type == "codebook":
            self.action_space = spaces.Discrete(int(self.codebook_records.shape[0]))
        else:
            self.action_space = spaces.Box(
                RAW_GRASP_LOW.astype(np.float32),
                RAW_GRASP_HIGH.astype(np.float32),
                dtype=np.float32,
            )
        # Both bounded by scene_cache_size (procedural mugs are new every episode).
        self._scenes: OrderedDict[Any, GraspScene] = OrderedDict()
        self._objects: OrderedDict[Any, Any] = OrderedDict()
        self._episode: dict[str, Any] | None = None

    # ------------------------------------------------------------------ construction helpers
    @staticmethod
    def _load_codebook(codebook: Any) -> np.ndarray:
        if codebook is None:
            return load_codebook_records(assets_dir() / DEFAULT_CODEBOOK_PATH)
        if isinstance(codebook, str) and codebook in SHIPPED_CODEBOOKS:
            return load_codebook_records(assets_dir() / SHIPPED_CODEBOOKS[codebook])
        if isinstance(codebook, str | os.PathLike):
            return load_codebook_records(codebook)
        records = getattr(codebook, "leaf_records", None)
        if records is None:
            records = getattr(codebook, "leaf_records_", None)
        if records is None:
            if isinstance(codebook, np.ndarray | list | tuple):
                records = codebook
            else:
                raise TypeError(
                    "codebook must be None (the shipped one), a path, an object with leaf_records "
                    f"(GraspCodebook, KMeansCodebook) or a (K, 25) array; got "
                    f"{type(codebook).__name__}"
                )
        return _check_codebook_records(records, "codebook")

    def _mug_object(self, key: Any) -> Any:
        if key in self._objects:
            self._objects.move_to_end(key)
            return self._objects[key]
        obj = grasp_mug(key)
        self._objects[key] = obj
        while len(self._objects) > self.scene_cache_size:
            self._objects.popitem(last=False)
        return obj

    def _scene(self, key: Any) -> GraspScene:
        if key in self._scenes:
            self._scenes.move_to_end(key)
            return self._scenes[key]
        scene = build_grasp_scene(self._mug_object(key), arm=self.arm)
        self._scenes[key] = scene
        while len(self._scenes) > self.scene_cache_size:
            _, old = self._scenes.popitem(last=False)
            old.close()
        return scene

    # ------------------------------------------------------------------ gym API
    def _sample_procedural(self) -> tuple[float, float, float]:
        r = PROCEDURAL_DIM_RANGES
        length = float(self.np_random.uniform(*r["length"]))
        width = length * float(self.np_random.uniform(*r["aspect"]))
        height = float(self.np_random.uniform(*r["height"]))
        return tuple(round(v, 3) for v in (length, width, height))  # type: ignore[return-value]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"mug", "task", "yaw"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: mug, task, yaw")
        # draw everything first so the random stream does not depend on the options given
        if self.mug_pool == "procedural":
            drawn_mug: Any = self._sample_procedural()
        elif isinstance(self.mug_pool, range):
            drawn_mug = ("suite", self.mug_pool[int(self.np_random.integers(len(self.mug_pool)))])
        else:
            drawn_mug = self.mug_pool[int(self.np_random.integers(len(self.mug_pool)))]
        drawn_task = self.tasks[int(self.np_random.integers(len(self.tasks)))]
        drawn_u = float(self.np_random.uniform(-math.pi, math.pi))
        mug = options.get("mug", drawn_mug)
        if isinstance(mug, str | os.PathLike):
            mug = mug_key(mug)
        elif isinstance(mug, tuple) and len(mug) == 2 and mug[0] in ("suite", "file"):
            pass  # a key drawn from the pool
        elif isinstance(mug, Sequence | np.ndarray):
            dims = np.asarray(mug, dtype=float).reshape(-1)
            if dims.shape != (3,) or not np.all(np.isfinite(dims)) or np.any(dims <= 0):
                raise ValueError(f"options['mug'] dims must be 3 positive metres, got {mug!r}")
            mug = tuple(round(float(v), 4) for v in dims)
        else:
            raise TypeError(
                "options['mug'] must be a mug name, 'suite:<id>', a mug mesh path or (L, W, H) "
                f"metres, got {mug!r}"
            )
        task = options.get("task", drawn_task)
        if task not in TASK_NAMES:
            raise ValueError(f"options['task'] must be one of {TASK_NAMES}, got {task!r}")
        if "yaw" in options:
            yaw = float(options["yaw"])
        else:
            yaw = mug_yaw(
                drawn_u, self._mug_object(mug).handle_direction, self.handle_azimuth_range
            )
        if not math.isfinite(yaw):
            raise ValueError(f"options['yaw'] must be finite, got {yaw!r}")
        friction = float(self.np_random.uniform(*self.friction_range))
        mass_scale = float(self.np_random.uniform(*self.mass_range))
        scene = self._scene(mug)
        _set_physics(scene, friction, mass_scale)
        _rest_state(scene, yaw)
        obj = self._mug_object(mug)
        self._episode = {
            "mug": mug,
            "task": task,
            "yaw": yaw,
            "done": False,
            "obj": obj,
            "friction": friction,
            "mass_scale": mass_scale,
        }
        if self.perception == "tactile":
            scene = self._touch_scenes.get(mug, obj)[0]
            # the touches and the grasp act on one mug in one world: the mug where the grasp
            # scene stands it
            where = self._scene(mug).rest_position
            per = perceive_mug(
                obj, yaw, self.touch_budget, self.touch_policy, scene=scene, position=where,
                workspace_centre=GRASP_OBJECT_POSITION[:2],  # where mugs are presented
                fingertip_radius=self.fingertip_radius,
            )  # fmt: skip
            self._episode.update(estimate=per.estimate(), perception_info=per.errors())
        return self._obs(), self._reset_info()

    def set_perceived_mug(self, estimate: Any) -> None:
        """What the robot now believes about this episode's mug: anything with ``dims`` (L, W, H
        m) and ``handle_direction`` (world), e.g. a :class:`tactile_envs.perception.MugEstimate`.
        The observation and the fit of a codebook grasp (``adapt_grasps``) follow it from here;
        ``TouchThenGrasp-v0`` hands its own estimate over this way before the grasp."""
        if self._episode is None:
            raise RuntimeError("call reset() before set_perceived_mug()")
        dims = np.asarray(getattr(estimate, "dims", None), dtype=float).reshape(-1)
        hw = np.asarray(getattr(estimate, "handle_direction", None), dtype=float).reshape(-1)
        if dims.shape != (3,) or hw.shape != (3,) or not np.all(np.isfinite([*dims, *hw])):
            raise ValueError(
                f"estimate needs finite dims (3,) and handle_direction (3,), got {estimate!r}"
            )
        self._episode["estimate"] = estimate

    def _believed_centre(self) -> np.ndarray | None:
        """Where the grasp is placed: the perceived body centre (body axis, half the perceived
        height) when the episode's estimate has one (``perception="tactile"``), else None (the
        true centre: true perception)."""
        est = self._episode.get("estimate") if self._episode else None
        base = getattr(est, "body_centre", None)
        if base is None:
            return None
        return np.asarray(base, dtype=float) + np.array([0.0, 0.0, 0.5 * float(est.dims[2])])

    def _obs(self) -> dict[str, np.ndarray]:
        ep = self._episode
        assert ep is not None
        code = np.zeros(2, dtype=np.float32)
        code[TASK_NAMES.index(ep["task"])] = 1.0
        if "estimate" in ep:  # perception="tactile"
            dims, hw = ep["estimate"].dims, ep["estimate"].handle_direction
        else:
            dims, hw = ep["obj"].dims, true_handle_direction(ep["obj"], ep["yaw"])
        return {
            "task": code,
            "object_dims": np.clip(np.asarray(dims, dtype=np.float32), 0.0, 0.5),
            "handle_direction": np.asarray(hw, dtype=np.float32),
        }

    def _reset_info(self) -> dict[str, Any]:
        ep = self._episode
        assert ep is not None
        scene = self._scene(ep["mug"])
        info = {
            "mug": mug_label(ep["mug"]),
            "task": ep["task"],
            "yaw": ep["yaw"],
            "friction": float(scene.contact_friction),
            "mass": float(scene.mass),
        }
        for k, v in ep.get("perception_info", {}).items():
            info[k] = v.copy() if isinstance(v, np.ndarray) else v
        return info

    def _action_grasp(self, action: Any) -> np.ndarray:
        if self.action_type == "codebook":
            if isinstance(action, np.ndarray) and action.shape == ():
                action = action.item()
            if isinstance(action, bool) or not isinstance(action, int | np.integer):
                raise TypeError(
                    f"codebook actions are integer indices in [0, {self.action_space.n}), got "
                    f"{action!r}"
                )
            if not 0 <= int(action) < self.action_space.n:
                raise ValueError(
                    f"action {int(action)} out of range: the codebook has {self.action_space.n} "
                    "grasps"
                )
            record = self.codebook_records[int(action)]
            if not self.adapt_grasps:
                return record
            # fitted by the rule of the grasp's own task (an agent may pick either task's grasp)
            obs = self._obs()
            return adapt_grasp_record(
                record, obs["object_dims"].astype(float), obs["handle_direction"].astype(float)
            )
        try:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise TypeError(f"raw actions are 14 numbers, got {action!r}") from None
        if a.shape != (14,):
            raise ValueError(f"raw actions must have 14 numbers, got shape {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"raw action contains NaN or infinite values: {a}")
        lo, hi = RAW_GRASP_LOW - 1e-6, RAW_GRASP_HIGH + 1e-6
        if np.any(a < lo) or np.any(a > hi):
            bad = np.flatnonzero((a < lo) | (a > hi)).tolist()
            raise ValueError(
                f"raw action entries {bad} outside the action space bounds "
                f"[{RAW_GRASP_LOW.tolist()}, {RAW_GRASP_HIGH.tolist()}]"
            )
        return a

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        if self._episode["done"]:
            raise RuntimeError("the episode has ended (one grasp per episode): call reset()")
        grasp_vec = self._action_grasp(action)
        grasp = grasp_from_record(grasp_vec)
        ep = self._episode
        scene = self._scene(ep["mug"])
        centre = self._believed_centre()
        out = execute_grasp(
            scene, grasp, ep["task"], yaw=ep["yaw"], config=self.grasp_config, centre=centre
        )
        ep["done"] = True
        unstable = out.simulation_unstable or simulation_warnings(scene.data)
        reward, parts = self._get_rew(out)
        if unstable:
            # The physics blew up: the outcome means nothing, so it is a failure, and says so.
            gym.logger.warn(
                f"TaskGrasp-v0: the simulation became unstable during the grasp ({unstable}); "
                "the trial is scored as a failure (info['simulation_unstable'])"
            )
            reward, parts = 0.0, {k: 0.0 for k in parts}
        info = self._reset_info()
        info.update(parts)
        info["simulation_unstable"] = unstable
        info.update(
            {
                "is_success": bool(out.success) and not unstable,
                "lifted": bool(out.lifted),
                "lift_height": float(out.lift_height),
                "task_ok": bool(out.task_ok),
                "approach_ok": bool(out.approach_ok),
                "handle_contact": bool(out.handle_contact),
                "lip_contact": bool(out.lip_contact),
                "thumb_ok": bool(out.thumb_ok),
                "disturbance_resisted": out.disturbance_resisted.copy(),
                "contact_fingers": out.contact_fingers,
                "max_tilt_deg": float(out.max_tilt_deg),
                "upright_ok": bool(out.upright_ok),
                "force_closure": bool(out.force_closure),
                "epsilon": float(out.epsilon),
                "reachable": bool(out.info["reachable"]),
                "ik_error": float(out.info["ik_error"]),
                "joint_limit_margin": float(out.info["joint_limit_margin"]),
                "breakaway": tuple(bool(b) for b in out.info["breakaway"]),
                "sim_time": float(out.sim_time),
                "executed_record": grasp_record(
                    ep["task"], ep["obj"].dims, grasp, out.strain_gauge
                ),
            }
        )
        return self._obs(), float(reward), True, False, info

    def _get_rew(self, out: Any) -> tuple[float, dict[str, float]]:
        lift = 0.5 * float(out.lifted)
        task = 0.25 * float(out.lifted and out.task_ok and out.upright_ok)
        dist = (
            0.25 * out.disturbance_fraction
            if self.grasp_config.disturbance_scale > 0
            else (0.25 * float(out.lifted))
        )
        parts = {"reward_lift": lift, "reward_task": task, "reward_disturbance": float(dist)}
        return lift + task + float(dist), parts

    def render(self) -> np.ndarray | None:
        if not can_render(self.render_mode, self._episode is not None):
            return None
        return self._scene(self._episode["mug"]).render(*self.render_size)

    def close(self) -> None:
        for sc in self._scenes.values():
            sc.close()
        self._scenes.clear()
        self._touch_scenes.close()

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_scenes"] = OrderedDict()  # MuJoCo models/data and GL contexts are rebuilt on demand
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        ep = self._episode
        if ep is not None:  # rebuild the scene in its state after reset
            scene = self._scene(ep["mug"])
            _set_physics(scene, ep["friction"], ep["mass_scale"])
            _rest_state(scene, ep["yaw"])
