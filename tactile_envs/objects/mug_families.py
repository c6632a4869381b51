"""Mug families: body profiles x handle shapes x sizes, each mug a function of an integer id.

The eleven mugs of Tables 4.5 and 4.7 (:mod:`tactile_envs.objects.mugs`) are all one shape: an
elliptic cylinder with a C-shaped handle. A planner trained on them and tested on "novel" mugs of
the same shape is not tested on novelty. This module generates mugs that really differ:

* **body profile**: ``cylinder``; ``tapered_wide_top`` / ``tapered_wide_bottom`` (a cone frustum,
  the radius changing linearly with height); ``barrel`` (widest at mid height, the radius a
  parabola of the height); ``rounded_square`` (superellipse cross-section, exponent 4: flat sides
  and round corners);
* **handle shape** (a tube of radius ``r_h`` around a centre curve in the x-z plane, on the +x
  side): ``C`` (half ellipse), ``D`` (a straight top bar and outer side over a round lower half:
  superellipse of exponent 6 above the centre, ellipse below), ``square`` (exponent 8: nearly
  straight sides, tight corners), ``ring`` (a closed circular loop touching the wall);
* **gap** between the wall and the inside of the handle: small (12-16 mm, two fingers) or large
  (22-28 mm); **height** of the handle: high (centre at 0.58-0.62 H) or low (0.42-0.46 H);
* **size** of the main body: 6-12 cm across, 8-17 cm tall.

What ``dims`` means here: ``(L, W, H)`` is the main body's bounding box without the handle, L
along the handle direction (+x), W across it, H the height (as in Table 4.5). For a tapered or
barrel body L and W are the widest section's (the top, the bottom or mid height; the section at
the lip is :attr:`FamilyMugObject.lip_radii`); for a rounded-square body they are the side lengths
of the square, not its diagonal. ``body_radii`` is ``(L/2, W/2)``.

Each mug is one analytic signed distance (:class:`FamilyMugField`), meshed by marching cubes at
1 mm like the other mugs, watertight, with every :class:`~tactile_envs.objects.mugs.MugObject`
attribute the grasp scoring uses plus the profile and the handle's centre curve (for the collision
model, :mod:`tactile_envs.sim.mug_collision`).

Splits (:data:`MUG_SUITE_SPLITS`, ids ``0-9999``, :data:`MUG_SUITE_VERSION`): ``train`` ids
0-7999 and ``val`` 8000-8999 draw a profile x handle combination outside
:data:`HELD_OUT_COMBINATIONS` and a size within the training range (:data:`TRAIN_SIZE_RANGE`:
7.8-11.4 cm across, 8.8-15.5 cm tall, the span of Tables 4.5 and 4.7); ``test`` ids 9000-9999 are
either a held-out combination (even ids) or any combination with a size outside the training
range (odd ids: across 6-7.8 or 11.4-12 cm, or tall 8-8.8 or 15.5-17 cm). No test mug shares both
its combination and its size range with a training mug.

Cache: a built mug is stored atomically under ``$TACTILE_ENVS_CACHE/mug_suite/v<version>/``
(beside the object suite's cache, same root and rules, :func:`~tactile_envs.objects.suite.
suite_cache_dir`); a cached mug loads in a few tens of milliseconds, a new one builds in about a
second.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tactile_envs.io import atomic_save_npz, load_versioned_npz
from tactile_envs.objects.builtin import build_analytic_object
from tactile_envs.objects.mugs import MugBodyField, MugObject
from tactile_envs.objects.sdf import Transformed
from tactile_envs.objects.shape import ShapeObject
from tactile_envs.objects.suite import mesh_digest, suite_cache_dir

FloatArray = NDArray[np.float64]

__all__ = [
    "HANDLE_SHAPES",
    "HELD_OUT_COMBINATIONS",
    "MUG_SUITE_SIZE",
    "MUG_SUITE_SPLITS",
    "MUG_SUITE_VERSION",
    "PROFILES",
    "TRAIN_SIZE_RANGE",
    "FamilyMugField",
    "FamilyMugObject",
    "family_mug",
    "family_mug_parameters",
    "make_family_mug",
    "mug_suite_cache_dir",
    "mug_suite_ids",
    "parse_mug_suite_spec",
]

MUG_SUITE_VERSION = 1
"""Version of the family generator; any change of its output bumps it (a new cache folder)."""

PROFILES: tuple[str, ...] = (
    "cylinder",
    "tapered_wide_top",
    "tapered_wide_bottom",
    "barrel",
    "rounded_square",
)
"""Body profiles (module docstring)."""

HANDLE_SHAPES: tuple[str, ...] = ("C", "D", "ring", "square")
"""Handle shapes (module docstring)."""

HELD_OUT_COMBINATIONS: frozenset[tuple[str, str]] = frozenset(
    {
        ("cylinder", "square"),
        ("tapered_wide_top", "ring"),
        ("tapered_wide_bottom", "D"),
        ("barrel", "C"),
        ("rounded_square", "ring"),
    }
)
"""Profile x handle combinations seen only in the test split (each profile once)."""

MUG_SUITE_SIZE = 10000
MUG_SUITE_SPLITS: dict[str, tuple[int, int]] = {
    "train": (0, 8000),
    "val": (8000, 9000),
    "test": (9000, 10000),
}
"""Named splits as half-open id ranges ``[lo, hi)``."""

TRAIN_SIZE_RANGE = {"across": (0.078, 0.114), "height": (0.088, 0.155)}
"""Main-body size range (m) of the train and val splits: L (largest width) and H."""
FULL_SIZE_RANGE = {"across": (0.06, 0.12), "height": (0.08, 0.17)}
"""Size range (m) of every family mug."""

_TRAIN_COMBINATIONS = tuple(
    (p, h) for p in PROFILES for h in HANDLE_SHAPES if (p, h) not in HELD_OUT_COMBINATIONS
)
_HELD_OUT = tuple(sorted(HELD_OUT_COMBINATIONS))
_HANDLE_EXPONENT = {"C": 2.0, "D": 2.0, "square": 8.0}  # D: 6 on its upper half
_KIND = "tactile-envs mug family"
_SPACING = 0.001
_MAX_FACES = 20000
_N_POINTS = 4000


# ---------------------------------------------------------------------------------------------
# Ids, splits, cache
# ---------------------------------------------------------------------------------------------


def _check_id(mug_id: Any) -> int:
    if isinstance(mug_id, bool) or not isinstance(mug_id, int | np.integer):
        raise TypeError(f"mug suite id must be an integer, got {mug_id!r}")
    i = int(mug_id)
    if not 0 <= i < MUG_SUITE_SIZE:
        raise ValueError(f"mug suite id must be in 0-{MUG_SUITE_SIZE - 1}, got {i}")
    return i


def mug_suite_ids(split: str) -> range:
    """The ids of ``split``: ``"train"``, ``"val"``, ``"test"`` or ``"all"``."""
    if split == "all":
        return range(MUG_SUITE_SIZE)
    if split not in MUG_SUITE_SPLITS:
        raise ValueError(
            f"unknown mug suite split {split!r}; allowed: {', '.join(MUG_SUITE_SPLITS)}, all"
        )
    return range(*MUG_SUITE_SPLITS[split])


def parse_mug_suite_spec(spec: str) -> tuple[str, int | None]:
    """``"suite:train"`` -> ``("train", None)``; ``"suite:123"`` -> ``("all", 123)``;
    ``"suite:test:9004"`` -> ``("test", 9004)`` (the id must lie in the split)."""
    parts = str(spec).strip().lower().split(":")
    if parts[0] != "suite" or len(parts) not in (2, 3):
        raise ValueError(
            f"family mugs are named 'suite:<split>', 'suite:<id>' or 'suite:<split>:<id>' "
            f"(splits {', '.join(MUG_SUITE_SPLITS)}), got {spec!r}"
        )
    if len(parts) == 2 and parts[1].isdigit():
        return "all", _check_id(int(parts[1]))
    ids = mug_suite_ids(parts[1])
    if len(parts) == 2:
        return parts[1], None
    if not parts[2].isdigit():
        raise ValueError(f"mug suite id must be a non-negative integer, got {parts[2]!r}")
    i = int(parts[2])
    if i not in ids:
        raise ValueError(
            f"mug suite id {i} is not in split {parts[1]!r}, whose ids are "
            f"{ids.start}-{ids.stop - 1}"
        )
    return parts[1], i


def mug_suite_cache_dir() -> Path:
    """Folder of this generator version's cached mugs (``$TACTILE_ENVS_CACHE`` overrides)."""
    return suite_cache_dir().parent.parent / "mug_suite" / f"v{MUG_SUITE_VERSION}"


def _split_of(i: int) -> str:
    for name, (lo, hi) in MUG_SUITE_SPLITS.items():
        if lo <= i < hi:
            return name
    raise AssertionError(i)  # pragma: no cover - _check_id bounds it


def _outside_training(rng: np.random.Generator) -> tuple[float, float]:
    """(across, height) with at least one of them outside :data:`TRAIN_SIZE_RANGE`."""
    tr, full = TRAIN_SIZE_RANGE, FULL_SIZE_RANGE

    def out(key: str) -> float:
        lo, hi = full[key]
        a, b = tr[key]
        low_share = (a - lo) / ((a - lo) + (hi - b))
        return float(rng.uniform(lo, a) if rng.random() < low_share else rng.uniform(b, hi))

    which = int(rng.integers(3))  # 0: across out, 1: height out, 2: both
    across = out("across") if which in (0, 2) else float(rng.uniform(*tr["across"]))
    height = out("height") if which in (1, 2) else float(rng.uniform(*tr["height"]))
    return across, height


def family_mug_parameters(mug_id: int) -> dict[str, Any]:
    """The parameters of family mug ``mug_id`` (deterministic; module docstring for the rule).

    Keys: ``split``, ``profile``, ``handle``, ``length``, ``width``, ``height`` (main body, m),
    ``wall``, ``bottom``, ``taper`` (narrow / wide radius of a tapered body), ``bulge`` (barrel:
    1 - end radius / mid radius), ``exponent`` (cross-section), ``handle_radius``, ``gap`` (wall
    to the inside of the handle, m), ``gap_kind`` (small/large), ``handle_height`` (high/low),
    ``handle_z`` (centre height), ``handle_half_height``.
    """
    i = _check_id(mug_id)
    rng = np.random.default_rng([0x6D7567, MUG_SUITE_VERSION, i])
    split = _split_of(i)
    if split == "test" and i % 2 == 0:
        profile, handle = _HELD_OUT[int(rng.integers(len(_HELD_OUT)))]
        across, height = (float(rng.uniform(*TRAIN_SIZE_RANGE[k])) for k in ("across", "height"))
    elif split == "test":
        profile, handle = (PROFILES[int(rng.integers(5))], HANDLE_SHAPES[int(rng.integers(4))])
        across, height = _outside_training(rng)
    else:
        profile, handle = _TRAIN_COMBINATIONS[int(rng.integers(len(_TRAIN_COMBINATIONS)))]
        across, height = (float(rng.uniform(*TRAIN_SIZE_RANGE[k])) for k in ("across", "height"))
    width = across * float(rng.uniform(0.9, 1.0))
    gap_kind = "small" if rng.random() < 0.5 else "large"
    gap = float(rng.uniform(0.012, 0.016) if gap_kind == "small" else rng.uniform(0.022, 0.028))
    high = rng.random() < 0.5
    handle_z = height * float(rng.uniform(0.58, 0.62) if high else rng.uniform(0.42, 0.46))
    r_h = float(rng.uniform(0.0045, 0.0060))
    wall = float(rng.uniform(0.0035, 0.0050))
    bottom = float(rng.uniform(0.005, 0.007))
    half = height * float(rng.uniform(0.22, 0.28))
    if handle == "ring":
        half = min(half, 0.5 * gap + r_h + 0.004)  # a ring is as tall as it is deep
    # keep the handle between the foot and the lip
    half = min(half, handle_z - bottom - r_h - 0.004, height - 0.012 - r_h - handle_z)
    return {
        "split": split,
        "profile": profile,
        "handle": handle,
        "length": round(across, 4),
        "width": round(width, 4),
        "height": round(height, 4),
        "wall": wall,
        "bottom": bottom,
        "taper": float(rng.uniform(0.78, 0.88)),
        "bulge": float(rng.uniform(0.08, 0.14)),
        "exponent": 4.0 if profile == "rounded_square" else 2.0,
        "handle_radius": r_h,
        "gap": gap,
        "gap_kind": gap_kind,
        "handle_height": "high" if high else "low",
        "handle_z": handle_z,
        "handle_half_height": float(half),
    }


# ---------------------------------------------------------------------------------------------
# The field
# ---------------------------------------------------------------------------------------------


class FamilyMugField(MugBodyField):
    """Signed distance of a family mug in its body frame (axis at x = y = 0, bottom at z = 0).

    ``rho(x, y, z) = (g - 1) min(a(z), b(z))`` with ``g = (|x/a|^n + |y/b|^n)^(1/n)`` the gauge of
    the outer cross-section at height z (semi-axes ``a(z), b(z)`` from the profile, exponent n; a
    distance bound, exact for a circle): the body is the wall strip ``-t <= rho <= 0,
    0 <= z <= H`` with a rounded lip and the bottom plate, as in
    :class:`~tactile_envs.objects.mugs.MugField`; the handle is a tube of radius ``r_h`` around
    the polyline ``handle_curve`` (x-z plane), kept outside the wall's mid-surface and smoothly
    united with the body (blend ``k``); the cavity ``rho <= -t, z >= t_b`` is cut last.
    """

    def __init__(
        self,
        length: float,
        width: float,
        height: float,
        wall: float,
        bottom: float,
        profile: str,
        profile_parameter: float,
        exponent: float,
        handle_curve: ArrayLike,
        handle_radius: float,
        blend: float = 0.005,
    ) -> None:
        if profile not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
        self.a = 0.5 * float(length)
        self.b = 0.5 * float(width)
        self.height = float(height)
        self.wall = float(wall)
        self.bottom = float(bottom)
        self.profile = profile
        self.profile_parameter = float(profile_parameter)
        self.exponent = float(exponent)
        self.handle_curve = np.asarray(handle_curve, dtype=np.float64).reshape(-1, 3)
        self.handle_radius = float(handle_radius)
        self.blend = float(blend)
        margin = self.handle_radius + self.blend + 0.002
        self._hlo = self.handle_curve.min(axis=0) - margin
        self._hhi = self.handle_curve.max(axis=0) + margin

    def profile_scale(self, z: ArrayLike) -> FloatArray:
        """Outer radius at height ``z`` over the widest outer radius (<= 1)."""
        s = np.clip(np.asarray(z, dtype=np.float64) / self.height, 0.0, 1.0)
        q = self.profile_parameter
        if self.profile == "tapered_wide_top":
            return q + (1.0 - q) * s
        if self.profile == "tapered_wide_bottom":
            return 1.0 - (1.0 - q) * s
        if self.profile == "barrel":
            return 1.0 - q * (2.0 * s - 1.0) ** 2
        return np.ones_like(s)

    def outer_radii(self, z: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Outer semi-axes ``(a(z), b(z))`` of the cross-section at height ``z``."""
        s = self.profile_scale(z)
        return self.a * s, self.b * s

    def rho(self, x: FloatArray, y: FloatArray, z: FloatArray) -> FloatArray:
        """Signed horizontal distance bound to the outer wall at height z."""
        a, b = self.outer_radii(z)
        n = self.exponent
        g = (np.abs(x / a) ** n + np.abs(y / b) ** n) ** (1.0 / n)
        return (g - 1.0) * np.minimum(a, b)

    def _handle_tube(self, p: FloatArray) -> FloatArray:
        lo, hi = self._hlo, self._hhi
        box = np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0), axis=1)
        out = box + self.blend + 0.002  # a lower bound of the tube's distance outside the box
        near = np.flatnonzero(box == 0.0)
        if len(near):
            q = p[near]
            a, b = self.handle_curve[:-1], self.handle_curve[1:]
            best = np.full(len(q), np.inf)
            for s0, s1 in zip(a, b):
                d = s1 - s0
                t = np.clip(((q - s0) @ d) / max(float(d @ d), 1e-18), 0.0, 1.0)
                best = np.minimum(best, np.linalg.norm(q - s0 - t[:, None] * d, axis=1))
            out[near] = best - self.handle_radius
        return out

    def evaluate(self, p: FloatArray) -> FloatArray:
        rho = self.rho(p[:, 0], p[:, 1], p[:, 2])
        handle = np.maximum(self._handle_tube(p), -(rho + 0.5 * self.wall))
        return self.solid(rho, p[:, 2], handle, span=2.0 * max(self.a, self.b))


def handle_centre_curve(
    shape: str,
    wall_x: Any,
    handle_z: float,
    half_height: float,
    reach: float,
    n: int = 33,
) -> FloatArray:
    """The handle's centre curve (n, 3) in the x-z plane (y = 0), from the lower to the upper end.

    ``wall_x(z)``: x of the wall's mid-surface at height z on the +x side. ``C``/``D``/``square``:
    ``x = wall_x(z) + reach |cos phi|^(2/e)``, ``z = z_h + half_height sgn(sin phi)
    |sin phi|^(2/e)`` for phi in [-pi/2, pi/2] (e = 2; 6 above and 2 below the centre; 8).
    ``ring``: a full circle of radius
    ``(reach + half_height) / 2`` whose inner side lies on the wall's mid-surface at ``z_h``.
    """
    if shape == "ring":
        r = 0.5 * (reach + half_height)
        x0 = float(wall_x(handle_z)) + r
        phi = np.linspace(0.0, 2.0 * np.pi, n)
        return np.column_stack([x0 - r * np.cos(phi), np.zeros(n), handle_z + r * np.sin(phi)])
    if shape not in _HANDLE_EXPONENT:
        raise ValueError(f"handle shape must be one of {HANDLE_SHAPES}, got {shape!r}")
    phi = np.linspace(-0.5 * np.pi, 0.5 * np.pi, n)
    e = np.where(phi > 0, 6.0, 2.0) if shape == "D" else _HANDLE_EXPONENT[shape]
    c, s = np.cos(phi), np.sin(phi)
    z = handle_z + half_height * np.sign(s) * np.abs(s) ** (2.0 / e)
    x = np.asarray(wall_x(z), dtype=np.float64) + reach * np.abs(c) ** (2.0 / e)
    return np.column_stack([x, np.zeros(n), z])


# ---------------------------------------------------------------------------------------------
# The object
# ---------------------------------------------------------------------------------------------


class FamilyMugObject(MugObject):
    """A family mug: a :class:`~tactile_envs.objects.mugs.MugObject` with its profile and handle.

    Extra attributes (metres, resting frame): ``profile``, ``handle_shape``,
    ``cross_section_exponent`` (2 ellipse, 4 rounded square), ``lip_radii`` (outer semi-axes at
    the lip), ``handle_radius`` (tube), ``handle_curve`` ((n, 3) centre curve of the handle),
    ``parameters`` (the generator's parameters, :func:`family_mug_parameters`).
    """

    def __init__(self, *args: Any, mug: dict[str, Any], **kwargs: Any) -> None:
        super().__init__(*args, mug=mug, **kwargs)
        self.profile: str = mug["profile"]
        self.handle_shape: str = mug["handle_shape"]
        self.cross_section_exponent: float = float(mug["cross_section_exponent"])
        self.lip_radii: tuple[float, float] = tuple(mug["lip_radii"])  # type: ignore[assignment]
        self.handle_radius: float = float(mug["handle_radius"])
        self.handle_curve = np.asarray(mug["handle_curve"], dtype=np.float64)
        self.parameters: dict[str, Any] = dict(mug.get("parameters") or {})
        self.handle_curve.setflags(write=False)

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self.handle_curve.setflags(write=False)

    def _canonical(self) -> FamilyMugField:
        f = self.field
        while hasattr(f, "child"):
            f = f.child
        assert isinstance(f, FamilyMugField)
        return f

    def outer_radii(self, z: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Outer semi-axes of the body's cross-section at resting-frame height ``z``."""
        return self._canonical().outer_radii(z)

    def body_contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True inside the main body's outer envelope (profile x [0, H]); the handle is excluded."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.body_center
        f = self._canonical()
        return (f.rho(p[:, 0], p[:, 1], p[:, 2]) <= 0.0) & (p[:, 2] >= 0) & (p[:, 2] <= f.height)

    def convex_decomposition(self, max_parts: int = 48, **kwargs: Any) -> list[Any]:
        """Convex pieces by the generic decomposition (:mod:`tactile_envs.objects.decompose`)."""
        return ShapeObject.convex_decomposition(self, max_parts=max_parts, **kwargs)


def _field_and_attributes(params: dict[str, Any]) -> tuple[FamilyMugField, dict[str, Any]]:
    length, width, height = params["length"], params["width"], params["height"]
    wall, r_h = params["wall"], params["handle_radius"]
    profile = params["profile"]
    q = {"barrel": params["bulge"]}.get(profile, params["taper"])
    probe = FamilyMugField(
        length, width, height, wall, params["bottom"], profile, q, params["exponent"],
        np.zeros((2, 3)), r_h,
    )  # fmt: skip

    def wall_x(z: Any) -> Any:
        return probe.outer_radii(z)[0] - 0.5 * wall

    reach = params["gap"] + r_h + 0.5 * wall
    curve = handle_centre_curve(
        params["handle"], wall_x, params["handle_z"], params["handle_half_height"], reach
    )
    field = FamilyMugField(
        length, width, height, wall, params["bottom"], profile, q, params["exponent"], curve, r_h
    )
    a_lip, b_lip = (float(v) for v in field.outer_radii(height))
    attrs = {
        "dims": (length, width, height),
        "body_radii": (0.5 * length, 0.5 * width),
        "inner_radii": (0.5 * length - wall, 0.5 * width - wall),
        "wall_thickness": wall,
        "bottom_thickness": params["bottom"],
        "lip_height": height,
        "handle_direction": (1.0, 0.0, 0.0),
        "handle_span": (
            float(curve[:, 2].min() - r_h),
            float(curve[:, 2].max() + r_h),
        ),
        "handle_reach": float(curve[:, 0].max() + r_h),
        "profile": profile,
        "handle_shape": params["handle"],
        "cross_section_exponent": params["exponent"],
        "lip_radii": (a_lip, b_lip),
        "handle_radius": r_h,
    }
    return field, {"attrs": attrs, "curve": curve, "handle_z": params["handle_z"]}


def _located(base: dict[str, Any], offset: ArrayLike, params: dict[str, Any]) -> dict[str, Any]:
    c = np.asarray(offset, dtype=np.float64)
    curve = np.asarray(base["curve"], dtype=np.float64)
    out = dict(base["attrs"])
    out["body_center"] = c.copy()
    out["handle_center"] = c + (float(curve[0, 0]), 0.0, float(base["handle_z"]))
    out["handle_span"] = tuple(float(v) + float(c[2]) for v in out["handle_span"])
    out["handle_reach"] = float(out["handle_reach"])
    out["handle_curve"] = curve + c
    out["parameters"] = params
    return out


def make_family_mug(
    params: dict[str, Any],
    *,
    name: str = "mug_family",
    max_faces: int | None = _MAX_FACES,
    n_points: int = _N_POINTS,
    seed: int = 0,
    spacing: float = _SPACING,
) -> FamilyMugObject:
    """Build a family mug from its parameters (:func:`family_mug_parameters`; no cache)."""
    field, base = _field_and_attributes(params)
    a, b, h = field.a, field.b, field.height
    far = float(base["curve"][:, 0].max()) + field.handle_radius + 0.004
    box = ((-a - 0.002, -b - 0.002, 0.0), (max(far, a + 0.002), b + 0.002, h + 0.002))
    want = np.array([far - 0.004 + a, 2.0 * b, h])  # the handle's far side to the back wall
    faces = max_faces
    while True:
        obj = build_analytic_object(
            name,
            field,
            box,
            size=None,
            spacing=spacing,
            max_faces=faces,
            n_points=n_points,
            seed=seed,
            cls=FamilyMugObject,
            info={"parameters": params},
            post=lambda scale, offset: {"mug": _located(base, offset, params)},
        )
        assert isinstance(obj, FamilyMugObject)
        # Decimation must keep the shape: a collapsed handle shows in the extent.
        if faces is None or np.all(np.abs(obj.extent - want) < 1e-3):
            return obj
        faces = 2 * faces if faces < 8 * _MAX_FACES else None


def _cache_path(i: int) -> Path:
    return mug_suite_cache_dir() / f"mug_{i:05d}.npz"


_ARRAYS = ("vertices", "faces", "reference_points", "reference_normals")


def family_mug(mug_id: int, *, use_cache: bool = True) -> FamilyMugObject:
    """Family mug ``mug_id`` (module docstring), from the disk cache when there, else built and
    cached. ``info``: ``source`` (``"cache"``/``"built"``), ``digest``, ``suite_id``, ``split``,
    ``parameters``."""
    i = _check_id(mug_id)
    params = family_mug_parameters(i)
    name = f"mug_suite_{i:05d}"
    path = _cache_path(i)
    if use_cache:
        try:
            header, arrays = load_versioned_npz(path, _KIND, MUG_SUITE_VERSION, _ARRAYS)
            if header.get("id") == i:
                field, base = _field_and_attributes(params)
                offset = np.asarray(header["offset"], dtype=np.float64)
                info = {
                    "parameters": params,
                    "source": "cache",
                    "digest": header["digest"],
                    "suite_id": i,
                    "split": params["split"],
                }
                return FamilyMugObject(
                    name,
                    arrays["vertices"],
                    arrays["faces"],
                    arrays["reference_points"],
                    arrays["reference_normals"],
                    Transformed(field, 1.0, offset) if offset.any() else field,
                    info=info,
                    mug=_located(base, offset, params),
                )
        except (FileNotFoundError, ValueError, OSError, KeyError):
            pass
    obj = make_family_mug(params, name=name, seed=i)
    digest = mesh_digest(obj.vertices, obj.faces)
    obj.info.update(source="built", digest=digest, suite_id=i, split=params["split"])
    if use_cache:
        header = {
            "kind": _KIND,
            "schema_version": MUG_SUITE_VERSION,
            "id": i,
            "digest": digest,
            "offset": np.asarray(obj.body_center).tolist(),
        }
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_save_npz(path, header, {k: np.asarray(getattr(obj, k)) for k in _ARRAYS})
        except OSError:
            pass  # a read-only cache: the mug is still built
    return obj
