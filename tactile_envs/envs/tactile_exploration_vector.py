"""``TactileExploration-v0`` as one batched :class:`gymnasium.vector.VectorEnv` in one process.

``gym.make_vec("TactileExploration-v0", num_envs=N, vectorization_mode="vector_entry_point",
**kwargs)`` returns :class:`TactileExplorationVectorEnv`: N episodes stepped together, their
observations written in place into preallocated (N, ...) arrays.

What is shared and what is per episode: every episode is an
:class:`~tactile_envs.envs.TactileExplorationEnv` slot (its own object, GPIS posterior,
:class:`~tactile_envs.exploration.ExplorationTask` and ``np_random``), so the episode logic has
one implementation, and slot i seeded ``s + i`` gives exactly what a single env seeded ``s + i``
gives. The batch adds what a stack of wrapped single envs (``SyncVectorEnv``) repeats per env and
per step: the ``TimeLimit``, order-enforcing and checker wrappers (``truncated`` is computed here
from ``max_episode_steps``), the BLAS thread limit (entered once per batch step, not N times), the
copies of every observation into a fresh batch (written in place), and, with ``workers > 1``,
the slots are stepped by a thread pool (numpy, scipy and scikit-image release the GIL in their
array kernels). Ray touches need no robot scene (a reset costs a file read and the initial
touches); physics touches run per slot, each with its own scene.

Gymnasium 1.x conventions: ``metadata["autoreset_mode"]`` is ``AutoresetMode.SAME_STEP`` by
default (a finished episode is reset in the same step; its last observation and info are in
``info["final_obs"]`` / ``info["final_info"]`` with the ``_final_obs`` / ``_final_info`` masks)
or ``NEXT_STEP`` (``autoreset_mode="next_step"``: the step after a finished one ignores that
slot's action and returns the reset observation with reward 0). ``info`` holds one array per key
with a ``_key`` mask. ``reset(seed=s)`` seeds slot i with ``s + i``; ``options={"reset_mask":
mask}`` resets only some slots.

A failure inside one episode (an exception from its touch, estimate or object) is caught: that
slot's step is reported as truncated with reward 0 and ``info["error"]`` (a string; ``""`` in
the other slots), and the slot is reset as any finished episode (with ``SAME_STEP`` the error
is in both ``info`` and ``info["final_info"]``); the other slots are untouched.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from copy import deepcopy
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from tactile_envs.threads import blas_limit
from tactile_envs.validation import positive_int

from .arguments import grid_memory
from .tactile_exploration import TactileExplorationEnv

__all__ = ["MAX_BATCH_MEMORY", "TactileExplorationVectorEnv"]

#: The most memory the batch's posterior grids may take before ``num_envs`` is refused (bytes):
#: half the machine's memory where it can be read, else 16 GiB.
try:
    MAX_BATCH_MEMORY = int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2)
except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
    MAX_BATCH_MEMORY = 16 * 2**30


_AUTORESET_MODES = {"samestep": AutoresetMode.SAME_STEP, "nextstep": AutoresetMode.NEXT_STEP}


class TactileExplorationVectorEnv(VectorEnv):
    """N ``TactileExploration-v0`` episodes stepped as one batch (see the module docstring).

    Parameters
    ----------
    num_envs:
        Number of episodes N (>= 1). Refused when the batch's grids would need more than
        :data:`MAX_BATCH_MEMORY`, with the memory it would need.
    max_episode_steps:
        Steps after which an episode is truncated (``make_vec`` passes the registered 50);
        ``None``: only ``touch_budget`` ends an episode.
    render_mode:
        ``None`` or ``"rgb_array"`` (``render()`` returns one frame per slot).
    autoreset_mode:
        ``"same_step"`` (default) or ``"next_step"`` (:class:`gymnasium.vector.AutoresetMode`).
    copy:
        Return fresh observation arrays (default); ``False`` returns the batch's own buffers,
        overwritten by the next step (as ``SyncVectorEnv(copy=False)``).
    workers:
        Threads that step the slots (1: in the calling thread). On this project's 2-core
        reference machine 2 workers were measured against 1 in ``scripts/bench_env.py``.
    **kwargs:
        The single env's arguments (:class:`~tactile_envs.envs.TactileExplorationEnv`), the same
        for every slot; ``blas_threads`` applies to the whole batch step.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        num_envs: int,
        *,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.SAME_STEP,
        workers: int = 1,
        blas_threads: int | None = 1,
        copy: bool = True,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        mode = _AUTORESET_MODES.get(
            autoreset_mode.lower().replace("_", "") if isinstance(autoreset_mode, str) else None,
            autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else None,
        )
        if mode not in (AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP):
            raise ValueError(
                "autoreset_mode must be AutoresetMode.SAME_STEP or NEXT_STEP ('same_step', "
                f"'next_step'), got {autoreset_mode!r}"
            )
        if max_episode_steps is not None:
            max_episode_steps = positive_int(max_episode_steps, "max_episode_steps", minimum=1)
        self.workers = positive_int(workers, "workers", minimum=1)
        if blas_threads is not None:
            blas_threads = positive_int(blas_threads, "blas_threads", minimum=1)
        self.blas_threads = blas_threads
        # The batch enters the BLAS limit once per step; the slots run inside it.
        first = TactileExplorationEnv(render_mode=render_mode, blas_threads=None, **kwargs)
        need = int(num_envs) * grid_memory(first.R, first.max_touches)
        if need > MAX_BATCH_MEMORY:
            first.close()
            per = grid_memory(first.R, first.max_touches)
            raise ValueError(
                f"num_envs={num_envs} at R={first.R} needs about {need / 2**30:.1f} GiB for the "
                f"posterior grids ({per / 2**20:.0f} MiB per episode); the limit is "
                f"{MAX_BATCH_MEMORY / 2**30:.1f} GiB (num_envs <= {MAX_BATCH_MEMORY // per})"
            )
        self.envs = [first] + [
            TactileExplorationEnv(render_mode=render_mode, blas_threads=None, **kwargs)
            for _ in range(int(num_envs) - 1)
        ]
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._obs = {
            key: np.zeros((self.num_envs, *space.shape), dtype=space.dtype)
            for key, space in self.single_observation_space.spaces.items()
        }
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._done = np.zeros(self.num_envs, dtype=bool)  # NEXT_STEP: reset at the next step
        self._started = False
        self.copy = bool(copy)
        self._pool: ThreadPoolExecutor | None = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset every slot (or those of ``options["reset_mask"]``); slot i gets ``seed + i``."""
        seeds = self._seeds(seed)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({self.num_envs},) "
                    f"with at least one True, got {mask!r}"
                )
        if not self._started and not mask.all():
            raise RuntimeError("the first reset must reset every slot (no reset_mask)")
        idx = np.flatnonzero(mask)
        with blas_limit(self.blas_threads):
            results = self._map(lambda i: self._reset_slot(i, seeds[i], options), idx)
        infos: dict[str, Any] = {}
        for i, (obs, info) in zip(idx, results, strict=True):
            self._write(i, obs)
            infos = self._add_info(infos, info, int(i))
        self._elapsed[idx] = 0
        self._done[idx] = False
        self._started = True
        return self._copy_obs(), infos

    def step(
        self, actions: Any
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every slot with its action (batched like ``action_space``)."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        acts = self._check_actions(actions)
        with blas_limit(self.blas_threads):
            results = self._map(lambda i: self._step_slot(i, acts[i]), range(self.num_envs))
        rewards = np.zeros(self.num_envs, dtype=np.float64)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        for i, (obs, reward, term, trunc, info, final) in enumerate(results):
            rewards[i], terminated[i], truncated[i] = reward, term, trunc
            if final is not None:
                infos = self._add_info(infos, final, i)
            self._write(i, obs)
            infos = self._add_info(infos, info, i)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._done = terminated | truncated
        return self._copy_obs(), rewards, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray | None, ...] | None:
        """One frame per slot (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        """Close every slot's renderers and scenes, and the thread pool."""
        for env in self.envs:
            env.close()
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def action_masks(self) -> np.ndarray:
        """(N, K) valid-candidate masks (``sb3_contrib.MaskablePPO``)."""
        return np.stack([env.action_masks() for env in self.envs])

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call (or read) ``name`` on every slot's env: a tuple of N results."""
        out = []
        for env in self.envs:
            attr = getattr(env, name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """``name`` of every slot's env."""
        return tuple(getattr(env, name) for env in self.envs)

    def set_attr(self, name: str, values: Any) -> None:
        """Set ``name`` on every slot's env (a list of N values, or one value for all)."""
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"need {self.num_envs} values for {name!r}, got {len(values)}")
        for env, value in zip(self.envs, values, strict=True):
            setattr(env, name, value)

    # ------------------------------------------------------------------ slots
    def _reset_slot(
        self, i: int, seed: int | None, options: dict[str, Any]
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        return self.envs[i].reset(seed=seed, options=dict(options))

    def _step_slot(self, i: int, action: Any) -> tuple:
        env = self.envs[i]
        if self._done[i]:  # NEXT_STEP: this step is the reset
            obs, info = env.reset()
            self._elapsed[i] = 0
            return obs, 0.0, False, False, info, None
        try:
            obs, reward, term, trunc, info = env.step(action)
            info["error"] = ""
        except Exception as exc:  # one episode's failure must not end the others
            obs, reward, term, trunc = self._last_obs(i), 0.0, False, True
            info = {"error": f"{type(exc).__name__}: {exc}"}
        self._elapsed[i] += 1
        if self.max_episode_steps is not None and self._elapsed[i] >= self.max_episode_steps:
            trunc = True
        final = None
        if (term or trunc) and self.autoreset_mode == AutoresetMode.SAME_STEP:
            final = {"final_obs": obs, "final_info": info}
            obs, reset_info = env.reset()
            info = {**reset_info, "error": info["error"]}  # the failure stays visible here too
            self._elapsed[i] = 0
        return obs, float(reward), bool(term), bool(trunc), info, final

    def _last_obs(self, i: int) -> dict[str, np.ndarray]:
        return {key: arr[i].copy() for key, arr in self._obs.items()}

    # ------------------------------------------------------------------ helpers
    def _map(self, fn: Any, indices: Any) -> list:
        indices = list(indices)
        if self.workers == 1 or len(indices) < 2:
            return [fn(i) for i in indices]
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="tactile-vec")
        return list(self._pool.map(fn, indices))

    def _seeds(self, seed: int | list[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(
                f"seed must be an int, None or a list of {self.num_envs} seeds, got {seed!r}"
            )
        return seeds

    def _check_actions(self, actions: Any) -> np.ndarray:
        # Checked whole here, so that an exception inside a slot is that episode's failure.
        a = np.asarray(actions)
        single = self.single_action_space
        if isinstance(single, spaces.Discrete):
            ok = a.shape == (self.num_envs,) and np.issubdtype(a.dtype, np.integer)
            if not ok or np.any((a < 0) | (a >= single.n)):
                raise ValueError(
                    f"actions must be an integer array of shape ({self.num_envs},) with one "
                    f"candidate index in [0, {single.n}) per episode, got {a!r} (shape "
                    f"{a.shape}, dtype {a.dtype})"
                )
            return a
        shape = (self.num_envs, *single.shape)
        real = np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)
        if a.shape != shape or not real or not np.all(np.isfinite(a)):
            raise ValueError(
                f"actions must be finite real numbers of shape {shape} (one point in [-1, 1]^3 "
                f"per episode), got shape {a.shape} and dtype {a.dtype}"
            )
        if np.any(np.abs(a) > 1.0 + 1e-6):
            raise ValueError(f"point actions must lie in [-1, 1]^3, got {a.tolist()}")
        return a

    def _write(self, i: int, obs: dict[str, np.ndarray]) -> None:
        for key, arr in self._obs.items():
            arr[i] = obs[key]

    def _copy_obs(self) -> dict[str, np.ndarray]:
        return deepcopy(self._obs) if self.copy else self._obs

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_pool": None}

    def __repr__(self) -> str:
        return (
            f"TactileExplorationVectorEnv(num_envs={self.num_envs}, R={self.envs[0].R}, "
            f"K={self.envs[0].K}, autoreset_mode={self.autoreset_mode.value!r})"
        )
