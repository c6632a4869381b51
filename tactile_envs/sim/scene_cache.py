"""A bounded cache of MuJoCo scenes and their touch executors, one per object (LRU)."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Hashable
from typing import Any

from tactile_envs.sim.scene import Scene, build_scene
from tactile_envs.sim.touch import TouchExecutor

__all__ = ["SceneCache"]


class SceneCache:
    """Scenes built by :func:`build_scene`, each with a ``"ray"`` executor (noise-free, for
    look-ahead) and the ``"own"`` executor of the given touch model and contact noise.

    At most ``maxsize`` scenes are kept; the least recently used one is closed (its renderers
    released) when a new one would exceed that. Pickling drops the scenes (they are rebuilt).
    """

    def __init__(self, maxsize: int, touch_model: str = "ray", contact_noise: float = 0.0) -> None:
        self.maxsize = int(maxsize)
        self.touch_model = touch_model
        self.contact_noise = float(contact_noise)
        self._scenes: OrderedDict[Hashable, tuple[Scene, dict[str, TouchExecutor]]] = OrderedDict()

    def __len__(self) -> int:
        return len(self._scenes)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._scenes

    def get(self, key: Hashable, obj: Any) -> tuple[Scene, dict[str, TouchExecutor]]:
        """The scene of ``obj`` under ``key`` (built on first use) and its executors."""
        if key in self._scenes:
            self._scenes.move_to_end(key)
            return self._scenes[key]
        scene = build_scene(obj)
        ray = TouchExecutor(scene, mode="ray")
        own = ray
        if self.touch_model != "ray" or self.contact_noise > 0.0:
            own = TouchExecutor(scene, mode=self.touch_model, noise_std=self.contact_noise)
        self._scenes[key] = (scene, {"ray": ray, "own": own})
        while len(self._scenes) > self.maxsize:
            _, (old, _) = self._scenes.popitem(last=False)
            old.close()
        return self._scenes[key]

    def close(self) -> None:
        """Close every scene (renderers released) and empty the cache."""
        for scene, _ in self._scenes.values():
            scene.close()
        self._scenes.clear()

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_scenes": OrderedDict()}
