"""Learned touch-selection policies: a saved stable-baselines3 model behind the :class:`Policy` API.

:class:`LearnedPolicy` wraps a PPO / A2C / MaskablePPO / DQN / SAC / TD3 model trained by
``scripts/train.py`` so that ``scripts/evaluate.py`` and :func:`policies.run_episode` compare it
with the hand-coded thesis policies on the same objects and seeds (``"learned:PATH"`` in
:func:`policies.make_policy`). The algorithm is read from the manifest that ``train.py`` writes
next to the model (``NAME.json`` beside ``NAME.zip``); without a manifest each known algorithm is
tried in turn.

Actions are deterministic by default (argmax of the logits or Q-values; the mean action of a
continuous policy) and invalid candidates (``obs["candidate_mask"] == 0``) are never chosen,
whatever the algorithm: the logits are masked here, not only inside the network.

:class:`LearnedGraspPlanner` turns a ``TaskGrasp-v0`` model (one codebook grasp per episode) into a
grasp planner (:class:`policies.grasping.GraspPlanner`) for ``scripts/evaluate_grasp.py``: for a
trial (mug, task, yaw) it builds the env's own observation and returns the chosen codebook grasp's
record, so it is scored on the same trials and by the same physics as the SOM, k-means and
nearest-neighbour planners.

Models built on :class:`policies.extractors.CandidateSetExtractor` are size-agnostic: the shared
per-candidate scorer and the adaptive grid pooling accept any K and R, so a model trained at
K=32, R=16 can be run on an env with K=64, R=24 (``size_agnostic`` is then True). Any other
model must see exactly the observation space it was trained on, else :meth:`LearnedPolicy.load`
raises ``ValueError`` naming the mismatch.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from tactile_envs.io import read_pair_manifest

from .exploration import Policy
from .grasping.planner import GraspPlanner, fit_to_trial

__all__ = [
    "LearnedGraspPlanner",
    "LearnedPolicy",
    "load_sb3_model",
    "read_manifest",
    "sb3_algorithms",
]


def sb3_algorithms() -> dict[str, type]:
    """The stable-baselines3 (and, if installed, sb3-contrib) algorithms by config name."""
    from stable_baselines3 import A2C, DQN, PPO, SAC, TD3

    algos: dict[str, type] = {"ppo": PPO, "a2c": A2C, "dqn": DQN, "sac": SAC, "td3": TD3}
    try:
        from sb3_contrib import MaskablePPO

        algos["maskable_ppo"] = MaskablePPO
    except ImportError:  # pragma: no cover - optional dependency
        pass
    return algos


def _model_paths(path: str | os.PathLike) -> tuple[Path, Path]:
    p = Path(path)
    if p.suffix == ".json":
        return p.with_suffix(".zip"), p
    if p.suffix != ".zip":
        p = p.with_name(p.name + ".zip")
    return p, p.with_suffix(".json")


def read_manifest(path: str | os.PathLike, *, verify: bool = True) -> dict[str, Any] | None:
    """The manifest beside a model (``NAME.json`` for ``NAME.zip``), or None if there is none.

    With ``verify`` (default) the model file's SHA-256 must equal the manifest's ``model_sha256``,
    else ``ValueError`` naming the file and both hashes; ``verify=False`` skips that check with a
    loud warning. A manifest that is not valid JSON raises ``ValueError`` naming it (see
    :func:`tactile_envs.io.read_pair_manifest`).
    """
    zpath, mpath = _model_paths(path)
    return read_pair_manifest(zpath, mpath, verify=verify)


def _check_zip(zpath: Path) -> None:
    """``ValueError`` naming ``zpath`` unless it is an intact stable-baselines3 archive.

    A truncated file may still parse as a zip: the ``.pth`` members are zips themselves, and
    ``zipfile`` then finds an inner archive's directory; so SB3's ``data`` member must be listed.
    """
    damaged = f"model file {str(zpath)!r} is not a readable stable-baselines3 model (damaged or "
    try:
        with zipfile.ZipFile(zpath) as zf:
            names = zf.namelist()
            bad = zf.testzip()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        raise ValueError(f"{damaged}truncated .zip: {exc})") from None
    if "data" not in names:
        raise ValueError(f"{damaged}truncated: the archive has no 'data' member)")
    if bad is not None:
        raise ValueError(f"{damaged}truncated: the archive member {bad!r} fails its CRC check)")


def _rl_zoo3_schedules(zpath: Path) -> dict[str, Any] | None:
    """Stand-ins for a model's pickled rl-zoo3 schedules where rl-zoo3 is not installed.

    A hyperparameter file's ``lin_3e-4`` is saved in the model as ``rl_zoo3.utils`` code, which an
    install without the ``train`` extra cannot unpickle. Acting does not use the schedules: they
    are loaded as constants (0.0; ``clip_range_vf``: None) with a warning, and training the model
    further needs rl-zoo3. None when nothing needs replacing.
    """
    import importlib.util

    if importlib.util.find_spec("rl_zoo3") is not None:
        return None
    import base64
    import json
    import warnings

    with zipfile.ZipFile(zpath) as zf:
        data = json.loads(zf.read("data"))
    keys = sorted(
        key
        for key, item in data.items()
        if isinstance(item, dict)
        and b"rl_zoo3" in base64.b64decode(str(item.get(":serialized:", "")))
    )
    if not keys:
        return None
    warnings.warn(
        f"{zpath.name}: rl-zoo3 is not installed: its schedules {keys} load as constants "
        "(acting is unaffected; to train this model further install the 'train' extra)",
        stacklevel=3,
    )
    return {key: None if key == "clip_range_vf" else 0.0 for key in keys}


def load_sb3_model(
    path: str | os.PathLike,
    *,
    algo: str | None = None,
    device: str = "cpu",
    verify: bool = True,
) -> tuple[Any, dict[str, Any] | None]:
    """Load a saved SB3 model; the algorithm comes from ``algo``, the manifest, or by trying.

    ``verify`` checks the model against the manifest's SHA-256 (see :func:`read_manifest`);
    ``verify=False`` skips that check with a loud warning. A damaged or truncated model file
    raises ``ValueError`` naming it.
    """
    zpath, _ = _model_paths(path)
    if not zpath.is_file():
        raise ValueError(f"no saved model at {str(zpath)!r}")
    manifest = read_manifest(zpath, verify=verify)
    _check_zip(zpath)
    custom_objects = _rl_zoo3_schedules(zpath)
    algos = sb3_algorithms()
    name = algo or (manifest or {}).get("algo")
    if name is not None:
        if name not in algos:
            raise ValueError(f"algo must be one of {sorted(algos)}, got {name!r}")
        try:
            return algos[name].load(zpath, device=device, custom_objects=custom_objects), manifest
        except (AssertionError, KeyError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise ValueError(
                f"could not load model file {str(zpath)!r} as {name!r}: {type(exc).__name__}: {exc}"
            ) from None
    errors = []
    for key, cls in algos.items():
        try:
            return cls.load(zpath, device=device, custom_objects=custom_objects), manifest
        except Exception as e:
            errors.append(f"{key}: {type(e).__name__}")
    raise ValueError(f"could not load {str(zpath)!r} with any of {sorted(algos)} ({errors})")


class LearnedPolicy(Policy):
    """A trained SB3 model as a :class:`Policy` (``act(obs) -> action``).

    Parameters
    ----------
    model:
        A stable-baselines3 (or sb3-contrib) model.
    action_space:
        The env's action space (checked against the model's).
    seed:
        Seed of the generator used when ``deterministic=False`` (sampling from the logits).
    deterministic:
        Greedy actions (default) or sampled ones.
    manifest:
        The training manifest, kept for reference (``self.manifest``).
    """

    name = "learned"

    def __init__(
        self,
        model: Any,
        action_space: spaces.Space | None = None,
        seed: int | None = None,
        *,
        deterministic: bool = True,
        manifest: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(action_space if action_space is not None else model.action_space, seed)
        self.model = model
        self.deterministic = bool(deterministic)
        self.manifest = manifest
        self._candidate_net = _has_candidate_extractor(model)
        model_space = model.action_space
        if isinstance(model_space, spaces.Discrete) != isinstance(
            self.action_space, spaces.Discrete
        ):
            raise ValueError(
                f"model action space {model_space} does not match the env's {self.action_space} "
                "(candidate models need action_type='candidate', point models 'point')"
            )
        if isinstance(model_space, spaces.Box) and model_space.shape != self.action_space.shape:
            raise ValueError(
                f"model action shape {model_space.shape} != env action shape "
                f"{self.action_space.shape}"
            )

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        env: Any = None,
        seed: int | None = None,
        *,
        algo: str | None = None,
        deterministic: bool = True,
        device: str = "cpu",
        torch_threads: int | None = 1,
        verify: bool = True,
    ) -> LearnedPolicy:
        """Load ``path`` (``NAME.zip`` or its manifest ``NAME.json``) for ``env`` (optional).

        With ``env`` the observation and action spaces are checked. ``torch_threads=1`` (like
        the env's ``blas_threads=1``) keeps inference from fighting parallel episodes for cores;
        ``None`` leaves torch's setting alone. ``verify`` (default) checks the model file against
        the manifest's ``model_sha256`` and raises ``ValueError`` naming the file and both hashes
        on a mismatch; ``verify=False`` skips the check with a loud warning.
        """
        if torch_threads is not None:
            import torch

            torch.set_num_threads(int(torch_threads))
        model, manifest = load_sb3_model(path, algo=algo, device=device, verify=verify)
        action_space = env.action_space if env is not None else None
        policy = cls(model, action_space, seed, deterministic=deterministic, manifest=manifest)
        if env is not None:
            policy.check_observation_space(env.observation_space)
        return policy

    @classmethod
    def for_env(  # type: ignore[override]
        cls, env: Any, seed: int | None = None, *, path: str | os.PathLike, **kwargs: Any
    ) -> LearnedPolicy:
        """:meth:`load` ``path`` for ``env`` (the :class:`Policy` factory signature)."""
        return cls.load(path, env=env, seed=seed, **kwargs)

    @property
    def size_agnostic(self) -> bool:
        """True when the model accepts any K and R (a CandidateSetExtractor model)."""
        return self._candidate_net

    def check_observation_space(self, space: spaces.Space) -> None:
        """Raise ``ValueError`` if observations of ``space`` cannot be fed to the model."""
        ms = self.model.observation_space
        if not isinstance(space, spaces.Dict) or not isinstance(ms, spaces.Dict):
            if space != ms:
                raise ValueError(f"env observation space {space} != model's {ms}")
            return
        missing = sorted(set(ms.spaces) - set(space.spaces))
        if missing:
            raise ValueError(f"env observations lack key(s) {missing} that the model needs")
        if self._candidate_net and isinstance(self.model.action_space, spaces.Discrete):
            return  # any K and R
        for key, sub in ms.spaces.items():
            if space[key].shape != sub.shape:
                raise ValueError(
                    f"obs[{key!r}] has shape {space[key].shape} but the model was trained on "
                    f"{sub.shape} (only CandidateSetExtractor models accept other K and R)"
                )

    # -- acting ---------------------------------------------------------------------------
    def act(self, obs: dict[str, np.ndarray]) -> Any:
        """The model's action for one env observation (masked candidates never chosen).

        Discrete actions without ``obs["candidate_mask"]`` (``TaskGrasp-v0``) are all valid.
        """
        if isinstance(self.model.action_space, spaces.Box):
            action, _ = self.model.predict(obs, deterministic=self.deterministic)
            a = np.asarray(action, dtype=np.float32).reshape(self.action_space.shape)
            return np.clip(a, self.action_space.low, self.action_space.high)
        logits = self.logits(obs)
        if "candidate_mask" not in obs:  # e.g. TaskGrasp-v0: every codebook grasp is valid
            mask = np.ones(len(logits), dtype=bool)
        else:
            mask = np.asarray(obs["candidate_mask"]).astype(bool).reshape(-1)
        if len(mask) != len(logits):
            raise ValueError(
                f"obs['candidate_mask'] has {len(mask)} entries but the model scored "
                f"{len(logits)} candidates"
            )
        if not mask.any():
            mask = np.ones_like(mask)
        z = np.where(mask, logits, -np.inf)
        if self.deterministic:
            return int(np.argmax(z))
        p = np.exp(z - z.max())
        return int(self.rng.choice(len(z), p=p / p.sum()))

    def logits(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Unmasked-by-this-wrapper logits (PPO family) or Q-values (DQN) of the K candidates."""
        import torch

        policy = self.model.policy
        if self._candidate_net:
            from .extractors import candidate_logits

            return candidate_logits(policy, obs)[0].cpu().numpy().astype(np.float64)
        self.check_observation_space_of(obs)
        obs_t, _ = policy.obs_to_tensor(obs)
        with torch.no_grad():
            if hasattr(policy, "q_net"):
                out = policy.q_net(obs_t)
            else:
                out = policy.get_distribution(obs_t).distribution.logits
        return out[0].cpu().numpy().astype(np.float64)

    def check_observation_space_of(self, obs: dict[str, np.ndarray]) -> None:
        ms = self.model.observation_space
        for key, sub in ms.spaces.items():
            if key not in obs:
                raise ValueError(f"observation lacks key {key!r} that the model needs")
            if np.shape(obs[key]) != sub.shape:
                raise ValueError(
                    f"obs[{key!r}] has shape {np.shape(obs[key])}, the model expects {sub.shape}"
                )

    def choose(self, **_: Any) -> int:
        raise NotImplementedError(
            "LearnedPolicy needs the env observation (grids, touches); use act(obs)"
        )

    def __repr__(self) -> str:
        algo = (self.manifest or {}).get("algo", type(self.model).__name__)
        return f"LearnedPolicy(algo={algo!r}, deterministic={self.deterministic})"


def _has_candidate_extractor(model: Any) -> bool:
    from .extractors import CandidateSetExtractor

    policy = model.policy
    fe = (
        policy.q_net.features_extractor
        if hasattr(policy, "q_net")
        else getattr(policy, "features_extractor", None)
    )
    return isinstance(fe, CandidateSetExtractor) and fe.include_scores


class LearnedGraspPlanner(GraspPlanner):
    """A ``TaskGrasp-v0`` model as a grasp planner: trial -> 25-number grasp record (Eq. 4.5).

    ``plan_trial({"mug": name, "task": name, "yaw": rad})`` resets a private ``TaskGraspEnv``
    with those options (so the observation, psi^T one-hot, psi^O dims and the handle direction,
    is exactly what the model saw in training), asks the policy for a codebook index and returns
    that codebook grasp. The env is built with the codebook of the training manifest (the shipped
    one by default); its size must equal the model's ``Discrete`` action space.
    """

    name = "learned"

    def __init__(self, policy: LearnedPolicy, env_kwargs: dict[str, Any] | None = None) -> None:
        from tactile_envs.envs.task_grasp import TaskGraspEnv

        kwargs = dict(env_kwargs or {})
        kwargs.pop("action_type", None)
        kwargs.setdefault("mugs", "novel")
        self.env = TaskGraspEnv(action_type="codebook", **kwargs)
        model_space = policy.model.action_space
        if not isinstance(model_space, spaces.Discrete) or model_space.n != self.env.action_space.n:
            raise ValueError(
                f"the model's action space {model_space} does not match the codebook's "
                f"{self.env.action_space}: train it on TaskGrasp-v0 with the same codebook"
            )
        policy.check_observation_space(self.env.observation_space)
        self.policy = policy

    @classmethod
    def load(
        cls, path: str | os.PathLike, env_kwargs: dict[str, Any] | None = None, **kwargs: Any
    ) -> LearnedGraspPlanner:
        """Load a model (``NAME.zip`` / ``NAME.json``); env kwargs default to the manifest's.

        The manifest's ``env_id`` (any version of ``TaskGrasp``) gives the kwargs its id
        registers (``TaskGrasp-v0``: the thesis codebook), its ``env_kwargs`` those it was made
        with; the training ``mugs`` is replaced by ``env_kwargs``' (default ``"novel"``): only
        the codebook and the task set matter for planning.
        """
        policy = LearnedPolicy.load(path, **kwargs)
        manifest = policy.manifest or {}
        trained = _registered_kwargs(manifest.get("env_id"), path)
        trained.update(manifest.get("env_kwargs") or {})
        base = {k: v for k, v in trained.items() if k in ("codebook", "tasks")}
        planner = cls(policy, {**base, **(env_kwargs or {})})
        planner._source = (str(path), env_kwargs, kwargs)
        return planner

    def __reduce__(self) -> tuple:
        # Pickled (e.g. to evaluation workers) as "load it again from its file".
        source = getattr(self, "_source", None)
        if source is None:
            raise TypeError("only a LearnedGraspPlanner made by LearnedGraspPlanner.load pickles")
        path, env_kwargs, kwargs = source
        return (_load_grasp_planner, (path, env_kwargs, kwargs))

    def choose_index(self, trial: dict[str, Any]) -> int:
        """The codebook index the model picks for ``trial`` (mug, task, yaw).

        The model sees the env's observation of the trial; a trial with perceived
        ``object_dims`` / ``handle_direction`` (:mod:`policies.grasping.planner`) has those
        put in place of the true ones.
        """
        options = {k: trial[k] for k in ("mug", "task", "yaw") if k in trial}
        obs, _ = self.env.reset(seed=0, options=options)
        for key in ("object_dims", "handle_direction"):
            if key in trial:
                obs[key] = np.asarray(trial[key], dtype=np.float32).reshape(3)
        return int(self.policy.act(obs))

    def plan_trial(self, trial: dict[str, Any]) -> np.ndarray:
        """The 25-number record of the chosen codebook grasp (task, dims, psi^G, gauges), fitted
        to the trial's mug as its env would fit it (``adapt_grasps`` of the env kwargs, default
        True: :func:`policies.grasping.planner.fit_to_trial`)."""
        record = np.asarray(self.env.codebook_records[self.choose_index(trial)], dtype=float)
        return fit_to_trial(record, trial) if self.env.adapt_grasps else record.copy()

    def close(self) -> None:
        self.env.close()

    def __repr__(self) -> str:
        return f"LearnedGraspPlanner({self.policy!r}, codebook={self.env.action_space.n} grasps)"


def _registered_kwargs(env_id: Any, path: str | os.PathLike) -> dict[str, Any]:
    """The kwargs a manifest's ``env_id`` registers (a ``TaskGrasp-vN`` id; none: ``{}``)."""
    if env_id is None:
        return {}
    import gymnasium as gym

    import tactile_envs  # noqa: F401  (registers the ids)

    versions = sorted(i for i in gym.registry if i.startswith("TaskGrasp-v"))
    if env_id not in versions:
        raise ValueError(f"{str(path)!r} was trained on {env_id!r}, not {' or '.join(versions)}")
    return dict(gym.spec(env_id).kwargs)


def _load_grasp_planner(
    path: str, env_kwargs: dict[str, Any] | None, kwargs: dict[str, Any]
) -> LearnedGraspPlanner:
    return LearnedGraspPlanner.load(path, env_kwargs, **kwargs)
