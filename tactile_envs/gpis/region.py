"""The region of interest ``Upsilon`` (Section 3.2.1), its normalised coordinates, regular grids."""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np

from ..validation import points_array, positive_int

__all__ = ["Region", "RegularGrid"]


def _box(lo: object, hi: object, what: str) -> tuple[np.ndarray, np.ndarray]:
    lo_a = points_array(lo, f"{what} lo")
    hi_a = points_array(hi, f"{what} hi")
    if lo_a.shape[0] != 1 or hi_a.shape[0] != 1:
        raise ValueError(f"{what} lo and hi must be single 3-vectors, got {lo!r} and {hi!r}")
    lo_a, hi_a = lo_a[0], hi_a[0]
    if not np.all(hi_a > lo_a):
        raise ValueError(
            f"{what} needs hi > lo on every axis, got lo={lo_a.tolist()}, hi={hi_a.tolist()}"
        )
    return lo_a, hi_a


@dataclass(frozen=True, eq=False)
class Region:
    """Axis-aligned region of interest ``Upsilon = [lo, hi]`` in world units (metres).

    The normalised coordinates ``u = (x - centre) * scale`` use one isotropic
    ``scale = 2 / max(hi - lo)``: the region's longest side spans 2 normalised units, centred
    at 0. Being isotropic, the map keeps angles, so normals and the SE kernel's isotropy carry
    over unchanged; lengths scale by ``scale`` (use :meth:`length_to_world` for distances such as
    the Hausdorff metric).
    """

    lo: np.ndarray
    hi: np.ndarray
    centre: np.ndarray = field(init=False)
    scale: float = field(init=False)

    def __post_init__(self) -> None:
        lo, hi = _box(self.lo, self.hi, "Region")
        lo.setflags(write=False)
        hi.setflags(write=False)
        centre = 0.5 * (lo + hi)
        centre.setflags(write=False)
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "centre", centre)
        object.__setattr__(self, "scale", float(2.0 / np.max(hi - lo)))

    def __repr__(self) -> str:
        return f"Region(lo={self.lo.tolist()}, hi={self.hi.tolist()})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Region):
            return NotImplemented
        return bool(np.array_equal(self.lo, other.lo) and np.array_equal(self.hi, other.hi))

    def __hash__(self) -> int:
        return hash((tuple(self.lo), tuple(self.hi)))

    @classmethod
    def around(cls, centre: object, half_extent: float | object) -> Region:
        """A region centred on ``centre`` with the given half side length(s)."""
        c = points_array(centre, "centre")[0]
        h = np.broadcast_to(np.asarray(half_extent, dtype=np.float64), (3,))
        return cls(c - h, c + h)

    @property
    def normalised_lo(self) -> np.ndarray:
        """Lower corner in normalised coordinates (``-1`` on the longest axis)."""
        return (self.lo - self.centre) * self.scale

    @property
    def normalised_hi(self) -> np.ndarray:
        """Upper corner in normalised coordinates (``+1`` on the longest axis)."""
        return (self.hi - self.centre) * self.scale

    def to_normalised(self, x: object) -> np.ndarray:
        """World point(s) (..., 3) to normalised coordinates."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1:] != (3,):
            raise ValueError(f"points must have a last axis of length 3, got shape {x.shape}")
        return (x - self.centre) * self.scale

    def to_world(self, u: object) -> np.ndarray:
        """Normalised point(s) (..., 3) back to world coordinates."""
        u = np.asarray(u, dtype=np.float64)
        if u.shape[-1:] != (3,):
            raise ValueError(f"points must have a last axis of length 3, got shape {u.shape}")
        return u / self.scale + self.centre

    def length_to_world(self, d: float | np.ndarray) -> float | np.ndarray:
        """A normalised length in world units."""
        return d / self.scale

    def length_to_normalised(self, d: float | np.ndarray) -> float | np.ndarray:
        """A world length in normalised units."""
        return d * self.scale

    def contains(self, x: object, *, normalised: bool = False) -> np.ndarray:
        """Boolean mask of the points inside the closed region (world or normalised coordinates)."""
        x = np.asarray(x, dtype=np.float64)
        lo, hi = (self.normalised_lo, self.normalised_hi) if normalised else (self.lo, self.hi)
        return np.all((x >= lo) & (x <= hi), axis=-1)

    def grid(self, resolution: int | tuple[int, int, int]) -> RegularGrid:
        """The regular grid over this region in *normalised* coordinates."""
        return RegularGrid(self.normalised_lo, self.normalised_hi, resolution)


def _resolution(resolution: object) -> tuple[int, int, int]:
    if isinstance(resolution, numbers.Integral) and not isinstance(resolution, bool):
        r = positive_int(resolution, "resolution", minimum=2)
        return (r, r, r)
    try:
        items = tuple(resolution)  # type: ignore[arg-type]
    except TypeError:
        raise TypeError(
            f"resolution must be an int >= 2 or three ints >= 2, got {resolution!r}"
        ) from None
    if len(items) != 3:
        raise ValueError(f"resolution must be an int or three ints, got {resolution!r}")
    return tuple(positive_int(r, "resolution", minimum=2) for r in items)  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)
class RegularGrid:
    """A regular ``Rx x Ry x Rz`` lattice of points over the box ``[lo, hi]`` (ends included).

    :attr:`points` are in C order (x slowest, z fastest), so ``points[i]`` is the point of
    ``field.reshape(-1)[i]`` for any field of shape :attr:`shape` (e.g. ``posterior.mean_grid()``).
    """

    lo: np.ndarray
    hi: np.ndarray
    resolution: tuple[int, int, int]
    axes: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False)

    def __post_init__(self) -> None:
        lo, hi = _box(self.lo, self.hi, "RegularGrid")
        res = _resolution(self.resolution)
        axes = tuple(np.linspace(lo[i], hi[i], res[i]) for i in range(3))
        for a in (lo, hi, *axes):
            a.setflags(write=False)
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "axes", axes)

    def __repr__(self) -> str:
        lo, hi = self.lo.tolist(), self.hi.tolist()
        return f"RegularGrid(lo={lo}, hi={hi}, resolution={self.resolution})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RegularGrid):
            return NotImplemented
        return (
            bool(np.array_equal(self.lo, other.lo) and np.array_equal(self.hi, other.hi))
            and self.resolution == other.resolution
        )

    def __hash__(self) -> int:
        return hash((tuple(self.lo), tuple(self.hi), self.resolution))

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(Rx, Ry, Rz)``."""
        return self.resolution

    @property
    def size(self) -> int:
        """Number of grid points ``G = Rx Ry Rz``."""
        return int(np.prod(self.resolution))

    @property
    def spacing(self) -> np.ndarray:
        """Distance between neighbouring points along each axis."""
        return (self.hi - self.lo) / (np.asarray(self.resolution) - 1)

    @property
    def centre(self) -> np.ndarray:
        """Centre of the box."""
        return 0.5 * (self.lo + self.hi)

    @property
    def points(self) -> np.ndarray:
        """All grid points, shape (G, 3), C order."""
        mesh = np.meshgrid(*self.axes, indexing="ij")
        return np.stack([m.reshape(-1) for m in mesh], axis=1)

    def boundary_points(self, per_axis: int = 3) -> np.ndarray:
        """Points of a ``per_axis^3`` lattice over the box that lie on its boundary faces.

        ``per_axis = 2`` gives the 8 corners, 3 the 26 corners + edge midpoints + face centres.
        """
        k = positive_int(per_axis, "per_axis", minimum=2)
        axes = [np.linspace(self.lo[i], self.hi[i], k) for i in range(3)]
        mesh = np.stack([m.reshape(-1) for m in np.meshgrid(*axes, indexing="ij")], axis=1)
        idx = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
        on_face = np.any((idx == 0) | (idx == k - 1), axis=1)
        return mesh[on_face]
