"""One mug of the grasp tasks by name: the thesis's mugs, family mugs, users' mug meshes.

``TaskGrasp-v0``, the grasp datasets and the planners name a mug by one string: a registry name
of the thesis's mugs (``"mug_sushi"``, Tables 4.5/4.7), ``"suite:<id>"`` for a mug of the mug
families (:mod:`tactile_envs.objects.mug_families`; in the grasp tasks ``suite:`` always means
the mug families, not the exploration object suite), or the path of a mug mesh file
(:mod:`tactile_envs.objects.mug_mesh`). :func:`mug_key` turns such a name into a hashable key,
:func:`grasp_mug` builds the object, :func:`mug_label` gives the name back.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from tactile_envs.objects.mesh_io import MESH_SUFFIXES
from tactile_envs.objects.mug_families import family_mug, parse_mug_suite_spec
from tactile_envs.objects.mug_mesh import load_mug_mesh
from tactile_envs.objects.mugs import NOVEL_MUGS, TRAINING_MUGS, make_mug, mug_name

__all__ = ["grasp_mug", "mug_key", "mug_label"]


def mug_key(name: Any) -> Any:
    """Cache key of one mug: a registry name, ``("suite", id)`` or ``("file", path)``."""
    if isinstance(name, os.PathLike):
        return _mug_file(name)
    if not isinstance(name, str):
        raise TypeError(f"mug names must be strings or paths, got {name!r}")
    if name.strip().lower().startswith("suite:"):
        split, mug_id = parse_mug_suite_spec(name)
        if mug_id is None:
            raise ValueError(f"{name!r} is a split of family mugs, not one mug: use 'suite:<id>'")
        return ("suite", mug_id)
    key = mug_name(name)
    if key in TRAINING_MUGS + NOVEL_MUGS:
        return key
    if name.lower().endswith(MESH_SUFFIXES) or Path(name).expanduser().is_file():
        return _mug_file(name)
    raise ValueError(
        f"unknown mug {name!r}; known mugs: {TRAINING_MUGS + NOVEL_MUGS} (or 'training', "
        f"'novel', 'procedural', 'suite:<split>', 'suite:<id>', a mug mesh file path)"
    )


def _mug_file(name: str | os.PathLike[str]) -> tuple[str, str]:
    path = Path(name).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"mug mesh file {str(name)!r} does not exist")
    return ("file", str(path))


def mug_label(key: Any) -> str:
    if isinstance(key, str):
        return key
    if key[0] == "suite":
        return f"suite:{key[1]}"
    if key[0] == "file":
        return key[1]
    return "procedural"


def grasp_mug(name: Any) -> Any:
    """The mug object of a name or key (:func:`mug_key`); ``(L, W, H)`` metres: a procedural
    mug of the thesis's generator."""
    key = name if isinstance(name, tuple) else mug_key(name)
    if key[0] == "suite" and len(key) == 2:
        return family_mug(key[1])
    if key[0] == "file" and len(key) == 2:
        return load_mug_mesh(key[1])
    if isinstance(key, tuple):
        return make_mug(key, units="m", name="mug_procedural")
    from tactile_envs.objects import make_object

    return make_object(key)
