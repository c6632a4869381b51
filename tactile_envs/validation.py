"""Input checks shared by the whole project: clear errors naming the bad value and what is allowed,
not a crash deep inside NumPy (numpy only; every layer, and ``policies``, may import it).

Scalars: :func:`positive_float`, :func:`finite_float`, :func:`positive_int`, :func:`check_choice`,
:func:`value_range` (a ``(low, high)`` interval to draw from).
Arrays: :func:`points_array`, :func:`point_array` (points in R^dim), :func:`values_array` (one
value per point), :func:`check_data` (a scikit-learn style ``(n_samples, n_features)`` matrix).
A wrong type raises ``TypeError``, a wrong value ``ValueError``.
"""

from __future__ import annotations

import numbers

import numpy as np


def positive_float(value: object, name: str, *, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``), else ValueError/TypeError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    v = float(value)
    bound_ok = v >= 0.0 if allow_zero else v > 0.0
    if not np.isfinite(v) or not bound_ok:
        allowed = "a finite number >= 0" if allow_zero else "a finite number > 0"
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return v


def finite_float(value: object, name: str) -> float:
    """``value`` as a finite float, else ValueError/TypeError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def value_range(value: object, name: str, low: float, high: float) -> tuple[float, float]:
    """``value`` as a ``(lo, hi)`` pair of floats with ``low < lo <= hi <= high`` (a fixed value is
    a range with equal ends), else ValueError/TypeError."""
    allowed = f"a (low, high) pair with {low:g} < low <= high <= {high:g}"
    if isinstance(value, str | bytes) or not hasattr(value, "__len__") or len(value) != 2:
        raise TypeError(f"{name} must be {allowed}, got {value!r}")
    lo, hi = (finite_float(v, name) for v in value)
    if not (low < lo <= hi <= high):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return lo, hi


def positive_int(value: object, name: str, *, minimum: int = 1) -> int:
    """``value`` as an int >= ``minimum``, else ValueError/TypeError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(
            f"{name} must be an integer >= {minimum}, got {value!r} ({type(value).__name__})"
        )
    v = int(value)
    if v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return v


def points_array(
    points: object, name: str, *, dim: int = 3, allow_empty: bool = True
) -> np.ndarray:
    """``points`` as a C-contiguous float64 (n, dim) array; one point (dim,) becomes (1, dim)."""
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of shape (n, {dim}) of numbers: {exc}") from None
    if arr.ndim == 1 and arr.shape[0] == dim:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"{name} must have shape (n, {dim}) or ({dim},), got shape {arr.shape}")
    if not allow_empty and arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one point, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(
            f"{name} must be finite; entry {tuple(int(i) for i in bad)} is {arr[tuple(bad)]!r}"
        )
    return np.ascontiguousarray(arr)


def point_array(point: object, name: str, *, dim: int = 3) -> np.ndarray:
    """One finite point of shape (dim,)."""
    arr = points_array(point, name, dim=dim)
    if arr.shape[0] != 1:
        raise ValueError(
            f"{name} must be a single point of shape ({dim},), got {arr.shape[0]} points"
        )
    return arr[0]


def values_array(values: object, n: int, name: str) -> np.ndarray:
    """A scalar or length-``n`` array of finite floats as shape (n,)."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be numbers: {exc}") from None
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    arr = arr.reshape(-1) if arr.ndim == 2 and 1 in arr.shape else arr
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        i = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise ValueError(f"{name} must be finite; entry {i} is {arr[i]!r}")
    return arr


def check_choice(value: object, name: str, allowed: tuple[str, ...]) -> str:
    """``value`` if it is one of the ``allowed`` strings, else ValueError."""
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def check_data(X: object, name: str = "X", min_samples: int = 1) -> np.ndarray:
    """``X`` as a finite float64 array of shape (n_samples, n_features), n_samples >= min_samples.

    A 1-D array is refused (as scikit-learn does) with a hint to reshape it.
    """
    if isinstance(X, str | bytes) or X is None:
        raise TypeError(f"{name} must be an array-like of numbers, got {type(X).__name__}")
    try:
        arr = np.asarray(X, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array-like of numbers: {exc}") from None
    if arr.ndim == 1:
        raise ValueError(
            f"{name} must be 2-D (n_samples, n_features), got a 1-D array of shape {arr.shape}; "
            "reshape(-1, 1) for a single feature or reshape(1, -1) for a single sample"
        )
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 2-D (n_samples, n_features), got shape {arr.shape}")
    if arr.shape[0] < min_samples:
        raise ValueError(f"{name} needs at least {min_samples} sample(s), got {arr.shape[0]}")
    if arr.shape[1] < 1:
        raise ValueError(f"{name} needs at least one feature, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr
