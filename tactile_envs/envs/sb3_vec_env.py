"""Stable-Baselines3 ``VecEnv`` over a Gymnasium 1.x ``VectorEnv`` (batched training with SB3).

SB3 and rl-zoo3 step a :class:`stable_baselines3.common.vec_env.VecEnv` (obs-only ``reset``,
``step_async``/``step_wait``, per-env ``infos`` list, ``terminal_observation``); Gymnasium 1.x
vector envs (``gym.make_vec``, :class:`gymnasium.vector.SyncVectorEnv`, a batched env behind a
``vector_entry_point``) step all sub-envs at once and return batched info dicts with ``_key``
masks. :class:`SB3VecEnv` translates between the two for *any* ``VectorEnv``:

* ``reset()`` returns the observation only (a dict of ``(num_envs, ...)`` arrays for ``Dict``
  spaces) and keeps the unbatched reset infos in ``reset_infos``; ``seed(s)`` is used at the next
  ``reset`` (sub-env ``i`` gets ``s + i``), as SB3 does;
* ``dones = terminated | truncated``; ``infos[i]`` is env ``i``'s step info, with
  ``"TimeLimit.truncated"`` (``truncated and not terminated``) on every step and, when env ``i``
  is done, ``"terminal_observation"`` (its final observation, unbatched) and ``"episode"``
  (``{"r", "l", "t"}``, only then, as SB3's ``Monitor`` writes it);
* autoreset: ``SAME_STEP`` vector envs report the final observation and info in
  ``info["final_obs"]``/``info["final_info"]`` and the returned observation already starts the
  next episode; ``NEXT_STEP`` and ``DISABLED`` vector envs are reset right after a done step with
  ``reset(options={"reset_mask": dones})`` (Gymnasium >= 1.1 sync/async vector envs support it);
* ``get_attr``/``set_attr``/``env_method``/``env_is_wrapped`` reach the vector env itself first
  (an attribute of the vector env is returned once per sub-env), then its sub-envs where it has
  them (``SyncVectorEnv.envs``, ``AsyncVectorEnv.call``); ``env_method("action_masks")`` on a
  vector env with a batched ``action_masks()`` (``(num_envs, K)``) returns its rows, so
  ``sb3_contrib``'s ``MaskablePPO`` (``get_action_masks``) works on both kinds.

Rewards are clipped to ``[-reward_clip, reward_clip]`` when it is given, then multiplied by
``reward_scale`` (the batched counterpart of :class:`tactile_envs.wrappers.ScaleReward` and its
``clip``); ``episode["r"]`` is the return *before* clipping and scaling, as
SB3's ``Monitor`` records it under rl-zoo3's ``env_wrapper`` (``Monitor`` is inside the
wrappers there), so ``rollout/ep_rew_mean`` compares across single-env and batched runs.

rl-zoo3 (2.9.2) has two hooks for a custom vec env, and both are provided:

* ``vec_env_wrapper`` in a hyperparameter file (the only one a ``--conf-file`` can choose):
  :func:`batched_vec_env` receives the ``DummyVecEnv`` rl-zoo3 built, reads the env id, kwargs and
  wrappers from it, closes it and returns the batched env (``scripts/configs/ppo_batched.yml``);
* ``ExperimentManager.default_vec_env_cls`` (a class attribute, ``make_vec_env``'s
  ``vec_env_cls``): :class:`BatchedTactileExplorationVecEnv` takes the thunk list, uses its length
  as ``num_envs`` and builds one single env from ``thunks[0]`` to read the kwargs and wrappers
  (``scripts/train.py --batched`` sets it).

The single-env wrappers of an ``env_wrapper`` list are translated: ``ScaleReward`` becomes
``reward_scale`` (and its ``clip`` ``reward_clip``), ``Monitor`` is the adapter's own episode
bookkeeping, a ``TimeLimit`` other than the registered one becomes ``max_episode_steps``.
``EndOnTouchError`` wraps each sub-env of the sync vector env; the batched env needs no wrapper:
it catches an exception of one slot's step itself and ends that episode (truncated, reward 0,
``info["error"]``), which is what ``EndOnTouchError`` does for the unexecutable-approach
``ValueError`` (the batched env does it for *any* exception of a step, so it hides more than
the wrapper would).
:attr:`SB3VecEnv.step_errors` counts such steps (a non-empty ``info["error"]`` or an
``info["touch_error"]``). Any other wrapper is refused.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices

from tactile_envs.wrappers import check_reward_clip, check_reward_scale

__all__ = [
    "DEFAULT_ENV_ID",
    "VECTORIZATION_MODES",
    "BatchedTactileExplorationVecEnv",
    "SB3VecEnv",
    "batched_vec_env",
    "unbatch_info",
]

#: The env the batched classes build by default.
DEFAULT_ENV_ID = "TactileExploration-v0"
#: How :class:`BatchedTactileExplorationVecEnv` vectorises: the registered batched env
#: (``gym.make_vec(..., vectorization_mode="vector_entry_point")``) or a
#: ``SyncVectorEnv(autoreset_mode=SAME_STEP)`` of single envs.
VECTORIZATION_MODES = ("vector_entry_point", "sync")

#: Keys of a SAME_STEP vector info that are not per-env step infos.
_FINAL_KEYS = frozenset({"final_obs", "final_info", "_final_obs", "_final_info"})
#: Single-env wrappers (entry points of ``EnvSpec.additional_wrappers``) the batched env replaces.
_MONITOR = "stable_baselines3.common.monitor:Monitor"
_SCALE_REWARD = "tactile_envs.wrappers:ScaleReward"
_END_ON_TOUCH_ERROR = "tactile_envs.wrappers:EndOnTouchError"
_KNOWN_WRAPPERS = (_MONITOR, _SCALE_REWARD, _END_ON_TOUCH_ERROR)


def unbatch_info(info: dict[str, Any], index: int) -> dict[str, Any]:
    """Env ``index``'s entries of a Gymnasium batched info dict.

    ``_key`` mask entries are dropped and ``key`` is kept only where its mask is True; nested
    dicts are unbatched the same way; ``final_obs``/``final_info`` (and masks) are left out.
    """
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key in _FINAL_KEYS or (key.startswith("_") and key[1:] in info):
            continue
        mask = info.get(f"_{key}")
        if mask is not None and not bool(np.asarray(mask)[index]):
            continue
        if isinstance(value, dict):
            out[key] = unbatch_info(value, index)
        elif isinstance(value, (np.ndarray, list, tuple)) and len(value) > index:
            out[key] = value[index]
        else:  # a scalar shared by all sub-envs
            out[key] = value
    return out


def _copy_obs(obs: Any) -> Any:
    """A copy of a (batched or single) observation: SB3 keeps the last one across a step."""
    if isinstance(obs, dict):
        return {k: np.array(v, copy=True) for k, v in obs.items()}
    return np.array(obs, copy=True)


def _obs_at(obs: Any, index: int) -> Any:
    """Sub-env ``index``'s observation of a batched observation (a copy)."""
    if isinstance(obs, dict):
        return {k: np.array(v[index], copy=True) for k, v in obs.items()}
    return np.array(obs[index], copy=True)


def _final_obs_at(final_obs: Any, index: int) -> Any:
    """Sub-env ``index``'s final observation: ``final_obs`` is an object array of single
    observations (Gymnasium's sync/async vector envs) or a batched observation."""
    if isinstance(final_obs, np.ndarray) and final_obs.dtype == object:
        return _copy_obs(final_obs[index])
    return _obs_at(final_obs, index)


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a Gymnasium 1.x ``VectorEnv`` (see the module docstring).

    ``vector_env`` must declare ``metadata["autoreset_mode"]`` (``SAME_STEP``, ``NEXT_STEP`` or
    ``DISABLED``; the last two need ``reset(options={"reset_mask": ...})``). ``reward_scale``
    multiplies the rewards SB3 sees, after clipping them to ``[-reward_clip, reward_clip]`` when
    that is given (see :class:`tactile_envs.wrappers.ScaleReward` for why). ``track_episodes``
    (default) writes ``info["episode"]`` on done steps (unless the sub-env's own ``Monitor``
    already did) and answers
    ``env_is_wrapped(Monitor)`` with True, as SB3's ``evaluate_policy`` expects of an env that
    reports episodes; with ``track_episodes=False`` wrap it in SB3's ``VecMonitor`` instead.
    """

    def __init__(
        self,
        vector_env: gym.vector.VectorEnv,
        *,
        reward_scale: float = 1.0,
        reward_clip: float | None = None,
        track_episodes: bool = True,
    ) -> None:
        if not isinstance(vector_env, gym.vector.VectorEnv):
            raise ValueError(
                f"vector_env must be a gymnasium.vector.VectorEnv, got {type(vector_env).__name__}"
            )
        mode = vector_env.metadata.get("autoreset_mode")
        if mode is None:
            raise ValueError(
                f"vector_env {vector_env!r} has no metadata['autoreset_mode']; allowed: "
                f"{[m.value for m in AutoresetMode]} (SAME_STEP needs no per-env reset)"
            )
        try:
            self.autoreset_mode = AutoresetMode(mode)
        except ValueError:
            raise ValueError(
                f"vector_env metadata['autoreset_mode'] is {mode!r}; allowed: "
                f"{[m.value for m in AutoresetMode]}"
            ) from None
        self.venv = vector_env
        self.reward_scale = check_reward_scale(reward_scale, "reward_scale")
        self.reward_clip = check_reward_clip(reward_clip, "reward_clip")
        self.track_episodes = bool(track_episodes)
        #: sub-env steps that failed and were cut (non-empty ``info["error"]``, or
        #: ``info["touch_error"]`` of :class:`tactile_envs.wrappers.EndOnTouchError`)
        self.step_errors = 0
        n = int(vector_env.num_envs)
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(n, dtype=np.float64)
        self._lengths = np.zeros(n, dtype=np.int64)
        self._t_start = time.time()
        super().__init__(n, vector_env.single_observation_space, vector_env.single_action_space)

    # ------------------------------------------------------------------ stepping
    def reset(self) -> Any:
        """Reset every sub-env (with the seeds of :meth:`seed` and options of ``set_options``,
        then forgotten); returns the batched observation and fills ``reset_infos``."""
        seeds = self._seeds
        if seeds[0] is None:
            seed: int | list[int | None] | None = None
        elif all(s == seeds[0] + i for i, s in enumerate(seeds)):
            seed = int(seeds[0])  # what the vector env's reset(seed=s) gives sub-env i: s + i
        else:
            seed = list(seeds)
        options = self._options[0]
        if any(o != options for o in self._options):
            raise ValueError(
                f"reset options must be the same for every sub-env of a vector env, got "
                f"{self._options!r}"
            )
        obs, info = self.venv.reset(seed=seed, options=dict(options) if options else None)
        self.reset_infos = [unbatch_info(info, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return _copy_obs(obs)

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions of the next :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every sub-env; ``(obs, rewards, dones, infos)`` in SB3's conventions."""
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async(actions)")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, info = self.venv.step(actions)
        terminated = np.asarray(terminated, dtype=bool).reshape(self.num_envs)
        truncated = np.asarray(truncated, dtype=bool).reshape(self.num_envs)
        dones = terminated | truncated
        raw = np.asarray(rewards, dtype=np.float64).reshape(self.num_envs)
        self._returns += raw
        self._lengths += 1
        per_env = [unbatch_info(info, i) for i in range(self.num_envs)]
        infos = per_env
        terminal: dict[int, Any] = {}
        if dones.any():
            if self.autoreset_mode == AutoresetMode.SAME_STEP:
                infos, terminal = self._same_step_finals(info, per_env, dones)
            else:
                for i in np.flatnonzero(dones):
                    terminal[int(i)] = _obs_at(obs, int(i))
                obs, reset_info = self.venv.reset(options={"reset_mask": dones.copy()})
                for i in np.flatnonzero(dones):
                    self.reset_infos[int(i)] = unbatch_info(reset_info, int(i))
        now = time.time()
        for i, step_info in enumerate(infos):
            if step_info.get("error") or "touch_error" in step_info:
                self.step_errors += 1
            step_info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            if dones[i]:
                step_info["terminal_observation"] = terminal[i]
                if self.track_episodes and "episode" not in step_info:
                    step_info["episode"] = {
                        "r": round(float(self._returns[i]), 6),
                        "l": int(self._lengths[i]),
                        "t": round(now - self._t_start, 6),
                    }
                self._returns[i] = 0.0
                self._lengths[i] = 0
        if self.reward_clip is not None:
            raw = np.clip(raw, -self.reward_clip, self.reward_clip)
        scaled = (raw * self.reward_scale).astype(np.float32)
        return _copy_obs(obs), scaled, dones, infos

    def _same_step_finals(
        self, info: dict[str, Any], per_env: list[dict[str, Any]], dones: np.ndarray
    ) -> tuple[list[dict[str, Any]], dict[int, Any]]:
        """SAME_STEP: a done env's step info and final obs are in ``final_info``/``final_obs``;
        its top-level info is the reset info of the next episode."""
        if "final_obs" not in info:
            raise RuntimeError(
                f"the SAME_STEP vector env reported done envs {np.flatnonzero(dones).tolist()} "
                "without info['final_obs']"
            )
        final_obs = info["final_obs"]
        has_final = np.asarray(info.get("_final_obs", dones), dtype=bool)
        final_info = info.get("final_info", {})
        infos = list(per_env)
        terminal: dict[int, Any] = {}
        for i in np.flatnonzero(dones):
            i = int(i)
            if not has_final[i]:
                raise RuntimeError(f"sub-env {i} is done but info['_final_obs'][{i}] is False")
            terminal[i] = _final_obs_at(final_obs, i)
            self.reset_infos[i] = per_env[i]
            infos[i] = unbatch_info(final_info, i)
        return infos, terminal

    # ------------------------------------------------------------------ seeding and rendering
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seeds ``seed + i`` for sub-env ``i``, used at the next :meth:`reset` (SB3's rule;
        ``None``: a random base seed)."""
        return super().seed(seed)

    def get_images(self) -> Sequence[np.ndarray | None]:
        """The vector env's frames, one per sub-env (``render_mode="rgb_array"``)."""
        frames = self.venv.render()
        if frames is None:
            return [None] * self.num_envs
        return list(frames)

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()

    # ------------------------------------------------------------------ attributes and methods
    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return [int(i) for i in indices]

    def _sub_envs(self) -> list[gym.Env] | None:
        envs = getattr(self.venv, "envs", None)
        return list(envs) if isinstance(envs, (list, tuple)) else None

    def _vector_attr(self, name: str) -> tuple[bool, Any]:
        """``(found, value)`` of an attribute of the vector env itself (single spaces for
        ``observation_space``/``action_space``, as SB3 means them)."""
        if name == "observation_space":
            return True, self.venv.single_observation_space
        if name == "action_space":
            return True, self.venv.single_action_space
        try:
            return True, getattr(self.venv, name)
        except AttributeError:
            return False, None

    def _all_sub_envs(self, what: str, idx: list[int]) -> None:
        if idx != list(range(self.num_envs)):
            raise ValueError(
                f"{what} on sub-envs {idx}: {type(self.venv).__name__} reaches all its sub-envs "
                "at once; use indices=None"
            )

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """``attr_name`` of the vector env (once per index), else of each indexed sub-env."""
        idx = self._indices(indices)
        found, value = self._vector_attr(attr_name)
        if found:
            return [value] * len(idx)
        envs = self._sub_envs()
        if envs is not None:
            return [envs[i].get_wrapper_attr(attr_name) for i in idx]
        if hasattr(self.venv, "get_attr"):
            self._all_sub_envs(f"get_attr({attr_name!r})", idx)
            return list(self.venv.get_attr(attr_name))
        raise AttributeError(f"{type(self.venv).__name__} has no attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set ``attr_name`` on the vector env if it has it, else on each indexed sub-env."""
        idx = self._indices(indices)
        spaces = ("observation_space", "action_space")
        if attr_name not in spaces and self._vector_attr(attr_name)[0]:
            self._all_sub_envs(f"set_attr({attr_name!r}) of the vector env", idx)
            setattr(self.venv, attr_name, value)
            return
        envs = self._sub_envs()
        if envs is not None:
            for i in idx:
                envs[i].set_wrapper_attr(attr_name, value)
            return
        if hasattr(self.venv, "set_attr"):
            self._all_sub_envs(f"set_attr({attr_name!r})", idx)
            self.venv.set_attr(attr_name, value)
            return
        raise AttributeError(f"{type(self.venv).__name__} cannot set {attr_name!r}")

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call ``method_name`` per sub-env.

        ``action_masks`` of a vector env that has it is called once and split into its rows (one
        ``(K,)`` mask per index); other methods run on each indexed sub-env where the vector env
        has sub-envs, else once on the vector env (its result repeated per index).
        """
        idx = self._indices(indices)
        vector_method = getattr(self.venv, method_name, None)
        if method_name == "action_masks" and callable(vector_method):
            masks = np.asarray(vector_method(*method_args, **method_kwargs), dtype=bool)
            if masks.ndim < 1 or masks.shape[0] != self.num_envs:
                raise ValueError(
                    f"{type(self.venv).__name__}.action_masks() has shape {masks.shape}; a "
                    f"vector env's masks must be (num_envs={self.num_envs}, K)"
                )
            return [masks[i] for i in idx]
        envs = self._sub_envs()
        if envs is not None:
            return [
                envs[i].get_wrapper_attr(method_name)(*method_args, **method_kwargs) for i in idx
            ]
        if hasattr(self.venv, "call"):
            self._all_sub_envs(f"env_method({method_name!r})", idx)
            return list(self.venv.call(method_name, *method_args, **method_kwargs))
        if callable(vector_method):
            self._all_sub_envs(f"env_method({method_name!r}) of the vector env", idx)
            return [vector_method(*method_args, **method_kwargs)] * len(idx)
        raise AttributeError(f"{type(self.venv).__name__} has no method {method_name!r}")

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Whether each indexed sub-env is wrapped in ``wrapper_class`` (``Monitor``: True when
        the adapter tracks episodes; a vector env without sub-envs: False)."""
        idx = self._indices(indices)
        if self.track_episodes and wrapper_class is Monitor:
            return [True] * len(idx)
        envs = self._sub_envs()
        if envs is None:
            return [False] * len(idx)
        return [is_wrapped(envs[i], wrapper_class) for i in idx]

    def __repr__(self) -> str:
        return (
            f"SB3VecEnv({self.venv!r}, reward_scale={self.reward_scale}, "
            f"reward_clip={self.reward_clip})"
        )


# ---------------------------------------------------------------------- the batched env for SB3
def _env_settings(spec: gym.envs.registration.EnvSpec, attr: Callable[[str], Any]) -> dict:
    """Env id, kwargs, reward scale and clip and EndOnTouchError of a single env's spec (its
    wrappers translated; ``attr(name)`` reads ``ScaleReward``'s ``scale`` and ``clip``)."""
    kwargs = dict(spec.kwargs)
    kwargs.pop("render_mode", None)  # SB3's make_vec_env asks for rgb_array; training never renders
    names = [w.entry_point for w in spec.additional_wrappers]
    unknown = [n for n in names if n not in _KNOWN_WRAPPERS]
    if unknown:
        raise ValueError(
            f"single-env wrappers {unknown} have no batched counterpart; allowed in env_wrapper: "
            f"{list(_KNOWN_WRAPPERS)}"
        )
    if names.count(_SCALE_REWARD) > 1:
        raise ValueError(f"ScaleReward appears {names.count(_SCALE_REWARD)} times; allowed: once")
    registered = gym.spec(spec.id).max_episode_steps
    if spec.max_episode_steps is not None and spec.max_episode_steps != registered:
        kwargs["max_episode_steps"] = spec.max_episode_steps
    return {
        "env_id": spec.id,
        "env_kwargs": kwargs,
        "reward_scale": attr("scale") if _SCALE_REWARD in names else 1.0,
        "reward_clip": attr("clip") if _SCALE_REWARD in names else None,
        "end_on_touch_error": _END_ON_TOUCH_ERROR in names,
    }


def _check_mode(mode: str, allowed: Iterable[str], what: str) -> str:
    allowed = tuple(allowed)
    if mode not in allowed:
        raise ValueError(f"{what} must be one of {list(allowed)}, got {mode!r}")
    return mode


class BatchedTactileExplorationVecEnv(SB3VecEnv):
    """SB3 ``VecEnv`` of the batched ``TactileExploration-v0`` (or a sync vector env of it).

    The ``vec_env_cls`` of SB3's ``make_vec_env`` (rl-zoo3's
    ``ExperimentManager.default_vec_env_cls``): ``env_fns`` are make_vec_env's thunks; only their
    number is used as ``num_envs`` with ``vectorization_mode="vector_entry_point"``, and
    ``env_fns[0]()`` is built once (milliseconds after the first env of a process) and closed, to
    read the env id, kwargs and wrappers (``ScaleReward`` -> ``reward_scale``, see the module
    docstring). Without ``env_fns``, give ``num_envs`` and ``env_kwargs``.

    ``vectorization_mode="sync"`` builds a ``SyncVectorEnv(autoreset_mode=SAME_STEP)`` instead:
    of the thunks themselves (their wrappers apply per sub-env), else of
    ``gym.make(env_id, **env_kwargs)`` (wrapped in ``EndOnTouchError`` if
    ``end_on_touch_error``). ``reward_scale`` and ``reward_clip`` (default: the probed
    ``ScaleReward``'s ``scale`` and ``clip``, else 1 and none) transform the rewards.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]] | None = None,
        *,
        num_envs: int | None = None,
        env_kwargs: dict[str, Any] | None = None,
        env_id: str = DEFAULT_ENV_ID,
        vectorization_mode: str = "vector_entry_point",
        reward_scale: float | None = None,
        reward_clip: float | None = None,
        end_on_touch_error: bool = False,
        track_episodes: bool = True,
    ) -> None:
        mode = _check_mode(vectorization_mode, VECTORIZATION_MODES, "vectorization_mode")
        if env_fns is not None:
            env_fns = list(env_fns)
            if not env_fns or (num_envs is not None and num_envs != len(env_fns)):
                raise ValueError(
                    f"env_fns must be a non-empty list of thunks (num_envs={num_envs!r}), got "
                    f"{len(env_fns)} thunks"
                )
            num_envs = len(env_fns)
        bad = isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer))
        if bad or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1 (or env_fns), got {num_envs!r}")
        num_envs = int(num_envs)
        self.vectorization_mode = mode
        if mode == "sync" and env_fns is not None:
            vector_env = gym.vector.SyncVectorEnv(env_fns, autoreset_mode=AutoresetMode.SAME_STEP)
            scale = 1.0 if reward_scale is None else reward_scale
            self.env_id = vector_env.envs[0].spec.id if vector_env.envs[0].spec else env_id
            self.env_kwargs = dict(env_kwargs or {})
        else:
            if env_fns is not None and env_kwargs is None:
                probe = env_fns[0]()
                try:
                    settings = _env_settings(probe.spec, probe.get_wrapper_attr)
                finally:
                    probe.close()
                env_id, env_kwargs = settings["env_id"], settings["env_kwargs"]
                end_on_touch_error = settings["end_on_touch_error"]
                if reward_scale is None:
                    reward_scale = settings["reward_scale"]
                if reward_clip is None:
                    reward_clip = settings["reward_clip"]
            self.env_id, self.env_kwargs = env_id, dict(env_kwargs or {})
            scale = 1.0 if reward_scale is None else reward_scale
            vector_env = _make_vector_env(
                env_id, num_envs, mode, self.env_kwargs, bool(end_on_touch_error)
            )
        #: whether EndOnTouchError was asked for (sync: it wraps each sub-env; the batched env
        #: cuts a failed step's episode by itself)
        self.end_on_touch_error = bool(end_on_touch_error)
        try:
            super().__init__(
                vector_env,
                reward_scale=scale,
                reward_clip=reward_clip,
                track_episodes=track_episodes,
            )
        except BaseException:
            vector_env.close()
            raise


def _make_vector_env(
    env_id: str, num_envs: int, mode: str, env_kwargs: dict[str, Any], end_on_touch_error: bool
) -> gym.vector.VectorEnv:
    if mode == "vector_entry_point":
        if gym.spec(env_id).vector_entry_point is None:
            raise ValueError(
                f"{env_id!r} has no vector_entry_point registered (the batched env is not "
                "available); allowed: vectorization_mode='sync' (a SyncVectorEnv of single envs)"
            )
        return gym.make_vec(
            env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_kwargs
        )

    def make_one() -> gym.Env:
        env = gym.make(env_id, **env_kwargs)
        if end_on_touch_error:
            from tactile_envs.wrappers import EndOnTouchError

            env = EndOnTouchError(env)
        return env

    return gym.vector.SyncVectorEnv([make_one] * num_envs, autoreset_mode=AutoresetMode.SAME_STEP)


def batched_vec_env(
    venv: VecEnv, vectorization_mode: str = "auto", track_episodes: bool = True
) -> VecEnv:
    """rl-zoo3 ``vec_env_wrapper``: replace the vec env rl-zoo3 built with the batched env.

    Reads the env id, kwargs and wrappers of ``venv``'s first sub-env (``get_attr("spec")``:
    works for ``DummyVecEnv`` and ``SubprocVecEnv``), closes ``venv`` and returns a
    :class:`BatchedTactileExplorationVecEnv` of ``venv.num_envs`` envs. ``vectorization_mode``:
    ``"vector_entry_point"`` (the batched env, an error if it is not registered), ``"sync"``, or
    ``"auto"`` (default: the batched env when registered, else ``venv`` is kept unchanged, with
    a warning). An :class:`SB3VecEnv` (``scripts/train.py --batched``) is returned as it is.

    In a hyperparameter file::

        vec_env_wrapper:
          - tactile_envs.envs.sb3_vec_env.batched_vec_env: {vectorization_mode: auto}
    """
    mode = _check_mode(vectorization_mode, ("auto", *VECTORIZATION_MODES), "vectorization_mode")
    if isinstance(venv, SB3VecEnv):
        return venv
    spec = venv.get_attr("spec", [0])[0]
    if spec is None:
        raise ValueError(f"{type(venv).__name__}'s envs have no EnvSpec; build them with gym.make")
    if mode == "auto":
        if gym.spec(spec.id).vector_entry_point is None:
            warnings.warn(
                f"batched_vec_env: {spec.id!r} has no vector_entry_point registered yet; "
                f"training on rl-zoo3's {type(venv).__name__} of {venv.num_envs} single envs",
                stacklevel=2,
            )
            return venv
        mode = "vector_entry_point"
    settings = _env_settings(spec, lambda name: venv.get_attr(name, [0])[0])
    num_envs = venv.num_envs
    venv.close()
    return BatchedTactileExplorationVecEnv(
        num_envs=num_envs,
        env_kwargs=settings["env_kwargs"],
        env_id=settings["env_id"],
        vectorization_mode=mode,
        reward_scale=settings["reward_scale"],
        reward_clip=settings["reward_clip"],
        end_on_touch_error=settings["end_on_touch_error"],
        track_episodes=track_episodes,
    )
