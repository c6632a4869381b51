"""Analytic signed distance fields (SDFs) and their composition.

Every field follows the GPIS convention of the thesis (Eq. 3.1): ``f(x) < 0`` inside the object,
``f(x) = 0`` on its surface and ``f(x) > 0`` outside. A field is a small picklable object; calling
it on an ``(N, 3)`` array of points returns the ``(N,)`` field values, fully vectorised with NumPy.

Exactness. The sphere, rounded box, capped cylinder, torus, capsule and round cone are exact
Euclidean signed distances. The ellipsoid and the elliptic profile use the first-order bound of
Quilez (``k0 (k0 - 1) / k1``): exact zero set and sign, first-order accurate distance near the
surface. The polynomial smooth minimum (``SmoothUnion``) blends two fields over a width ``k`` so a
composite is one smooth watertight solid; inside the blend it is a slight under-estimate of the
Euclidean distance (by at most ``k / 4``), away from it the exact minimum. So every composite here
is a true signed-distance *bound*: correct sign, exact zero set, gradient norm close to 1 near the
surface, which is what marching cubes, inside/outside tests and sphere tracing need.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tactile_envs.validation import point_array, positive_float

FloatArray = NDArray[np.float64]

__all__ = [
    "SDF",
    "Capsule",
    "Cylinder",
    "Ellipsoid",
    "HalfSpace",
    "Intersection",
    "RoundCone",
    "RoundedBox",
    "SmoothUnion",
    "Sphere",
    "Subtraction",
    "Torus",
    "Transformed",
    "Union",
    "as_points",
    "ellipse_distance_2d",
    "smooth_min",
]


def as_points(points: ArrayLike, name: str = "points") -> FloatArray:
    """Return ``points`` as a float ``(N, 3)`` array; a single point ``(3,)`` becomes ``(1, 3)``."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3) or (3,), got {np.shape(points)}")
    return arr


def smooth_min(a: FloatArray, b: FloatArray, k: float) -> FloatArray:
    """Polynomial smooth minimum of two fields (Quilez): ``min(a, b)`` blended over width ``k``."""
    if k <= 0.0:
        return np.minimum(a, b)
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b + (a - b) * h - k * h * (1.0 - h)


def ellipse_distance_2d(u: FloatArray, v: FloatArray, a: float, b: float) -> FloatArray:
    """Signed distance bound to the ellipse ``(u/a)^2 + (v/b)^2 = 1`` (exact for a circle)."""
    k0 = np.sqrt((u / a) ** 2 + (v / b) ** 2)
    k1 = np.sqrt((u / (a * a)) ** 2 + (v / (b * b)) ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = k0 * (k0 - 1.0) / k1
    return np.where(k1 > 1e-12, d, -min(a, b))


class SDF:
    """Base class of a vectorised signed distance field (negative inside, Eq. 3.1 convention)."""

    def __call__(self, points: ArrayLike) -> FloatArray:
        return self.evaluate(as_points(points))

    def evaluate(self, p: FloatArray) -> FloatArray:  # pragma: no cover - abstract
        raise NotImplementedError

    def gradient(self, points: ArrayLike, eps: float = 1e-6) -> FloatArray:
        """Central-difference gradient ``(N, 3)``; its normalisation is the outward normal."""
        p = as_points(points)
        n = len(p)
        offsets = np.eye(3) * eps
        stacked = np.concatenate(
            [p + offsets[i] for i in range(3)] + [p - offsets[i] for i in range(3)]
        )
        values = self.evaluate(stacked).reshape(6, n)
        return ((values[:3] - values[3:]) / (2.0 * eps)).T

    def normal(self, points: ArrayLike, eps: float = 1e-6) -> FloatArray:
        """Unit outward normals ``grad f / |grad f|`` at ``points``."""
        g = self.gradient(points, eps)
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        return g / np.maximum(norm, 1e-300)


class Sphere(SDF):
    """Exact sphere ``|p - c| - r``."""

    def __init__(self, center: ArrayLike, radius: float) -> None:
        self.center = point_array(center, "center")
        self.radius = positive_float(radius, "radius")

    def evaluate(self, p: FloatArray) -> FloatArray:
        return np.linalg.norm(p - self.center, axis=1) - self.radius


class Ellipsoid(SDF):
    """Axis-aligned ellipsoid (Quilez bound ``k0 (k0 - 1) / k1``; exact zero set and sign)."""

    def __init__(self, center: ArrayLike, radii: ArrayLike) -> None:
        self.center = point_array(center, "center")
        self.radii = point_array(radii, "radii")
        if np.any(self.radii <= 0):
            raise ValueError(f"radii must be positive, got {radii!r}")

    def evaluate(self, p: FloatArray) -> FloatArray:
        q = p - self.center
        k0 = np.linalg.norm(q / self.radii, axis=1)
        k1 = np.linalg.norm(q / (self.radii * self.radii), axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            d = k0 * (k0 - 1.0) / k1
        return np.where(k1 > 1e-12, d, -self.radii.min())


class RoundedBox(SDF):
    """Exact box of half extents ``half`` whose edges are rounded with radius ``radius``."""

    def __init__(self, center: ArrayLike, half: ArrayLike, radius: float = 0.0) -> None:
        self.center = point_array(center, "center")
        self.half = point_array(half, "half")
        self.radius = float(radius)
        if np.any(self.half <= 0) or not 0.0 <= self.radius <= self.half.min():
            raise ValueError(
                f"need positive half extents and 0 <= radius <= min(half); got half={half!r}, "
                f"radius={radius!r}"
            )

    def evaluate(self, p: FloatArray) -> FloatArray:
        q = np.abs(p - self.center) - (self.half - self.radius)
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        inside = np.minimum(q.max(axis=1), 0.0)
        return outside + inside - self.radius


class Cylinder(SDF):
    """Exact capped cylinder along z (centre ``center``) with optionally rounded rims."""

    def __init__(
        self, center: ArrayLike, radius: float, height: float, edge_radius: float = 0.0
    ) -> None:
        self.center = point_array(center, "center")
        self.radius = positive_float(radius, "radius")
        self.height = positive_float(height, "height")
        self.edge_radius = float(edge_radius)
        if not 0.0 <= self.edge_radius <= min(self.radius, self.height / 2):
            raise ValueError(
                f"edge_radius must be in [0, min(radius, height/2)], got {edge_radius}"
            )

    def evaluate(self, p: FloatArray) -> FloatArray:
        q = p - self.center
        e = self.edge_radius
        dx = np.hypot(q[:, 0], q[:, 1]) - (self.radius - e)
        dz = np.abs(q[:, 2]) - (self.height / 2 - e)
        outside = np.hypot(np.maximum(dx, 0.0), np.maximum(dz, 0.0))
        return outside + np.minimum(np.maximum(dx, dz), 0.0) - e


class Torus(SDF):
    """Exact torus: ring of radius ``major`` about ``axis`` ('x', 'y' or 'z'), tube ``minor``."""

    _AXES = {"x": (1, 2, 0), "y": (0, 2, 1), "z": (0, 1, 2)}

    def __init__(self, center: ArrayLike, major: float, minor: float, axis: str = "z") -> None:
        self.center = point_array(center, "center")
        self.major = positive_float(major, "major")
        self.minor = positive_float(minor, "minor")
        if axis not in self._AXES:
            raise ValueError(f"axis must be one of 'x', 'y', 'z', got {axis!r}")
        self.axis = axis

    def evaluate(self, p: FloatArray) -> FloatArray:
        q = p - self.center
        i, j, k = self._AXES[self.axis]
        ring = np.hypot(q[:, i], q[:, j]) - self.major
        return np.hypot(ring, q[:, k]) - self.minor


class Capsule(SDF):
    """Exact capsule: segment ``a``-``b`` swept by a ball of radius ``radius``."""

    def __init__(self, a: ArrayLike, b: ArrayLike, radius: float) -> None:
        self.a = point_array(a, "a")
        self.b = point_array(b, "b")
        self.radius = positive_float(radius, "radius")

    def evaluate(self, p: FloatArray) -> FloatArray:
        pa = p - self.a
        ba = self.b - self.a
        h = np.clip(pa @ ba / max(ba @ ba, 1e-300), 0.0, 1.0)
        return np.linalg.norm(pa - h[:, None] * ba, axis=1) - self.radius


class RoundCone(SDF):
    """Exact round cone (Quilez): the convex hull of balls (``a``, ``ra``) and (``b``, ``rb``)."""

    def __init__(self, a: ArrayLike, b: ArrayLike, ra: float, rb: float) -> None:
        self.a = point_array(a, "a")
        self.b = point_array(b, "b")
        self.ra = positive_float(ra, "ra")
        self.rb = positive_float(rb, "rb")
        if np.linalg.norm(self.b - self.a) <= abs(self.ra - self.rb):
            raise ValueError("round cone degenerates: |b - a| must exceed |ra - rb|")

    def evaluate(self, p: FloatArray) -> FloatArray:
        ba = self.b - self.a
        l2 = ba @ ba
        rr = self.ra - self.rb
        a2 = l2 - rr * rr
        il2 = 1.0 / l2
        pa = p - self.a
        y = pa @ ba
        z = y - l2
        x2 = np.sum((pa * l2 - y[:, None] * ba) ** 2, axis=1)
        y2 = y * y * l2
        z2 = z * z * l2
        k = np.sign(rr) * rr * rr * x2
        d_b = np.sqrt(x2 + z2) * il2 - self.rb
        d_a = np.sqrt(x2 + y2) * il2 - self.ra
        d_side = (np.sqrt(np.maximum(x2 * a2 * il2, 0.0)) + y * rr) * il2 - self.ra
        return np.where(
            np.sign(z) * a2 * z2 > k, d_b, np.where(np.sign(y) * a2 * y2 < k, d_a, d_side)
        )


class HalfSpace(SDF):
    """Half space ``n . p <= offset`` (``n`` normalised; exact signed distance to the plane)."""

    def __init__(self, normal: ArrayLike, offset: float) -> None:
        n = point_array(normal, "normal")
        norm = np.linalg.norm(n)
        if norm == 0:
            raise ValueError("normal must be non-zero")
        self.normal = n / norm
        self.offset = float(offset) / norm

    def evaluate(self, p: FloatArray) -> FloatArray:
        return p @ self.normal - self.offset


class _Fold(SDF):
    """The children's fields folded left to right with the binary ufunc ``_combine``."""

    _combine = staticmethod(np.minimum)

    def __init__(self, *children: SDF) -> None:
        if not children:
            raise ValueError(f"{type(self).__name__} needs at least one field")
        self.children = tuple(children)

    def evaluate(self, p: FloatArray) -> FloatArray:
        out = self.children[0].evaluate(p)
        for child in self.children[1:]:
            out = self._combine(out, child.evaluate(p))
        return out


class Union(_Fold):
    """Sharp union ``min_i f_i``."""

    _combine = staticmethod(np.minimum)


class SmoothUnion(SDF):
    """Smooth union: the children folded left to right with ``smooth_min`` of width ``k``."""

    def __init__(self, children: Sequence[SDF], k: float | Sequence[float]) -> None:
        if len(children) < 1:
            raise ValueError("SmoothUnion needs at least one field")
        self.children = tuple(children)
        ks = np.broadcast_to(np.asarray(k, dtype=np.float64), (max(len(children) - 1, 1),))
        if np.any(ks < 0):
            raise ValueError(f"blend widths must be >= 0, got {k!r}")
        self.k = tuple(float(v) for v in ks)

    def evaluate(self, p: FloatArray) -> FloatArray:
        out = self.children[0].evaluate(p)
        for child, k in zip(self.children[1:], self.k):
            out = smooth_min(out, child.evaluate(p), k)
        return out


class Intersection(_Fold):
    """Sharp intersection ``max_i f_i``."""

    _combine = staticmethod(np.maximum)


class Subtraction(SDF):
    """``base`` minus ``cut``: ``max(f_base, -f_cut)``."""

    def __init__(self, base: SDF, cut: SDF) -> None:
        self.base = base
        self.cut = cut

    def evaluate(self, p: FloatArray) -> FloatArray:
        return np.maximum(self.base.evaluate(p), -self.cut.evaluate(p))


class Transformed(SDF):
    """A field uniformly scaled by ``scale`` then translated by ``offset``: ``s f((p - o) / s)``.

    Uniform scaling keeps a signed distance a signed distance (in the new units).
    """

    def __init__(self, child: SDF, scale: float = 1.0, offset: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        self.child = child
        self.scale = positive_float(scale, "scale")
        self.offset = point_array(offset, "offset")

    def evaluate(self, p: FloatArray) -> FloatArray:
        return self.scale * self.child.evaluate((p - self.offset) / self.scale)
