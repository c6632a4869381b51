"""The object suite: procedural families of objects, each a function of (family, id, version).

Every integer id in ``[0, SUITE_SIZE)`` names one object; its family is ``FAMILIES[id % 5]`` and
its parameters come from a generator seeded with ``(version, id)``, so the same id always gives
the same object (same mesh digest). The families:

=============  ==============================================================================
family         shapes
=============  ==============================================================================
superquadric   superellipsoids from box-like to cylinder-, ellipsoid- and octahedron-like
               exponents, random aspect ratios and a random tilt
blob           smooth star-shaped blobs: a radius of random low-order spherical harmonics
               (degree <= 3, spherical monomials), stretched per axis
composite      2-4 primitives (boxes, cylinders, capsules, ellipsoids, torus handles): stacked
               parts, L and T shapes with concave corners, bodies with handles; smooth or
               sharp unions
thin           thin parts: standing plates and discs, thin rings, L brackets, fins on a body
mug            the mug generator (:func:`~tactile_envs.objects.mugs.make_mug`) with random
               main-body dimensions (7-11 cm across, 8-15 cm tall)
=============  ==============================================================================

Sizes: the largest extent is uniform in 8-16 cm (mugs keep their generated dimensions, about
10-16 cm with the handle). Each object is an analytic signed distance meshed once by marching
cubes, decimated to at most :data:`SUITE_MAX_FACES` faces (watertight), with
:data:`SUITE_N_POINTS` reference points on the exact surface.

Splits are id ranges (:data:`SPLITS`): ``train`` 0-7999, ``val`` 8000-8999, ``test`` 9000-9999;
test ids never appear in training. In ``TactileExploration-v0``, ``object="suite:train"`` draws
an id of the split per reset from the env's ``np_random``; ``make_object("suite:123")`` builds
one object.

Cache: a built object is stored on disk, keyed by the suite version and id, under
``$TACTILE_ENVS_CACHE/suite/v<version>/`` (default ``$XDG_CACHE_HOME/tactile-envs`` or
``~/.cache/tactile-envs``), written atomically; a cached object loads in milliseconds (the field
is rebuilt from the id, the mesh, reference points and their surface variation are read: an
episode on a new object does not recompute the featured-area ranking, about 20 ms). Without a
writable cache the object is built in memory (about a second).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from tactile_envs.io import atomic_save_npz, load_versioned_npz
from tactile_envs.objects._geometry import (
    decimate,
    evaluate_on_grid,
    mesh_from_field,
    project_to_zero_set,
    sample_surface_even,
)
from tactile_envs.objects.mugs import MugField, MugObject, make_mug, mug_field
from tactile_envs.objects.sdf import (
    SDF,
    Capsule,
    Cylinder,
    Ellipsoid,
    HalfSpace,
    Intersection,
    RoundedBox,
    SmoothUnion,
    Torus,
    Transformed,
    Union,
)
from tactile_envs.objects.shape import ShapeObject, reference_gamma

__all__ = [
    "FAMILIES",
    "SPLITS",
    "SUITE_SIZE",
    "SUITE_VERSION",
    "family_of",
    "parse_suite_spec",
    "suite_cache_dir",
    "suite_ids",
    "suite_object",
]

SUITE_VERSION = 1
"""Version of the suite's generators; a change of any family's output bumps it (new cache dir)."""

FAMILIES: tuple[str, ...] = ("superquadric", "blob", "composite", "thin", "mug")
"""The procedural families; the family of id ``i`` is ``FAMILIES[i % len(FAMILIES)]``."""

SUITE_SIZE = 10000
"""Number of suite ids (``0 .. SUITE_SIZE - 1``)."""

SPLITS: dict[str, tuple[int, int]] = {
    "train": (0, 8000),
    "val": (8000, 9000),
    "test": (9000, 10000),
}
"""Named splits as half-open id ranges ``[lo, hi)``; disjoint, together every id."""

SUITE_MAX_FACES = 5000
SUITE_N_POINTS = 4000
SIZE_RANGE = (0.08, 0.16)  # largest extent (m) of the non-mug families
_RESOLUTIONS = (96, 101, 89, 107)  # marching-cubes cells along the largest extent
_KIND = "tactile-envs suite object"


# ---------------------------------------------------------------------------------------------
# Specs, splits and the cache location
# ---------------------------------------------------------------------------------------------


def family_of(object_id: int) -> str:
    """The family of suite id ``object_id``."""
    return FAMILIES[_check_id(object_id) % len(FAMILIES)]


def suite_ids(split: str) -> range:
    """The ids of ``split`` (``"train"``, ``"val"``, ``"test"``, or ``"all"``)."""
    if split == "all":
        return range(SUITE_SIZE)
    if split not in SPLITS:
        raise ValueError(f"unknown suite split {split!r}; allowed: {', '.join(SPLITS)}, all")
    return range(*SPLITS[split])


def parse_suite_spec(spec: str) -> tuple[str, int | None]:
    """``"suite:train"`` -> ``("train", None)``; ``"suite:123"`` -> ``("all", 123)``.

    ``"suite:test:9005"`` names one id and checks that it lies in the split. Raises
    ``ValueError`` naming the bad part and what is allowed.
    """
    parts = str(spec).strip().lower().split(":")
    if parts[0] != "suite" or len(parts) not in (2, 3):
        raise ValueError(
            f"suite objects are named 'suite:<split>', 'suite:<id>' or 'suite:<split>:<id>', "
            f"got {spec!r}"
        )
    if len(parts) == 2 and parts[1].lstrip("-").isdigit():
        return "all", _check_id(int(parts[1]))
    split = parts[1]
    ids = suite_ids(split)
    if len(parts) == 2:
        return split, None
    if not parts[2].lstrip("-").isdigit():
        raise ValueError(f"suite id must be an integer, got {parts[2]!r} in {spec!r}")
    i = int(parts[2])
    if i not in ids:
        raise ValueError(
            f"suite id {i} is not in split {split!r}, whose ids are {ids.start}-{ids.stop - 1}"
        )
    return split, i


def _check_id(object_id: Any) -> int:
    if isinstance(object_id, bool) or not isinstance(object_id, (int, np.integer)):
        raise ValueError(f"suite id must be an integer, got {object_id!r}")
    i = int(object_id)
    if not 0 <= i < SUITE_SIZE:
        raise ValueError(f"suite id must be in 0-{SUITE_SIZE - 1}, got {i}")
    return i


def suite_cache_dir() -> Path:
    """Folder of this suite version's cached meshes (``$TACTILE_ENVS_CACHE`` overrides)."""
    root = os.environ.get("TACTILE_ENVS_CACHE")
    if root:
        base = Path(root).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "tactile-envs"
    return base / "suite" / f"v{SUITE_VERSION}"


# ---------------------------------------------------------------------------------------------
# Extra fields
# ---------------------------------------------------------------------------------------------


def _rotation(rng: np.random.Generator, tilt: float) -> np.ndarray:
    """A random yaw times a tilt of at most ``tilt`` rad about a random horizontal axis."""
    yaw = rng.uniform(0.0, 2 * np.pi)
    c, s = np.cos(yaw), np.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    a = rng.uniform(-tilt, tilt)
    c, s = np.cos(a), np.sin(a)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return rz @ rx


class Rotated(SDF):
    """A field rotated by ``rotation`` (3x3) about the origin: ``f(R^T p)`` (still a distance)."""

    def __init__(self, child: SDF, rotation: np.ndarray) -> None:
        self.child = child
        self.rotation = np.asarray(rotation, dtype=np.float64).reshape(3, 3)

    def evaluate(self, p: np.ndarray) -> np.ndarray:
        return self.child.evaluate(p @ self.rotation)


class Superquadric(SDF):
    """Superellipsoid of semi-axes ``radii`` and exponents ``e1`` (z) and ``e2`` (x-y).

    ``f = (G(p) - 1) * min(radii) / 2`` with ``G`` the degree-1 homogeneous gauge of the
    inside-outside function: exact zero set and sign, a conservative distance scale.
    """

    def __init__(self, radii: np.ndarray, e1: float, e2: float) -> None:
        self.radii = np.asarray(radii, dtype=np.float64)
        self.e1 = float(e1)
        self.e2 = float(e2)

    def evaluate(self, p: np.ndarray) -> np.ndarray:
        q = np.abs(p / self.radii) + 1e-12
        xy = (q[:, 0] ** (2 / self.e2) + q[:, 1] ** (2 / self.e2)) ** (self.e2 / self.e1)
        g = (xy + q[:, 2] ** (2 / self.e1)) ** (self.e1 / 2)
        return (g - 1.0) * 0.5 * float(self.radii.min())


class Blob(SDF):
    """Star-shaped blob: ``|q| - r(q / |q|)`` with ``q = p / stretch`` and ``r`` a spherical
    polynomial of degree <= 3 (spherical harmonics up to l = 3), scaled by 1/2 (a bound)."""

    _EXPONENTS = tuple(
        (i, j, d - i - j) for d in (1, 2, 3) for i in range(d + 1) for j in range(d + 1 - i)
    )

    def __init__(self, coefficients: np.ndarray, stretch: np.ndarray) -> None:
        self.coefficients = np.asarray(coefficients, dtype=np.float64)
        self.stretch = np.asarray(stretch, dtype=np.float64)

    def radius(self, u: np.ndarray) -> np.ndarray:
        """``r`` at unit directions ``u`` (n, 3)."""
        r = np.ones(len(u))
        for c, (i, j, k) in zip(self.coefficients, self._EXPONENTS):
            r += c * u[:, 0] ** i * u[:, 1] ** j * u[:, 2] ** k
        return r

    def evaluate(self, p: np.ndarray) -> np.ndarray:
        q = p / self.stretch
        n = np.linalg.norm(q, axis=1)
        u = q / np.maximum(n, 1e-12)[:, None]
        return 0.5 * (n - self.radius(u)) * float(self.stretch.min())


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    r = np.sqrt(1 - z * z)
    a = np.pi * (1 + 5**0.5) * i
    return np.column_stack([r * np.cos(a), r * np.sin(a), z])


# ---------------------------------------------------------------------------------------------
# Families: canonical fields (units of about 1; placed later)
# ---------------------------------------------------------------------------------------------


def _superquadric(rng: np.random.Generator) -> tuple[SDF, dict[str, Any]]:
    radii = np.array([1.0, rng.uniform(0.4, 1.0), rng.uniform(0.35, 1.4)])
    rng.shuffle(radii)
    # e -> 0.25: box-like; 1: ellipsoid / cylinder (e1 small, e2 = 1); 2: octahedron-like.
    bands = ((0.25, 0.6), (0.6, 1.4), (1.4, 1.9))
    e1, e2 = (float(rng.choice([rng.uniform(*b) for b in bands])) for _ in range(2))
    rot = _rotation(rng, tilt=0.6)
    params = {"radii": radii.tolist(), "e1": e1, "e2": e2}
    return Rotated(Superquadric(radii, e1, e2), rot), params


def _blob(rng: np.random.Generator) -> tuple[SDF, dict[str, Any]]:
    n_coef = len(Blob._EXPONENTS)
    # Degree 1 mostly shifts and degree 2 mostly stretches: degree 3 makes the lumps.
    weight = {1: 0.3, 2: 0.8, 3: 1.3}
    coef = rng.normal(size=n_coef) * np.array([weight[sum(e)] for e in Blob._EXPONENTS])
    dirs = _fibonacci_sphere(1500)
    probe = Blob(coef, np.ones(3))
    dev = probe.radius(dirs) - 1.0
    amplitude = rng.uniform(0.35, 0.55)
    coef = coef * amplitude / max(float(np.abs(dev).max()), 1e-9)
    stretch = np.array([1.0, rng.uniform(0.6, 1.0), rng.uniform(0.6, 1.3)])
    return Blob(coef, stretch), {"amplitude": amplitude, "stretch": stretch.tolist()}


def _union(rng: np.random.Generator, parts: list[SDF]) -> tuple[SDF, str]:
    if rng.random() < 0.5:
        return Union(*parts), "sharp"
    k = float(rng.uniform(0.04, 0.15))
    return SmoothUnion(parts, k=k), f"smooth k={k:.3f}"


def _composite(rng: np.random.Generator) -> tuple[SDF, dict[str, Any]]:
    kind = str(rng.choice(["stack", "L", "T", "handle"]))
    if kind == "stack":
        parts: list[SDF] = []
        z = 0.0
        width = rng.uniform(0.5, 0.8)
        for _ in range(int(rng.integers(2, 5))):
            h = rng.uniform(0.2, 0.5)
            w = width * rng.uniform(0.55, 1.0)
            shape = int(rng.integers(3))
            c = (rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), z + h / 2)
            if shape == 0:
                parts.append(Cylinder(c, w, h, edge_radius=0.2 * min(w, h / 2)))
            elif shape == 1:
                half = np.array([w, w * rng.uniform(0.6, 1.0), h / 2])
                parts.append(RoundedBox(c, half, 0.15 * half.min()))
            else:
                parts.append(Ellipsoid(c, (w, w * rng.uniform(0.7, 1.0), 0.6 * h + 0.05)))
            z += h * rng.uniform(0.8, 1.0)
            width = w
    elif kind in ("L", "T"):
        t = rng.uniform(0.18, 0.35)  # bar half thickness
        length = rng.uniform(0.8, 1.1)
        height = rng.uniform(0.7, 1.2)
        depth = rng.uniform(0.2, 0.45)
        base = RoundedBox((0, 0, t), (length, depth, t), 0.02)
        x = length - t if kind == "L" else rng.uniform(-0.2, 0.2)
        upright = RoundedBox((x, 0, height / 2), (t, depth, height / 2), 0.02)
        parts = [base, upright]
        if rng.random() < 0.5:  # a third part: a cross bar or a knob
            parts.append(Capsule((x, -depth, height), (x, depth, height), 0.8 * t))
    else:  # a body with a handle
        r = rng.uniform(0.35, 0.55)
        h = rng.uniform(0.8, 1.3)
        if rng.random() < 0.5:
            body: SDF = Cylinder((0, 0, h / 2), r, h, edge_radius=0.05)
        else:
            body = RoundedBox((0, 0, h / 2), (r, r * rng.uniform(0.7, 1.0), h / 2), 0.06)
        major = rng.uniform(0.22, 0.35) * h
        minor = rng.uniform(0.05, 0.09)
        ring = Torus((r, 0, h * rng.uniform(0.4, 0.6)), major, minor, axis="y")
        handle = Intersection(ring, HalfSpace((-1, 0, 0), -r + 0.02))
        parts = [body, handle]
        if rng.random() < 0.5:  # a knob or spout on the other side
            parts.append(Capsule((-r * 0.7, 0, 0.6 * h), (-r - 0.3, 0, 0.8 * h), 0.08))
    field, union = _union(rng, parts)
    field = Rotated(field, _rotation(rng, tilt=0.0))
    return field, {"kind": kind, "parts": len(parts), "union": union}


def _thin(rng: np.random.Generator) -> tuple[SDF, dict[str, Any]]:
    kind = str(rng.choice(["plate", "disc", "ring", "bracket", "fin"]))
    t = rng.uniform(0.035, 0.06)  # half thickness, of a largest extent of about 2
    if kind == "plate":
        w, h = rng.uniform(0.6, 1.0), rng.uniform(0.6, 1.0)
        field: SDF = RoundedBox((0, 0, h), (w, t, h), 0.8 * t)
    elif kind == "disc":
        r = rng.uniform(0.7, 1.0)
        field = Rotated(Cylinder((0, 0, 0), r, 2 * t, edge_radius=0.8 * t), _tilt_x(np.pi / 2))
    elif kind == "ring":
        r = rng.uniform(0.6, 0.9)
        field = Torus((0, 0, r), r, 1.6 * t, axis="y")
    elif kind == "bracket":
        w = rng.uniform(0.5, 0.9)
        a = RoundedBox((0, 0, t), (w, rng.uniform(0.4, 0.8), t), 0.8 * t)
        b = RoundedBox((w - t, 0, 0.5), (t, a.half[1], 0.5), 0.8 * t)
        field = Union(a, b)
    else:  # a thin fin on a body
        r = rng.uniform(0.3, 0.45)
        body = Cylinder((0, 0, 0.5), r, 1.0, edge_radius=0.05)
        fin = RoundedBox((r + 0.3, 0, 0.5), (0.4, t, rng.uniform(0.25, 0.45)), 0.8 * t)
        field = Union(body, fin)
    return Rotated(field, _rotation(rng, tilt=0.0)), {"kind": kind, "half_thickness": t}


def _tilt_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


_FAMILY_FIELDS = {
    "superquadric": _superquadric,
    "blob": _blob,
    "composite": _composite,
    "thin": _thin,
}


def _rng(object_id: int) -> np.random.Generator:
    return np.random.default_rng([0x5017E, SUITE_VERSION, object_id])


def _mug_dims(rng: np.random.Generator) -> tuple[float, float, float]:
    length = rng.uniform(7.0, 11.0)
    return (length, length * rng.uniform(0.9, 1.0), rng.uniform(8.0, 15.0))


def _canonical(object_id: int) -> tuple[SDF, dict[str, Any], float]:
    """(canonical field, parameters, target size in m) of a non-mug id."""
    rng = _rng(object_id)
    size = float(rng.uniform(*SIZE_RANGE))
    field, params = _FAMILY_FIELDS[family_of(object_id)](rng)
    return field, params, size


# ---------------------------------------------------------------------------------------------
# Building, caching, loading
# ---------------------------------------------------------------------------------------------


def mesh_digest(vertices: np.ndarray, faces: np.ndarray) -> str:
    """SHA-256 (first 16 hex digits) of a mesh's vertices (rounded to 1e-9 m) and faces."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(np.round(vertices, 9), dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    return h.hexdigest()[:16]


def _build_field_object(object_id: int) -> dict[str, Any]:
    canonical, params, size = _canonical(object_id)
    # Meshing box: every canonical field lies in [-2, 2]^3; the nodes of a coarse grid within one
    # cell of the surface (|f| <= distance) bound it, thin parts included.
    coarse = 0.1
    axis = np.arange(-2.0, 2.0 + 1e-9, coarse)
    near = np.argwhere(evaluate_on_grid(canonical, (axis, axis, axis)) < coarse)
    lo, hi = axis[near.min(axis=0)] - coarse, axis[near.max(axis=0)] + coarse
    # A sharp crease can meet the grid so that marching cubes emits a non-manifold edge: then
    # another resolution (deterministic) is tried.
    for resolution in _RESOLUTIONS:
        h = float(np.max(hi - lo)) / resolution
        v, f = mesh_from_field(canonical, lo, hi, h)
        if trimesh.Trimesh(v, f, process=False).is_watertight:
            break
    b0, b1 = v.min(axis=0), v.max(axis=0)
    scale = size / float(np.max(b1 - b0))
    offset = -np.array([0.5 * (b0[0] + b1[0]), 0.5 * (b0[1] + b1[1]), b0[2]]) * scale
    field = Transformed(canonical, scale, offset)
    v = v * scale + offset
    b0, b1 = v.min(axis=0), v.max(axis=0)
    v, f, note = decimate(v, f, SUITE_MAX_FACES)
    if note.startswith("not decimated"):  # decimation broke watertightness: coarser and again
        v, f, note = decimate(v, f, 2 * SUITE_MAX_FACES)
    v = np.clip(project_to_zero_set(field, v, iterations=2), b0, b1)
    lo_f, hi_f = v.min(axis=0), v.max(axis=0)
    shift = -np.array([0.5 * (lo_f[0] + hi_f[0]), 0.5 * (lo_f[1] + hi_f[1]), lo_f[2]])
    v = v + shift
    offset = offset + shift
    field = Transformed(canonical, scale, offset)
    pts, _ = sample_surface_even(v, f, SUITE_N_POINTS, seed=object_id)
    pts = project_to_zero_set(field, pts)
    info = {
        "parameters": params,
        "marching_cubes_spacing": h * scale,
        "decimation": note,
    }
    return {
        "vertices": v,
        "faces": f,
        "reference_points": pts,
        "reference_normals": field.normal(pts),
        "scale": scale,
        "offset": offset.tolist(),
        "info": info,
    }


def _build_mug(object_id: int) -> dict[str, Any]:
    dims = _mug_dims(_rng(object_id))
    mug = make_mug(dims, max_faces=SUITE_MAX_FACES, n_points=SUITE_N_POINTS, seed=object_id)
    field = mug.field
    scale, offset = (
        (field.scale, field.offset.tolist()) if isinstance(field, Transformed) else (1.0, [0.0] * 3)
    )
    attrs = {
        k: (np.asarray(getattr(mug, k)).tolist())
        for k in (
            "dims",
            "body_radii",
            "inner_radii",
            "wall_thickness",
            "bottom_thickness",
            "body_center",
            "lip_height",
            "handle_direction",
            "handle_center",
            "handle_span",
            "handle_reach",
        )
    }
    return {
        "vertices": mug.vertices,
        "faces": mug.faces,
        "reference_points": mug.reference_points,
        "reference_normals": mug.reference_normals,
        "scale": scale,
        "offset": offset,
        "info": {"parameters": {"dims_cm": list(dims)}, "decimation": mug.info.get("decimation")},
        "mug": attrs,
    }


def _mug_field(object_id: int) -> MugField:
    # The same field make_mug builds for these dims.
    length, width, height = (d / 100.0 for d in _mug_dims(_rng(object_id)))
    return mug_field(length, width, height)


def _field(object_id: int, scale: float, offset: Any) -> SDF:
    if family_of(object_id) == "mug":
        canonical: SDF = _mug_field(object_id)
    else:
        canonical = _canonical(object_id)[0]
    return Transformed(canonical, float(scale), np.asarray(offset, dtype=np.float64))


_ARRAYS = ("vertices", "faces", "reference_points", "reference_normals")
#: Arrays a cache file may lack (written by an earlier release; added on first load): the
#: reference points' surface variation (:attr:`ShapeObject.reference_gamma`), which does not
#: depend on the pose, so that an episode on a new object does not recompute it.
_OPTIONAL = ("reference_gamma",)


def _cache_path(object_id: int) -> Path:
    return suite_cache_dir() / f"{family_of(object_id)}_{object_id:05d}.npz"


def _load_or_build(object_id: int, use_cache: bool) -> tuple[dict[str, Any], str]:
    path = _cache_path(object_id)
    if use_cache:
        try:
            header, arrays = load_versioned_npz(path, _KIND, SUITE_VERSION, _ARRAYS)
            if header.get("id") == object_id:
                data = {**header, **arrays}
                if "reference_gamma" not in data:  # a file of an earlier release: add it
                    data["reference_gamma"] = reference_gamma(data["reference_points"])
                    _save(object_id, data)
                return data, "cache"
        except (FileNotFoundError, ValueError, OSError):
            pass
    build = _build_mug if family_of(object_id) == "mug" else _build_field_object
    data = build(object_id)
    data["digest"] = mesh_digest(data["vertices"], data["faces"])
    data["reference_gamma"] = reference_gamma(data["reference_points"])
    if use_cache:
        _save(object_id, data)
    return data, "built"


def _save(object_id: int, data: dict[str, Any]) -> None:
    """Write a suite object's cache file (atomically; a read-only cache is left alone)."""
    arrays = (*_ARRAYS, *_OPTIONAL)
    header = {k: v for k, v in data.items() if k not in arrays}
    header.update(kind=_KIND, schema_version=SUITE_VERSION, id=object_id)
    header["family"] = family_of(object_id)
    try:
        path = _cache_path(object_id)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_save_npz(path, header, {k: np.asarray(data[k]) for k in arrays if k in data})
    except OSError:
        pass  # a read-only cache: the object is still built


def _scaled_mug_attrs(attrs: dict[str, Any], s: float) -> dict[str, Any]:
    out = {}
    for k, v in attrs.items():
        arr = np.asarray(v, dtype=np.float64)
        if k != "handle_direction":
            arr = arr * s
        out[k] = tuple(arr.tolist()) if arr.ndim else float(arr)
    out["body_center"] = np.asarray(out["body_center"])
    out["handle_direction"] = np.asarray(out["handle_direction"])
    out["handle_center"] = np.asarray(out["handle_center"])
    return out


def suite_object(
    object_id: int, size: float | None = None, *, use_cache: bool = True
) -> ShapeObject:
    """Suite object ``object_id`` (a :class:`MugObject` for the mug family), from the disk cache
    when there, else built (and cached). ``size`` (m) rescales it uniformly to that largest
    extent. ``info`` holds the family, id, version, parameters, the mesh ``digest`` and
    ``source`` (``"cache"`` or ``"built"``)."""
    i = _check_id(object_id)
    data, source = _load_or_build(i, use_cache)
    s = 1.0
    v = np.asarray(data["vertices"], dtype=np.float64)
    if size is not None:
        s = float(size) / float(np.max(v.max(axis=0) - v.min(axis=0)))
    scale = float(data["scale"]) * s
    offset = np.asarray(data["offset"], dtype=np.float64) * s
    field = _field(i, scale, offset)
    info = dict(data.get("info") or {})
    info.update(
        source=source,
        family=family_of(i),
        suite_id=i,
        suite_version=SUITE_VERSION,
        digest=data["digest"],
        size_factor=s,
    )
    args = (
        f"suite_{i:05d}",
        v * s,
        np.asarray(data["faces"], dtype=np.int64),
        np.asarray(data["reference_points"], dtype=np.float64) * s,
        np.asarray(data["reference_normals"], dtype=np.float64),
        field,
    )
    if "mug" in data:
        obj: ShapeObject = MugObject(*args, info=info, mug=_scaled_mug_attrs(data["mug"], s))
    else:
        obj = ShapeObject(*args, info=info)
    if s == 1.0:  # the points as stored: their gamma as computed from them (a scaled copy's is
        # the same up to rounding, so it is recomputed, exactly as before)
        gamma = np.array(data["reference_gamma"], dtype=np.float64)
        gamma.setflags(write=False)
        obj.__dict__["reference_gamma"] = gamma  # functools.cached_property's slot
    return obj
