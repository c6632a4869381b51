"""Module-scoped fixtures of simulated scenes, one line per object in a test module."""

from __future__ import annotations

import pytest


def scene_fixture(object_name: str, fixture_name: str):
    """A module-scoped fixture ``fixture_name`` yielding ``(scene, obj)`` for a registered object
    (``tactile_envs.sim.build_scene``); the scene is closed after the module's tests."""

    @pytest.fixture(scope="module", name=fixture_name)
    def _scene():
        from tactile_envs.objects import make_object
        from tactile_envs.sim import build_scene

        obj = make_object(object_name)
        scene = build_scene(obj)
        yield scene, obj
        scene.close()

    return _scene
