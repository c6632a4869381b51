"""Which object an episode explores, at what scale and where: the episode's object distribution.

:class:`ObjectSampler` draws one :class:`Placement` per reset from the env's ``np_random``: an
object spec (a built-in name or a mesh path) uniformly from the list, a size multiplier from
``scale_range``, and with ``randomize_pose`` a yaw in [0, 2 pi) and a +-2 cm offset on the table.
``reset(options=...)`` may fix any of them. Everything is checked when the sampler is built, so a
bad object name or mesh fails before the first episode.

A split of the object suite (``"suite:train"``, ``"suite:val"``, ``"suite:test"``; see
:mod:`tactile_envs.objects.suite`) is one entry of the list that stands for all its ids: when it
is drawn, an id of the split is drawn too (uniformly, from the same generator), and the placement
names that one object (``"suite:<id>"``). Each suite object is read from the disk cache (built and
cached on first use), so an episode on a new object costs a file read and a scene build.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..objects import ShapeObject, make_object
from ..objects.suite import parse_suite_spec, suite_ids
from ..validation import finite_float, positive_float

__all__ = ["MAX_POSITION_OFFSET", "OBJECT_SIZE_RANGE", "ObjectSampler", "Placement"]

#: Largest object extents (m) that the arm's workspace takes, and the smallest a fingertip can
#: resolve.
OBJECT_SIZE_RANGE = (0.02, 0.4)
#: Largest ``position_offset`` (m, per axis) from the default object position.
MAX_POSITION_OFFSET = 0.1
#: Offset range (m, per axis) of ``randomize_pose``.
RANDOM_OFFSET = 0.02


@dataclass(frozen=True)
class Placement:
    """One episode's object: ``spec`` scaled by ``scale``, turned by ``yaw`` (rad) about the
    vertical and moved by ``offset`` (m, on the table) from the default position."""

    spec: str
    scale: float
    yaw: float
    offset: np.ndarray

    @property
    def key(self) -> tuple[str, float]:
        """What identifies the object's geometry (the scene is built once per key)."""
        return (self.spec, round(self.scale, 6))


@dataclass(frozen=True)
class ObjectSampler:
    """The distribution of objects and placements (see the module docstring)."""

    specs: tuple[str, ...]
    size: float | None = None
    object_kwargs: dict[str, Any] = field(default_factory=dict)
    scale_range: tuple[float, float] | None = None
    randomize_pose: bool = False

    @classmethod
    def create(
        cls,
        specs: str | Sequence[str],
        *,
        size: float | None = None,
        object_kwargs: dict[str, Any] | None = None,
        scale_range: tuple[float, float] | None = None,
        randomize_pose: bool = False,
    ) -> ObjectSampler:
        """A validated sampler (names, sizes and ranges checked, every object built once)."""
        names = [specs] if isinstance(specs, str) else list(specs)
        if not names or not all(isinstance(s, str) for s in names):
            raise ValueError(
                f"object must be a name, a mesh path, or a list of them, got {specs!r}"
            )
        if object_kwargs is not None and not isinstance(object_kwargs, dict):
            raise ValueError(f"object_kwargs must be a dict or None, got {object_kwargs!r}")
        if size is not None:
            size = positive_float(size, "object_size")
            check_object_size(size, "object_size")
        if scale_range is not None:
            lo, hi = (float(v) for v in scale_range)
            if not (0 < lo <= hi):
                raise ValueError(
                    f"scale_range must be (lo, hi) with 0 < lo <= hi, got {scale_range!r}"
                )
            scale_range = (lo, hi)
        sampler = cls(tuple(names), size, dict(object_kwargs or {}), scale_range, randomize_pose)
        for s in sampler.specs:  # fail early on unknown names, with the list of known ones
            if _suite_split(s) is not None:
                continue  # a split: its name is checked; its objects are built when drawn
            sampler.make_object(Placement(s, 1.0, 0.0, np.zeros(2)))
        return sampler

    def sample(self, rng: np.random.Generator, options: dict[str, Any]) -> Placement:
        """Draw a placement; ``options`` (``object``, ``yaw``, ``position_offset``) override it.

        Unknown option keys raise ``ValueError``; used keys are removed from ``options``.
        """
        spec = options.pop("object", None)
        if spec is None:
            spec = self.specs[int(rng.integers(len(self.specs)))]
        split = _suite_split(spec)
        if split is not None:
            ids = suite_ids(split)
            spec = f"suite:{ids.start + int(rng.integers(len(ids)))}"
        scale = 1.0 if self.scale_range is None else float(rng.uniform(*self.scale_range))
        yaw, offset = 0.0, np.zeros(2)
        if self.randomize_pose:
            yaw = float(rng.uniform(0.0, 2 * np.pi))
            offset = rng.uniform(-RANDOM_OFFSET, RANDOM_OFFSET, size=2)
        if "yaw" in options:
            yaw = finite_float(options.pop("yaw"), "yaw")
        if "position_offset" in options:
            offset = position_offset(options.pop("position_offset"))
        if options:
            raise ValueError(
                f"unknown reset option(s) {sorted(options)}; allowed: object, yaw, position_offset"
            )
        return Placement(spec, scale, yaw, offset)

    def make_object(self, placement: Placement) -> ShapeObject:
        """The placement's object in its resting frame, at its scaled size."""
        obj = make_object(placement.spec, size=self.size, **self.object_kwargs)
        if placement.scale != 1.0:
            size = float(obj.extent.max()) * placement.scale
            obj = make_object(placement.spec, size=size, **self.object_kwargs)
        check_object_size(float(obj.extent.max()), f"object {placement.spec!r} size")
        return obj


def _suite_split(spec: Any) -> str | None:
    """The split named by ``spec`` (``"suite:train"`` -> ``"train"``), else None (checked)."""
    if not isinstance(spec, str) or not spec.strip().lower().startswith("suite:"):
        return None
    split, object_id = parse_suite_spec(spec)
    return split if object_id is None else None


def check_object_size(size: float, name: str) -> None:
    """Raise ``ValueError`` unless ``size`` (m) lies in :data:`OBJECT_SIZE_RANGE`."""
    lo, hi = OBJECT_SIZE_RANGE
    if not lo <= size <= hi:
        raise ValueError(f"{name} must be between {lo} and {hi} m (largest extent), got {size!r}")


def position_offset(value: Any) -> np.ndarray:
    """A table offset: 2 finite numbers within +-:data:`MAX_POSITION_OFFSET` m."""
    try:
        off = np.asarray(value, dtype=np.float64).reshape(2)
    except (TypeError, ValueError):
        raise ValueError(f"position_offset must be 2 numbers (m), got {value!r}") from None
    if not np.all(np.isfinite(off)) or np.any(np.abs(off) > MAX_POSITION_OFFSET):
        raise ValueError(
            f"position_offset must be 2 finite numbers within +-{MAX_POSITION_OFFSET} m "
            f"(the arm's reach around the default position), got {value!r}"
        )
    return off
