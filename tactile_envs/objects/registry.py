"""Object registry: :func:`make_object` by name or mesh path, :func:`list_objects`.

Building an object (marching cubes, decimation, reference points, a mesh SDF grid) takes about a
second, so builds are cached per (name or file, size, options); every call returns its own
:class:`ShapeObject` (read-only arrays shared, a private mesh copy built on demand).
"""

from __future__ import annotations

import copy
import functools
import os
from pathlib import Path
from typing import Any

import numpy as np

from tactile_envs.objects.builtin import BUILTIN_NAMES, build_builtin
from tactile_envs.objects.mesh_io import MESH_SUFFIXES, load_mesh_object
from tactile_envs.objects.mugs import (
    MUG_DIMENSIONS_CM,
    NOVEL_MUGS,
    TRAINING_MUGS,
    make_mug,
    mug_name,
)
from tactile_envs.objects.shape import ShapeObject
from tactile_envs.objects.suite import parse_suite_spec, suite_object

__all__ = ["DEFAULT_OBJECT", "clear_cache", "list_objects", "make_object"]

DEFAULT_OBJECT = "duck"
"""The object of the project's main job (the thesis's rubber duck, Section 3.5.3)."""


def list_objects() -> list[str]:
    """Names :func:`make_object` knows: built-ins, ``"mug"`` (needs ``dims``) and the 11 mugs."""
    return [*BUILTIN_NAMES, "mug", *TRAINING_MUGS, *NOVEL_MUGS]


def _freeze(value: Any) -> Any:
    """A hashable, order-independent form of builder keywords (arrays and lists become tuples)."""
    if isinstance(value, dict):
        return tuple(sorted((k, _freeze(v)) for k, v in value.items()))
    if isinstance(value, np.ndarray):
        return _freeze(value.tolist())
    if isinstance(value, (list, tuple)):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def _thaw(frozen: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    return dict(frozen)


@functools.lru_cache(maxsize=64)
def _build(
    kind: str, key: Any, size: float | None, options: tuple[tuple[str, Any], ...]
) -> ShapeObject:
    kwargs = _thaw(options)
    if kind == "builtin":
        return build_builtin(key, size, **kwargs)
    if kind == "suite":
        return suite_object(key, size)
    if kind == "mug":
        name, dims = key
        return make_mug(dims, name=name, **kwargs)
    path = key[0]
    return load_mesh_object(path, 0.15 if size is None else size, **kwargs)


def clear_cache() -> None:
    """Forget all cached builds."""
    _build.cache_clear()


def _normalise(name: str) -> str:
    return "_".join(name.strip().lower().replace("-", " ").split())


def _looks_like_path(spec: str | os.PathLike[str]) -> bool:
    if isinstance(spec, os.PathLike):
        return True
    return spec.lower().endswith(MESH_SUFFIXES) or os.sep in spec or Path(spec).is_file()


def _fresh(obj: ShapeObject) -> ShapeObject:
    out = copy.copy(obj)
    out.__dict__.pop("mesh", None)
    out.info = copy.deepcopy(obj.info)
    return out


def make_object(
    spec: str | os.PathLike[str], size: float | None = None, **kwargs: Any
) -> ShapeObject:
    """Build an object by registry name or from a mesh file.

    ``spec`` is a built-in name (``"sphere"``, ``"ellipsoid"``, ``"rounded_box"``, ``"cylinder"``,
    ``"torus"``, ``"duck"``, ``"teapot"``), a mug name (``"mug_thermos"``, ``"Donald duck"``,
    ``"mug_stormtrooper"``, ...; see :data:`TRAINING_MUGS`, :data:`NOVEL_MUGS`), ``"mug"`` with
    ``dims=(L, W, H)`` in cm, or the path of an OBJ/STL/PLY file (:func:`load_mesh_object`).
    ``"suite:<id>"`` is one object of the procedural suite (:mod:`tactile_envs.objects.suite`;
    ``"suite:<split>:<id>"`` also checks the id's split; a split alone, ``"suite:train"``, is a
    distribution that ``TactileExploration-v0`` samples per reset, not one object).
    ``size`` (m) is the largest extent (built-ins, suite objects and files; mugs keep their true
    dimensions).
    Other keywords go to the builder (e.g. ``n_points``, ``seed``, ``max_faces``, a primitive's
    dimensions, ``repair`` and ``up_axis`` for files).
    """
    if size is not None:
        size = float(size)
        if not np.isfinite(size) or size <= 0:
            raise ValueError(f"size must be a positive number of metres or None, got {size!r}")
    if not isinstance(spec, (str, os.PathLike)):
        raise TypeError(f"spec must be an object name or a mesh path, got {type(spec).__name__}")
    options = _freeze(kwargs)
    try:
        hash(options)
    except TypeError:
        raise TypeError(f"object options must be hashable values, got {kwargs!r}") from None
    name = "" if isinstance(spec, os.PathLike) else _normalise(spec)
    if name.startswith("suite:"):
        split, object_id = parse_suite_spec(name)
        if object_id is None:
            raise ValueError(
                f"{spec!r} is a split of the object suite, not one object: pass it as the env's "
                "object (sampled per reset) or name one id, e.g. 'suite:123'"
            )
        if kwargs:
            raise ValueError(
                f"suite objects take no builder options (only size), got {sorted(kwargs)}"
            )
        return _fresh(_build("suite", object_id, size, ()))
    known = name in list_objects() or mug_name(name) in MUG_DIMENSIONS_CM
    if not known and _looks_like_path(spec):
        path = Path(spec).expanduser()
        stamp = (path.stat().st_mtime_ns, path.stat().st_size) if path.is_file() else None
        key = (str(path.resolve()) if path.exists() else str(path), stamp)
        return _fresh(_build("file", key, size, options))
    if name in BUILTIN_NAMES:
        return _fresh(_build("builtin", name, size, options))
    if name == "mug" or mug_name(name) in MUG_DIMENSIONS_CM:
        if size is not None:
            raise ValueError(
                f"mugs keep their true dimensions; got size={size!r}. Use make_object('mug', "
                "dims=(L, W, H)) for other dimensions"
            )
        if name == "mug":
            opts = dict(kwargs)
            if "dims" not in opts:
                raise ValueError("make_object('mug') needs dims=(L, W, H) in cm (Table 4.5)")
            dims = tuple(
                float(d) for d in np.asarray(opts.pop("dims"), dtype=np.float64).reshape(-1)
            )
            return _fresh(_build("mug", ("mug", dims), None, _freeze(opts)))
        if "dims" in kwargs:
            raise ValueError(f"{spec!r} has fixed dims {MUG_DIMENSIONS_CM[mug_name(name)]} cm")
        full = mug_name(name)
        return _fresh(_build("mug", (full, MUG_DIMENSIONS_CM[full]), None, options))
    raise ValueError(
        f"unknown object {spec!r}; known objects: {', '.join(list_objects())}, or a mesh file path"
    )
