"""Incremental GPIS posterior (Eq. 3.7, 3.8) on a regular grid, one touch at a time.

State, after ``n`` observations ``X`` with values ``Y`` (Eq. 3.3) and prior mean ``m``:

* ``L``: lower Cholesky factor of ``Sigma_XX = K(X, X) + diag(sigma_eps^2)`` (Eq. 3.4);
* ``w = L^-1 (Y - m(X))``;
* the grid mean ``mu = m(grid) + K(grid, X) Sigma_XX^-1 (Y - m(X))`` (Eq. 3.7) and variance
  ``sigma_0^2 - diag(K(grid, X) Sigma_XX^-1 K(X, grid))`` (Eq. 3.8), as two float64 arrays of G;
* per observation, the 1-D factors of its kernel row on the grid: the SE kernel is separable per
  axis, ``k(x_j, grid) = sigma_0^2 e_x(j) (x) e_y(j) (x) e_z(j)``, stored as ``E_xy`` (n x Rx Ry)
  and ``E_z`` (n x Rz) -- O(n R^2) memory instead of the O(n R^3) of ``L^-1 K(X, grid)``.

Appending k observations ``P`` (Eq. 3.26, 3.29 in their efficient form; :mod:`.sequential`):

1. ``A = L^-1 K(X, P)``, ``S = K(P, P) + noise - A^T A``, ``L22 = chol(S)`` (O(n^2 k));
   ``L`` gains the rows ``[A^T, L22]``, ``w`` gains ``L22^-1 (Y_P - m(P) - A^T w)``.
2. The conditional cross-covariance of the grid with the new points,
   ``C = K(P, grid) - B^T K(X, grid)`` with ``B = Sigma_XX^-1 K(X, P) = L^-T A``, is a weighted sum
   of n + k separable kernel rows: one GEMM ``E_xy^T @ (coefficients * E_z)`` of
   ``2 (n + k) k G`` flops (compute-bound, no n x G matrix is ever formed or read).
3. ``U = L22^-1 C`` (k x G) are the new rows of ``L^-1 K(X, grid)``; then
   ``mean += U^T w_new`` (Eq. 3.26) and ``variance -= sum(U^2)`` (Eq. 3.29).

Gradient observations (a touch that also senses the contact normal, :meth:`add_surface_normals`)
are rows of the same system: row kind 0 observes ``f(x)``, kind ``c + 1`` observes
``df/dx_c (x)``, with the joint SE covariances of
:meth:`~tactile_envs.gpis.kernel.SquaredExponentialKernel.joint_cross`. A derivative row's kernel
row on the grid is separable too, ``d/dx'_c k(grid, x') = k(grid, x') (grid_c - x'_c) /
sigma_l^2``: its factor along axis ``c`` is multiplied by ``(axis_c - x_c) / sigma_l^2`` and stored
like any other row, so steps 1-3 are unchanged and a touch with a normal is one block of 4 rows
(value 0 and the 3 normal components). The prior mean enters a gradient row through its gradient
(``y - dm/dx_c``), just as a value row subtracts ``m(x)``. Posteriors that never see a gradient
row take exactly the point-only code path.

A touch therefore costs O(n^2 + nG) instead of the O(n^3 + n^2 G) of a refit. Adds are queued and
applied together at the next query, so a touch plus its free-space points is one update.
:meth:`GPISPosterior.copy` copies O(n^2 + n R^2 + G) numbers: cheap enough for look-ahead.
"""

from __future__ import annotations

import numbers
from typing import Literal

import numpy as np
import scipy.linalg

from ..validation import point_array, points_array, positive_float, positive_int, values_array
from .kernel import GRADIENT_KINDS, VALUE, SquaredExponentialKernel
from .prior import ConstantMean, PriorMean, PriorModel, SphereMean, fit_sphere
from .region import Region, RegularGrid

__all__ = ["DEFAULT_ANCHORS", "GPISPosterior", "MeanGradient", "robust_cholesky"]

DEFAULT_ANCHORS = "williams-fitzgibbon"
"""Default anchors: interior y = -1 at the grid centre, exterior y = +1 on the box boundary."""

_JITTER_FLOOR = 1e-10  # relative to sigma_0^2
_MAX_BATCH = 32  # observations per block append


def _approach_rays(
    pts: np.ndarray, vals: np.ndarray, kinds: np.ndarray
) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """A batch's touches: ``(start, contact)`` for each contact row (``y = 0``) followed, before
    the next contact, by an exterior row (``y > 0``: the start of its approach line, which
    :meth:`~tactile_envs.ShapeEstimator.add_touch` adds right after it), and the contacts
    without one (m, 3)."""
    rays, lone = [], []
    value = np.flatnonzero(kinds == VALUE)
    for a, i in enumerate(value):
        if vals[i] != 0.0:
            continue
        start = None
        for j in value[a + 1 :]:
            if vals[j] == 0.0:
                break
            if vals[j] > 0.0:
                start = pts[j]
                break
        if start is not None and np.linalg.norm(pts[i] - start) > 1e-9:
            rays.append((start, pts[i]))
        else:
            lone.append(pts[i])
    return rays, np.array(lone).reshape(-1, 3)


def _first_zero(t: np.ndarray, mu: np.ndarray, cap: float) -> float:
    """The first ``t`` where ``mu`` (sampled at ``t``) reaches zero, interpolated; ``cap`` if
    it never does."""
    below = np.flatnonzero(mu <= 0.0)
    if not len(below):
        return cap
    k = int(below[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (t[k] - t[k - 1]) * mu[k - 1] / (mu[k - 1] - mu[k]))


def _same_sphere(old: PriorMean | None, new: PriorMean | None, tol: float) -> bool:
    """``new`` is a sphere of ``old``'s type within ``tol`` of it (centre shift + radius change)."""
    return (
        isinstance(old, SphereMean)
        and type(new) is type(old)
        and float(np.linalg.norm(new.centre - old.centre) + abs(new.radius - old.radius)) <= tol
    )


def robust_cholesky(
    a: np.ndarray, *, scale: float = 1.0, max_tries: int = 12
) -> tuple[np.ndarray, float]:
    """Lower Cholesky factor of a symmetric matrix, adding diagonal jitter only if needed.

    Tries ``a`` as is; if that fails, or a pivot ``L_ii^2`` falls below ``1e-10 * scale`` (a
    near-singular factor whose solves would amplify rounding error), adds
    ``jitter = 1e-10 * scale * 10^t`` for t = 0, 1, ... (``scale`` ~ the matrix's typical
    diagonal). Returns ``(L, jitter)``; raises ``numpy.linalg.LinAlgError`` if even
    ``1e-10 * scale * 10^(max_tries - 1)`` does not help.
    """
    floor = _JITTER_FLOOR * scale
    try:
        chol = scipy.linalg.cholesky(a, lower=True, check_finite=False)
        if np.min(np.diag(chol)) ** 2 >= floor:
            return chol, 0.0
    except np.linalg.LinAlgError:
        pass
    eye = np.eye(a.shape[0])
    for t in range(max_tries):
        jitter = floor * 10.0**t
        try:
            chol = scipy.linalg.cholesky(a + jitter * eye, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            continue
        if np.min(np.diag(chol)) ** 2 >= 0.5 * floor:
            return chol, jitter
    raise np.linalg.LinAlgError(
        f"matrix not positive definite even with jitter {jitter:.3g} "
        f"(diagonal min {np.min(np.diag(a))!r})"
    )


def _signed(value: float, sign: int, what: str) -> float:
    """``value`` if it has the sign of ``sign`` (< 0 inside, > 0 outside), else ValueError."""
    if not value * sign > 0:
        raise ValueError(f"{what} value must be {'<' if sign < 0 else '>'} 0, got {value!r}")
    return value


class GPISPosterior:
    """Gaussian Process Implicit Surface posterior, updated one observation (or batch) at a time.

    Observation values follow Eq. (3.1): ``0`` on the surface, ``< 0`` inside (interior anchors,
    ``-1``), ``> 0`` outside (exterior points and free space passed through on an approach line,
    ``+1``). All points are in the coordinates of ``grid`` -- use :meth:`for_region` to work in the
    normalised coordinates of a :class:`Region` (and ``region.to_normalised`` on world points).

    Parameters
    ----------
    kernel:
        :class:`SquaredExponentialKernel` (default 1, 0.25, 0.05, the thesis's values).
    grid:
        :class:`RegularGrid` on which the mean and variance are kept up to date, or ``None`` to
        keep only the factorisation (then use :meth:`predict`).
    prior_mean:
        ``m(x)``: a number (constant mean, the thesis uses 0), a :class:`PriorMean`, or
        ``"sphere"`` (default): the signed distance to a sphere fitted (:func:`fit_sphere`) to the
        surface touches with its radius scaled by ``sphere_radius_scale`` (default 0.8), refitted
        after a batch that adds surface points once there are ``>= 4`` (zero mean before that,
        and while they are all at one point), whenever the fit has moved by more than
        ``sphere_refit_tol`` (centre shift + radius change, default 0.01 grid units).
        A refit changes ``w`` and the mean only (one more GEMM column in the same update);
        pass ``0.0`` for the thesis's zero mean.
    anchors:
        ``"williams-fitzgibbon"`` (default, Williams & Fitzgibbon 2007, the thesis's [4]): an
        interior anchor ``y = -1`` at ``interior_anchor`` (default the grid centre) and exterior
        anchors ``y = +1`` at the boundary points of a ``boundary_per_axis^3`` lattice over the
        grid box (3: 26 points, corners + edge midpoints + face centres). ``None`` adds nothing.
    grid_dtype:
        ``np.float64`` (default) or ``np.float32``: precision of the stored per-axis kernel
        factors and of the grid GEMM (the grid mean/variance accumulate in float64 either way).
    gradient_scale:
        Length of the gradient that :meth:`add_surface_normals` observes for a unit outward
        normal, ``grad f = gradient_scale * n``. The default 1 is the slope of a signed distance:
        it matches the sphere prior (``|grad m| = 1``, whose gradient is subtracted like its
        value), and with the zero mean and the +-1 labels (no natural unit for ``|grad f|``) it
        is the slope from the surface (0) to anchors about one normalised unit away (+-1).

    Adds are queued and applied in one batched update at the next query (``mean_grid``,
    ``predict``, ``copy``, ...), so ``add_surface_point`` followed by ``add_exterior_points`` for
    the free space of the same approach costs one update. Per touch on 41^3 at n = 100 this is
    ~2 ms on a 2-core machine (``scripts/bench_gpis.py``); a touch with a normal (4 rows, 4 GEMM
    columns) costs about 4x that in float64 and ~4 ms in float32 at 100 touches (400 rows). The
    grid GEMM is compute-bound, so on an oversubscribed machine limit BLAS threads
    (``OPENBLAS_NUM_THREADS=1``; threadpoolctl at run time was measured to leave small
    triangular solves 100x slower after a large GEMM).

    Defaults, chosen by measurement (bunny scaled to 1.5 units in [-1, 1]^3, 41^3 grid,
    kernel (1, 0.25, 0.05), the six true extreme points + random surface touches, each touch also
    giving one free-space point y = +1 at 0.2 along the outward normal; mean of 6 seeds, Hausdorff
    as a share of the bounding-box diagonal, 20 / 50 touches): zero mean + W&F anchors 0.229 /
    0.156; sphere prior (radius x1.0) 0.177 / 0.117; sphere prior (radius x0.8) 0.156 / 0.112.
    Without free-space points: zero mean + 8 corner anchors 0.320 / 0.333, + 26 boundary anchors
    0.209 / 0.200 (the far-field mean hovers at 0 and the level set bulges out: pitfall 1),
    sphere x0.8 0.148 / 0.128.
    """

    def __init__(
        self,
        kernel: SquaredExponentialKernel | None = None,
        grid: RegularGrid | None = None,
        *,
        prior_mean: float | PriorMean | PriorModel | Literal["sphere"] | None = "sphere",
        anchors: Literal["williams-fitzgibbon"] | None = DEFAULT_ANCHORS,
        interior_anchor: np.ndarray | None = None,
        boundary_per_axis: int = 3,
        grid_dtype: type | np.dtype = np.float64,
        sphere_radius_scale: float = 0.8,
        sphere_refit_tol: float = 0.01,
        region: Region | None = None,
        gradient_scale: float = 1.0,
    ) -> None:
        if kernel is None:
            kernel = SquaredExponentialKernel()
        if not isinstance(kernel, SquaredExponentialKernel):
            raise TypeError(
                f"kernel must be a SquaredExponentialKernel, got {type(kernel).__name__}"
            )
        if grid is not None and not isinstance(grid, RegularGrid):
            raise TypeError(f"grid must be a RegularGrid or None, got {type(grid).__name__}")
        if region is not None and not isinstance(region, Region):
            raise TypeError(f"region must be a Region or None, got {type(region).__name__}")
        dtype = np.dtype(grid_dtype)
        if dtype not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise ValueError(f"grid_dtype must be float64 or float32, got {grid_dtype!r}")
        if anchors not in (None, DEFAULT_ANCHORS):
            raise ValueError(f"anchors must be {DEFAULT_ANCHORS!r} or None, got {anchors!r}")
        self.kernel = kernel
        self.grid = grid
        self.region = region
        self.grid_dtype = dtype
        self.sphere_radius_scale = positive_float(sphere_radius_scale, "sphere_radius_scale")
        self.sphere_refit_tol = positive_float(
            sphere_refit_tol, "sphere_refit_tol", allow_zero=True
        )
        self.gradient_scale = positive_float(gradient_scale, "gradient_scale")
        self._auto_sphere = False
        self._model: PriorModel | None = None
        # a PriorModel's hypotheses of the last refit and their prequential scores
        self._hypotheses: tuple[PriorMean | None, ...] = ()
        self._evidence = np.zeros(0)
        if isinstance(prior_mean, PriorModel):
            self._model = prior_mean
            prior_mean = prior_mean.initial()
        elif isinstance(prior_mean, str):
            if prior_mean != "sphere":
                raise ValueError(f"prior_mean string must be 'sphere', got {prior_mean!r}")
            self._auto_sphere = True
            prior_mean = ConstantMean(0.0)
        elif prior_mean is None:
            prior_mean = ConstantMean(0.0)
        elif isinstance(prior_mean, numbers.Real) and not isinstance(prior_mean, bool):
            prior_mean = ConstantMean(float(prior_mean))
        elif not isinstance(prior_mean, PriorMean):
            raise TypeError(
                "prior_mean must be a number, a PriorMean, a PriorModel, 'sphere' or None, got "
                f"{prior_mean!r}"
            )
        self._prior: PriorMean = prior_mean

        cap = 64
        self._n = 0
        self._x = np.empty((cap, 3))
        self._y = np.empty(cap)
        self._noise = np.empty(cap)
        self._jitter = np.zeros(cap)
        self._chol = np.zeros((cap, cap))
        self._w = np.empty(cap)
        self._kind = np.zeros(cap, dtype=np.int8)
        self._dual_coef: np.ndarray | None = None
        if grid is not None:
            rx, ry, rz = grid.shape
            self._exy = np.empty((cap, rx * ry), dtype=dtype)
            self._ez = np.empty((cap, rz), dtype=dtype)
        else:
            self._exy = self._ez = None
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._n_pending = 0
        if grid is not None:
            self._grid_points = grid.points
            self._mean = self._prior(self._grid_points).astype(np.float64)
            self._var = np.full(grid.size, kernel.signal_var)
        else:
            self._grid_points = None
            self._mean = None
            self._var = None

        if anchors == DEFAULT_ANCHORS:
            if grid is None:
                raise ValueError(
                    "anchors='williams-fitzgibbon' needs a grid (it uses the grid's box)"
                )
            centre = grid.centre if interior_anchor is None else interior_anchor
            self.add_interior_point(centre)
            self.add_exterior_points(grid.boundary_points(boundary_per_axis))

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def for_region(
        cls,
        region: Region,
        resolution: int | tuple[int, int, int] = 41,
        kernel: SquaredExponentialKernel | None = None,
        **kwargs: object,
    ) -> GPISPosterior:
        """A posterior on ``region.grid(resolution)``: in the region's normalised coordinates."""
        if not isinstance(region, Region):
            raise TypeError(f"region must be a Region, got {type(region).__name__}")
        return cls(kernel, region.grid(resolution), region=region, **kwargs)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ properties
    @property
    def n_observations(self) -> int:
        """Number of observations (touches and anchors) conditioned on."""
        return self._n + self._n_pending

    @property
    def prior_mean(self) -> PriorMean:
        """The current prior mean ``m(x)``."""
        self._flush()
        return self._prior

    @property
    def observations(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the observed points (n, 3) and values (n,), one per row (see
        :attr:`observation_kinds`: a gradient row's value is a gradient component)."""
        self._flush()
        return self._x[: self._n].copy(), self._y[: self._n].copy()

    @property
    def observation_kinds(self) -> np.ndarray:
        """Kind of each observation row (n,): 0 a value ``f(x)``, 1/2/3 ``df/dx``/``dy``/``dz``."""
        self._flush()
        return self._kind[: self._n].copy()

    @property
    def n_gradient_observations(self) -> int:
        """Number of gradient rows (3 per touch with a normal)."""
        self._flush()
        return int(np.count_nonzero(self._kind[: self._n]))

    @property
    def noise_variances(self) -> np.ndarray:
        """Per-observation noise variances used on the diagonal (n,) (jitter excluded)."""
        self._flush()
        return self._noise[: self._n].copy()

    @property
    def jitter(self) -> np.ndarray:
        """Extra diagonal jitter added per observation to keep the factor valid (normally zeros)."""
        self._flush()
        return self._jitter[: self._n].copy()

    @property
    def contact_points(self) -> np.ndarray:
        """Observed points with value 0: the touches (``ShapeEstimator.surface_points`` are the
        estimated surface's points instead)."""
        self._flush()
        value = self._kind[: self._n] == VALUE
        return self._x[: self._n][value & (self._y[: self._n] == 0.0)].copy()

    @property
    def interior_points(self) -> np.ndarray:
        """Observed points with value < 0 (interior anchors)."""
        self._flush()
        value = self._kind[: self._n] == VALUE
        return self._x[: self._n][value & (self._y[: self._n] < 0.0)].copy()

    @property
    def exterior_points(self) -> np.ndarray:
        """Observed points with value > 0 (exterior anchors, free space)."""
        self._flush()
        value = self._kind[: self._n] == VALUE
        return self._x[: self._n][value & (self._y[: self._n] > 0.0)].copy()

    @property
    def cholesky_factor(self) -> np.ndarray:
        """Copy of ``L`` with ``L L^T = K(X, X) + diag(noise + jitter)``."""
        self._flush()
        return self._chol[: self._n, : self._n].copy()

    # ------------------------------------------------------------------ observations
    def add_observation(self, x: np.ndarray, y: float, *, noise_var: float | None = None) -> None:
        """Condition on one measurement ``y = f(x) + eps`` (Eq. 3.3)."""
        self.add_observations(point_array(x, "x")[None, :], [y], noise_var=noise_var)

    def add_surface_point(self, x: np.ndarray, *, noise_var: float | None = None) -> None:
        """A touch: ``f(x) = 0``."""
        self.add_observation(x, 0.0, noise_var=noise_var)

    def add_surface_points(self, points: np.ndarray, *, noise_var: float | None = None) -> None:
        """Several touches (one batched update)."""
        pts = points_array(points, "points")
        self.add_observations(pts, np.zeros(len(pts)), noise_var=noise_var)

    def add_interior_point(
        self, x: np.ndarray, value: float = -1.0, *, noise_var: float | None = None
    ) -> None:
        """An interior anchor, ``f(x) = value < 0`` (Williams & Fitzgibbon: -1)."""
        self.add_observation(x, _signed(value, -1, "interior"), noise_var=noise_var)

    def add_exterior_point(
        self, x: np.ndarray, value: float = 1.0, *, noise_var: float | None = None
    ) -> None:
        """An exterior point, ``f(x) = value > 0`` (boundary anchor, free space on an approach)."""
        self.add_observation(x, _signed(value, 1, "exterior"), noise_var=noise_var)

    def add_exterior_points(
        self, points: np.ndarray, value: float = 1.0, *, noise_var: float | None = None
    ) -> None:
        """Several exterior points (e.g. free space sampled along an approach line), one update."""
        value = _signed(value, 1, "exterior")
        pts = points_array(points, "points")
        self.add_observations(pts, np.full(len(pts), float(value)), noise_var=noise_var)

    def add_observations(
        self, points: np.ndarray, values: np.ndarray, *, noise_var: float | np.ndarray | None = None
    ) -> None:
        """Condition on k measurements at once (one pass over the grid state for all k)."""
        pts = points_array(points, "points")
        k = pts.shape[0]
        if k == 0:
            return
        vals = values_array(values, k, "values")
        if noise_var is None:
            noise = np.full(k, self.kernel.noise_var)
        else:
            noise = values_array(noise_var, k, "noise_var")
            if np.any(noise <= 0):
                bad = noise[noise <= 0][0]
                raise ValueError(f"noise_var must be > 0, got {bad!r}")
        self._pending.append((pts, vals, noise, np.zeros(k, dtype=np.int8)))
        self._n_pending += k

    def flush(self) -> None:
        """Apply the queued observations now (queries do this by themselves).

        The update is transactional: if it raises (e.g. ``numpy.linalg.LinAlgError`` from a
        factorisation), the posterior is left exactly as it was before the call, with the
        observations still queued, so the next query raises again; :meth:`discard_pending` drops
        them.
        """
        self._flush()

    def discard_pending(self) -> int:
        """Drop the queued (not yet applied) observations; returns how many were dropped."""
        k = self._n_pending
        self._pending = []
        self._n_pending = 0
        return k

    def add_gradient_observations(
        self,
        points: np.ndarray,
        gradients: np.ndarray,
        *,
        noise_var: float | np.ndarray | None = None,
    ) -> None:
        """Condition on ``grad f(x_i) = g_i + eps`` (3 rows per point, one noise variance each).

        ``noise_var``: variance of each gradient component's noise, a number or one per point
        (default the kernel's ``noise_var``).
        """
        pts = points_array(points, "points")
        k = pts.shape[0]
        grads = points_array(gradients, "gradients")
        if grads.shape[0] != k:
            raise ValueError(f"gradients must have shape ({k}, 3), got {grads.shape}")
        if k == 0:
            return
        nv = self.kernel.noise_var if noise_var is None else noise_var
        noise = values_array(nv, k, "noise_var") if np.ndim(nv) else np.full(k, float(nv))
        if np.any(~(noise > 0)):
            bad = noise[~(noise > 0)][0]
            raise ValueError(f"noise_var must be > 0, got {bad!r}")
        self._pending.append(
            (
                np.repeat(pts, 3, axis=0),
                grads.reshape(-1),
                np.repeat(noise, 3),
                np.tile(np.array(GRADIENT_KINDS, dtype=np.int8), k),
            )
        )
        self._n_pending += 3 * k

    def add_surface_normals(
        self,
        points: np.ndarray,
        normals: np.ndarray,
        *,
        noise_var: float | None = None,
        normal_noise_var: float | np.ndarray | None = None,
    ) -> None:
        """Touches that also sense the surface: ``f(x_i) = 0`` and ``grad f(x_i) = s n_i``.

        ``normals`` are outward normals (normalised here; a non-finite or zero-length one raises
        ``ValueError``), ``s`` is :attr:`gradient_scale`. Each touch is one block of 4 rows (the
        value and the 3 components), applied in the same batched update as any other add.
        ``normal_noise_var``: noise variance of each gradient component (default the kernel's
        ``noise_var``).
        """
        pts = points_array(points, "points")
        nrm = np.asarray(normals, dtype=np.float64)
        if nrm.shape != pts.shape:
            raise ValueError(
                f"normals must have shape ({pts.shape[0]}, 3), got {np.shape(normals)}"
            )
        length = np.linalg.norm(nrm, axis=1)
        bad = ~np.isfinite(length) | ~(length > 1e-12)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"normals must be finite and non-zero; row {i} is {nrm[i].tolist()!r}")
        unit = nrm / length[:, None]
        k = len(pts)
        if k == 0:
            return
        nv = self.kernel.noise_var if noise_var is None else positive_float(noise_var, "noise_var")
        gv = self.kernel.noise_var if normal_noise_var is None else normal_noise_var
        gnoise = values_array(gv, k, "normal_noise_var") if np.ndim(gv) else np.full(k, float(gv))
        if np.any(~(gnoise > 0)):
            raise ValueError(f"normal_noise_var must be > 0, got {gnoise[~(gnoise > 0)][0]!r}")
        # Interleaved blocks [f, df/dx, df/dy, df/dz] per touch.
        vals = np.column_stack([np.zeros(k), self.gradient_scale * unit]).reshape(-1)
        noise = np.column_stack([np.full(k, nv), np.repeat(gnoise[:, None], 3, axis=1)])
        kinds = np.tile(np.array((VALUE, *GRADIENT_KINDS), dtype=np.int8), k)
        self._pending.append((np.repeat(pts, 4, axis=0), vals, noise.reshape(-1), kinds))
        self._n_pending += 4 * k

    def _flush(self) -> None:
        """Apply the queued observations as one batched update (one grid GEMM per 32 of them).

        Adds are queued and applied together at the next query, so a touch plus its free-space
        points (several ``add_*`` calls) cost one pass over the grid state; a sphere refit due in
        the same batch is fused into that pass. All or nothing: a failure restores the state
        from before the call and keeps the queue (see :meth:`flush`).
        """
        if not self._pending:
            return
        pts = np.concatenate([p[0] for p in self._pending])
        vals = np.concatenate([p[1] for p in self._pending])
        noise = np.concatenate([p[2] for p in self._pending])
        kinds = np.concatenate([p[3] for p in self._pending])
        # Rows >= n of the per-observation arrays are scratch space; everything else an update
        # may change is saved here and put back if any chunk fails.
        n0 = self._n
        saved = (self._prior, self._w[:n0].copy(), self._mean, self._var, self._dual_coef)
        model_state = (self._hypotheses, self._evidence)
        try:
            self._apply(pts, vals, noise, kinds)
        except BaseException:
            self._n = n0
            self._prior, w, self._mean, self._var, self._dual_coef = saved
            self._hypotheses, self._evidence = model_state
            self._w[:n0] = w
            raise
        self._pending = []
        self._n_pending = 0

    def _apply(
        self, pts: np.ndarray, vals: np.ndarray, noise: np.ndarray, kinds: np.ndarray
    ) -> None:
        new_prior = self._refitted_prior(pts, vals, kinds)
        # Chunks bound the (k, G) temporaries of a large batch (e.g. many queued anchors).
        for lo in range(0, len(pts), _MAX_BATCH):
            sl = slice(lo, lo + _MAX_BATCH)
            self._append(
                pts[sl], vals[sl], noise[sl], new_prior if lo == 0 else None, kinds=kinds[sl]
            )

    def _refitted_prior(
        self, pts: np.ndarray, vals: np.ndarray, kinds: np.ndarray
    ) -> PriorMean | None:
        """The sphere prior (or the :class:`PriorModel`) refitted for a batch of rows
        (``None``: keep the current prior)."""
        is_surf = (vals == 0.0) & (kinds == VALUE)
        if self._model is not None:
            return self._model_refit(pts, vals, kinds)
        if not (self._auto_sphere and np.any(is_surf)):
            return None
        n = self._n
        old_surf = self._x[:n][(self._y[:n] == 0.0) & (self._kind[:n] == VALUE)]
        surf = np.concatenate([old_surf, pts[is_surf]])
        # Touches that are all at one point do not determine a sphere: keep the mean.
        if len(surf) < 4 or not np.ptp(surf, axis=0).max() > 0.0:
            return None
        fitted = fit_sphere(surf, radius_scale=self.sphere_radius_scale)
        old = self._prior
        if (
            not isinstance(old, SphereMean)
            or np.linalg.norm(fitted.centre - old.centre) + abs(fitted.radius - old.radius)
            > self.sphere_refit_tol
        ):
            return fitted
        return None

    def _model_refit(
        self, pts: np.ndarray, vals: np.ndarray, kinds: np.ndarray, *, commit: bool = True
    ) -> PriorMean | None:
        """The :class:`PriorModel`'s fit to every row so far plus a batch that adds surface or
        free-space points (``None`` for a batch of gradient or interior rows only).

        A model that offers several hypotheses (a list from :meth:`PriorModel.fit`) is scored
        prequentially on what a touch measures: how far along its approach line the surface
        is. Before a batch's contacts are conditioned on, each hypothesis of the last refit
        predicts, with its GP posterior mean from the rows so far, where each touch's line
        (from its start, the exterior row that follows the contact in the batch, through the
        contact) first meets the surface; the absolute error of that prediction against the
        contact (normalised units) accumulates per hypothesis (:meth:`_predictive_scores`).
        The hypothesis with the lowest score is the prior; the first on a tie. A hypothesis
        may be ``None`` (not yet available): scoring starts once none is. A refitted sphere
        hypothesis within ``sphere_refit_tol`` of the last one keeps the last one (the sphere
        prior's own rule). With ``commit=False`` (a look-ahead) the scores are not updated.
        """
        if not np.any((vals >= 0.0) & (kinds == VALUE)):
            return None
        n = self._n
        x = np.concatenate([self._x[:n], pts])
        y = np.concatenate([self._y[:n], vals])
        kind = np.concatenate([self._kind[:n], kinds])
        value = kind == VALUE
        surface = x[value & (y == 0.0)]
        free = x[value & (y > 0.0)]
        normals = None
        if np.any(kind != VALUE):
            # a touch with a normal is a block of 4 rows at one point: value, d/dx, d/dy, d/dz
            normals = np.zeros_like(surface)
            at = {tuple(p): i for i, p in enumerate(surface)}
            g = np.stack([y[kind == c] for c in (1, 2, 3)], axis=1) / self.gradient_scale
            for p, v in zip(x[kind == 1], g):
                i = at.get(tuple(p))
                if i is not None:
                    normals[i] = v / max(float(np.linalg.norm(v)), 1e-12)
        fitted = self._model.fit(surface, normals, free)
        if isinstance(fitted, PriorMean):
            return fitted
        hyps = tuple(fitted)
        old = self._hypotheses
        if len(old) == len(hyps):
            # a refit that moved a sphere by less than sphere_refit_tol keeps the old sphere,
            # as the sphere prior does: its hypothesis is then that prior, exactly
            hyps = tuple(
                o if _same_sphere(o, h, self.sphere_refit_tol) else h for o, h in zip(old, hyps)
            )
        evidence = self._evidence
        if len(evidence) != len(hyps):
            evidence = np.zeros(len(hyps))
        # scored once every hypothesis exists (a model may offer one only from some contacts on)
        if len(old) == len(hyps) and all(h is not None for h in old) and n:
            if np.any((vals == 0.0) & (kinds == VALUE)):
                evidence = evidence + self._predictive_scores(old, pts, vals, kinds)
        if commit:
            self._hypotheses, self._evidence = hyps, evidence
        ready = [j for j, h in enumerate(hyps) if h is not None]
        return hyps[min(ready, key=lambda j: evidence[j])]

    def _predictive_scores(
        self,
        hyps: tuple,
        pts: np.ndarray,
        vals: np.ndarray,
        kinds: np.ndarray,
        *,
        beyond: float = 0.5,
        step: float = 0.01,
    ) -> np.ndarray:
        """Per hypothesis, the summed error (normalised units) of its prediction of where each
        touch of a batch met the surface, from the stored rows (before the batch).

        A contact followed in the batch by an exterior row (before the next contact) is a touch
        along the line from that row (the line's start) through the contact: the prediction is
        the first point of the line where the hypothesis's GP posterior mean reaches zero
        (sampled every ``step``, interpolated), searched up to ``beyond`` past the contact; the
        error is its distance to the contact (``beyond`` if there is none; a line that starts
        inside the predicted surface errs by its length). A contact without a line errs by the
        first-order distance to the predicted surface, ``|mu| / |grad mu|`` (at most
        ``beyond``)."""
        n = self._n
        chol = self._chol[:n, :n]
        xs, ks = self._x[:n], self._kind[:n]
        ws = [
            scipy.linalg.solve_triangular(
                chol, self._residuals(h, xs, self._y[:n], ks), lower=True, check_finite=False
            )
            for h in hyps
        ]
        out = np.zeros(len(hyps))
        rays, lone = _approach_rays(pts, vals, kinds)
        for start, contact in rays:
            length = float(np.linalg.norm(contact - start))
            u = (contact - start) / length
            t = np.arange(0.0, length + beyond + 0.5 * step, step)
            q = start + t[:, None] * u
            b = scipy.linalg.solve_triangular(
                chol,
                self._cov(q, np.zeros(len(q), np.int8), xs, ks).T,
                lower=True,
                check_finite=False,
            )
            for j, (h, w) in enumerate(zip(hyps, ws)):
                mu = np.asarray(h(q), dtype=np.float64) + b.T @ w
                out[j] += abs(_first_zero(t, mu, length + beyond) - length)
        if len(lone):
            # value and gradient rows at each lone contact: (4 m) rows
            q = np.repeat(lone, 4, axis=0)
            qk = np.tile(np.array((VALUE, *GRADIENT_KINDS), dtype=np.int8), len(lone))
            b = scipy.linalg.solve_triangular(
                chol, self._cov(q, qk, xs, ks).T, lower=True, check_finite=False
            )
            for j, (h, w) in enumerate(zip(hyps, ws)):
                mu = (self._prior_values(h, q, qk) + b.T @ w).reshape(-1, 4)
                g = np.linalg.norm(mu[:, 1:], axis=1)
                d = np.abs(mu[:, 0]) / np.maximum(g, 1e-12)
                out[j] += float(np.sum(np.minimum(d, beyond)))
        return out

    def pending_observations(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The queued (not yet applied) rows: points (k, 3), values, noise variances, kinds."""
        if not self._pending:
            z = np.zeros(0)
            return np.zeros((0, 3)), z, z.copy(), np.zeros(0, dtype=np.int8)
        return tuple(np.concatenate([p[i] for p in self._pending]) for i in range(4))

    def queue_view(self) -> GPISPosterior:
        """A look-ahead view: it shares this posterior's state (O(1), nothing copied) and only
        queues adds; any query on it raises ``RuntimeError``. Read what was queued with
        :meth:`pending_observations` (e.g. :func:`~tactile_envs.gpis.fantasy_predict`)."""
        self._flush()
        view = object.__new__(_QueueView)
        view.__dict__.update(self.__dict__)
        view._pending = []
        view._n_pending = 0
        return view

    def set_prior_mean(self, prior_mean: PriorMean | float) -> None:
        """Replace ``m(x)``: recomputes ``w`` (O(n^2)) and the grid mean (O(nG))."""
        if isinstance(prior_mean, numbers.Real) and not isinstance(prior_mean, bool):
            prior_mean = ConstantMean(float(prior_mean))
        if not isinstance(prior_mean, PriorMean):
            raise TypeError(f"prior_mean must be a number or a PriorMean, got {prior_mean!r}")
        self._flush()
        n = self._n
        # Computed first and committed together, so a failure changes nothing.
        w = self._w[:n].copy()
        alpha = None
        if n:
            r = self._residuals(prior_mean, self._x[:n], self._y[:n], self._kind[:n])
            w = scipy.linalg.solve_triangular(self._chol[:n, :n], r, lower=True, check_finite=False)
            alpha = scipy.linalg.solve_triangular(
                self._chol[:n, :n], w, lower=True, trans="T", check_finite=False
            )
        mean = self._mean
        if self.grid is not None:
            mean = prior_mean(self._grid_points).astype(np.float64)
            if n:
                mean += self._grid_combination(alpha[:, None], n)[0]
        self._prior = prior_mean
        self._w[:n] = w
        self._dual_coef = alpha
        self._mean = mean

    # ------------------------------------------------------------------ internals
    def _ensure_capacity(self, needed: int) -> None:
        cap = self._x.shape[0]
        if needed <= cap:
            return
        new_cap = max(needed, 2 * cap)
        n = self._n
        x = np.empty((new_cap, 3))
        x[:n] = self._x[:n]
        chol = np.zeros((new_cap, new_cap))
        chol[:n, :n] = self._chol[:n, :n]
        grow = {}
        for name in ("_y", "_noise", "_jitter", "_w"):
            arr = np.zeros(new_cap)
            arr[:n] = getattr(self, name)[:n]
            grow[name] = arr
        kind = np.zeros(new_cap, dtype=np.int8)
        kind[:n] = self._kind[:n]
        self._x, self._chol, self._kind = x, chol, kind
        for name, arr in grow.items():
            setattr(self, name, arr)
        if self._exy is not None:
            exy = np.empty((new_cap, self._exy.shape[1]), dtype=self.grid_dtype)
            exy[:n] = self._exy[:n]
            ez = np.empty((new_cap, self._ez.shape[1]), dtype=self.grid_dtype)
            ez[:n] = self._ez[:n]
            self._exy, self._ez = exy, ez

    def _axis_factors(
        self, pts: np.ndarray, kinds: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis factors of ``k(p, grid)``: ``E_xy`` (k, Rx Ry), ``sigma_0^2 E_z`` (k, Rz).

        A gradient row of kind ``c + 1`` has its axis-``c`` factor multiplied by
        ``(axis_c - p_c) / sigma_l^2`` (the row ``d/dp_c k(grid, p)``).
        """
        ax, ay, az = self.grid.axes
        inv = self.kernel._inv_two_l2
        ex = np.exp(-inv * (pts[:, 0:1] - ax[None, :]) ** 2)
        ey = np.exp(-inv * (pts[:, 1:2] - ay[None, :]) ** 2)
        ez = self.kernel.signal_var * np.exp(-inv * (pts[:, 2:3] - az[None, :]) ** 2)
        if kinds is not None and np.any(kinds):
            inv_l2 = 2.0 * inv
            for c, (axis, fac) in enumerate(((ax, ex), (ay, ey), (az, ez))):
                rows = kinds == c + 1
                if np.any(rows):
                    fac[rows] *= inv_l2 * (axis[None, :] - pts[rows, c : c + 1])
        exy = (ex[:, :, None] * ey[:, None, :]).reshape(len(pts), -1)
        return exy, ez

    def _grid_combination(self, coeffs: np.ndarray, stop: int) -> np.ndarray:
        """``sum_j coeffs[j, i] k(x_j, grid)`` over the first ``stop`` stored rows -> (k, G).

        One GEMM ``E_xy^T (RxRy x stop) @ (coeffs[:, i] * E_z)`` (stop x k Rz).
        """
        k = coeffs.shape[1]
        rz = self._ez.shape[1]
        right = (coeffs.astype(self.grid_dtype)[:, :, None] * self._ez[:stop, None, :]).reshape(
            stop, k * rz
        )
        prod = self._exy[:stop].T @ right  # (RxRy, k Rz)
        out = prod.reshape(-1, k, rz).transpose(1, 0, 2).reshape(k, -1)
        return out.astype(np.float64, copy=False)

    def _append(
        self,
        pts: np.ndarray,
        vals: np.ndarray,
        noise: np.ndarray,
        new_prior: PriorMean | None = None,
        *,
        kinds: np.ndarray | None = None,
    ) -> None:
        n = self._n
        k = pts.shape[0]
        kinds = np.zeros(k, dtype=np.int8) if kinds is None else np.asarray(kinds, np.int8)
        self._ensure_capacity(n + k)
        kern = self.kernel
        # Nothing observable changes until the final commit, so a failure leaves a valid state.
        prior = self._prior if new_prior is None else new_prior
        w_old = self._w[:n]
        if new_prior is not None and n:
            w_old = scipy.linalg.solve_triangular(
                self._chol[:n, :n],
                self._residuals(new_prior, self._x[:n], self._y[:n], self._kind[:n]),
                lower=True,
                check_finite=False,
            )
        k22 = self._cov(pts, kinds, pts, kinds)
        k22[np.diag_indices(k)] += noise
        if n:
            l11 = self._chol[:n, :n]
            # K(X, P) as an F-ordered (n, k) array: solve_triangular is much faster that way.
            k12 = self._cov(pts, kinds, self._x[:n], self._kind[:n]).T
            a = scipy.linalg.solve_triangular(l11, k12, lower=True, check_finite=False)
            s = k22 - a.T @ a
        else:
            a = np.zeros((0, k))
            s = k22
        s = 0.5 * (s + s.T)
        l22, jit = robust_cholesky(s, scale=kern.signal_var)
        r = self._residuals(prior, pts, vals, kinds)
        w_new = scipy.linalg.solve_triangular(l22, r - a.T @ w_old, lower=True, check_finite=False)

        self._x[n : n + k] = pts
        if self.grid is not None:
            exy, ez = self._axis_factors(pts, kinds)
            self._exy[n : n + k] = exy
            self._ez[n : n + k] = ez
            if n:
                b = scipy.linalg.solve_triangular(
                    self._chol[:n, :n], a, lower=True, trans="T", check_finite=False
                )
                coeffs = np.vstack([-b, np.eye(k)])
            else:
                coeffs = np.eye(k)
            refit_mean = new_prior is not None and n > 0
            if refit_mean:
                # The refitted prior changes Sigma^-1 (Y - m): same GEMM, one more column.
                alpha_old = scipy.linalg.solve_triangular(
                    self._chol[:n, :n], w_old, lower=True, trans="T", check_finite=False
                )
                coeffs = np.column_stack([coeffs, np.concatenate([alpha_old, np.zeros(k)])])
            combo = self._grid_combination(coeffs, n + k)
            cross = combo[:k]  # Sigma(P, grid | X), (k, G)
            if k == 1:
                u = cross / l22[0, 0]
            else:
                l22_inv = scipy.linalg.solve_triangular(
                    l22, np.eye(k), lower=True, check_finite=False
                )
                u = l22_inv @ cross
            if new_prior is not None:
                mean = new_prior(self._grid_points).astype(np.float64)
                if refit_mean:
                    mean += combo[k]
            else:
                mean = self._mean.copy()
            mean += w_new @ u
            var = self._var - np.einsum("ij,ij->j", u, u)
            self._mean, self._var = mean, var

        self._prior = prior
        self._w[:n] = w_old

        self._y[n : n + k] = vals
        self._kind[n : n + k] = kinds
        self._noise[n : n + k] = noise
        self._jitter[n : n + k] = jit
        self._chol[n : n + k, :n] = a.T
        self._chol[n : n + k, n : n + k] = l22
        self._w[n : n + k] = w_new
        self._n = n + k
        self._dual_coef = None

    def _cov(
        self, a: np.ndarray, kinds_a: np.ndarray, b: np.ndarray, kinds_b: np.ndarray
    ) -> np.ndarray:
        """Covariance of rows (``a``, ``kinds_a``) with rows (``b``, ``kinds_b``)."""
        if not (np.any(kinds_a) or np.any(kinds_b)):
            return self.kernel.cross(a, b)  # the point-only path
        return self.kernel.joint_cross(a, kinds_a, b, kinds_b)

    @classmethod
    def _residuals(
        cls, prior: PriorMean, pts: np.ndarray, vals: np.ndarray, kinds: np.ndarray
    ) -> np.ndarray:
        """``y - m`` of each row, the residual the GP models.

        Under a prior whose values are signed distances (``prior.signed_distance``, e.g. a
        learned shape basis), an exterior row (``y > 0``) or interior row (``y < 0``) states a
        sign, not a value: its residual is ``max(d - m, 0)`` (``min(-d - m, 0)`` inside), ``d``
        the prior's ``sign_margin``; zero where the prior already has the sign. The +-1 labels
        of Williams & Fitzgibbon would otherwise pull a signed-distance mean towards +-1 a
        length scale around every anchor and free-space point.
        """
        r = vals - cls._prior_values(prior, pts, kinds)
        if getattr(prior, "signed_distance", False):
            sign_rows = (kinds == VALUE) & (vals != 0.0)
            if np.any(sign_rows):
                d = float(prior.sign_margin)
                m = vals[sign_rows] - r[sign_rows]
                r[sign_rows] = np.where(
                    vals[sign_rows] > 0, np.maximum(d - m, 0.0), np.minimum(-d - m, 0.0)
                )
        return r

    @staticmethod
    def _prior_values(prior: PriorMean, pts: np.ndarray, kinds: np.ndarray) -> np.ndarray:
        """The prior mean of each row: ``m(x)`` for a value row, ``dm/dx_c`` for a gradient row."""
        out = np.asarray(prior(pts), dtype=np.float64)
        grad_rows = np.flatnonzero(kinds)
        if len(grad_rows):
            out = out.copy()
            g = prior.gradient(pts[grad_rows])
            out[grad_rows] = g[np.arange(len(grad_rows)), kinds[grad_rows] - 1]
        return out

    def _dual_coef_vec(self) -> np.ndarray:
        """``Sigma_XX^-1 (Y - m(X)) = L^-T w`` (cached until the next update)."""
        self._flush()
        if self._dual_coef is None:
            n = self._n
            self._dual_coef = scipy.linalg.solve_triangular(
                self._chol[:n, :n], self._w[:n], lower=True, trans="T", check_finite=False
            )
        return self._dual_coef

    def _require_grid(self) -> RegularGrid:
        self._flush()
        if self.grid is None:
            raise ValueError("this posterior was built with grid=None; use predict(points)")
        return self.grid

    # ------------------------------------------------------------------ queries
    def mean_grid(self) -> np.ndarray:
        """Posterior mean (Eq. 3.7) on the grid, shape ``grid.shape`` (a fresh float64 array)."""
        grid = self._require_grid()
        return self._mean.reshape(grid.shape).copy()

    def variance_grid(self) -> np.ndarray:
        """Posterior variance of ``f`` (Eq. 3.8) on the grid, shape ``grid.shape``, clipped at 0."""
        grid = self._require_grid()
        return np.maximum(self._var, 0.0).reshape(grid.shape)

    def mean_variance(self) -> float:
        """``nu_n = tr(V(X | X_sn)) / N`` over the grid points (Eq. 3.22)."""
        self._require_grid()
        return float(np.mean(np.maximum(self._var, 0.0)))

    def predict(
        self, points: np.ndarray, *, return_var: bool = True, chunk_size: int = 8192
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Posterior mean (Eq. 3.7) and, by default, latent variance (Eq. 3.8) at arbitrary points.

        Evaluated ``chunk_size`` points at a time, so memory stays O(n * chunk_size).
        """
        pts = points_array(points, "points")
        chunk_size = positive_int(chunk_size, "chunk_size")
        self._flush()
        p = pts.shape[0]
        mean = self._prior(pts).astype(np.float64)
        var = np.full(p, self.kernel.signal_var)
        n = self._n
        if n and p:
            alpha = self._dual_coef_vec()
            l11 = self._chol[:n, :n]
            for lo in range(0, p, chunk_size):
                sl = slice(lo, min(lo + chunk_size, p))
                kinds = self._kind[:n]
                kpx = self._cov(pts[sl], np.zeros(len(pts[sl]), np.int8), self._x[:n], kinds)
                mean[sl] += kpx @ alpha
                if return_var:
                    b = scipy.linalg.solve_triangular(l11, kpx.T, lower=True, check_finite=False)
                    var[sl] -= np.einsum("ij,ij->j", b, b)
        if not return_var:
            return mean
        return mean, np.maximum(var, 0.0)

    def predict_gradient(self, points: np.ndarray, *, chunk_size: int = 8192) -> np.ndarray:
        """Gradient of the posterior mean, ``grad m(x) + sum_j alpha_j grad k(x, x_j)`` (p, 3).

        Normalised, it is the outward surface normal on the zero level set (f < 0 inside).
        """
        return self.mean_gradient()(points, chunk_size=chunk_size)

    def mean_gradient(self) -> MeanGradient:
        """The gradient of the current posterior mean as a function of its own: it keeps the
        prior, ``alpha`` and the rows as they are now, so later updates do not change it (for
        gradients wanted later at points not yet known, e.g. normals at a few candidates)."""
        self._flush()
        n = self._n
        alpha = self._dual_coef_vec() if n else np.zeros(0)
        return MeanGradient(
            self._prior, alpha, self._x[:n].copy(), self._kind[:n].copy(), self.kernel
        )

    # ------------------------------------------------------------------ copies
    _PER_OBS = ("_x", "_y", "_noise", "_jitter", "_w", "_kind", "_exy", "_ez")

    def _trimmed_state(self, spare: int) -> dict:
        """Copies of the state arrays with capacity ``n + spare``."""
        n = self._n
        cap = n + spare
        out = {}
        for name in self._PER_OBS:
            arr = getattr(self, name)
            if arr is None:
                out[name] = None
                continue
            new = np.zeros((cap, *arr.shape[1:]), dtype=arr.dtype)
            new[:n] = arr[:n]
            out[name] = new
        chol = np.zeros((cap, cap))
        chol[:n, :n] = self._chol[:n, :n]
        out["_chol"] = chol
        return out

    def copy(self) -> GPISPosterior:
        """An independent posterior with the same state: O(n^2 + n R^2 + G) copying."""
        self._flush()
        new = object.__new__(GPISPosterior)
        new.__dict__.update(self.__dict__)
        new.__dict__.update(self._trimmed_state(16))
        new._dual_coef = None if self._dual_coef is None else self._dual_coef.copy()
        new._pending = []
        new._n_pending = 0
        if self._mean is not None:
            new._mean = self._mean.copy()
            new._var = self._var.copy()
        return new

    __copy__ = copy

    def __deepcopy__(self, memo: dict) -> GPISPosterior:
        return self.copy()

    def __getstate__(self) -> dict:
        self._flush()
        state = self.__dict__.copy()
        state.update(self._trimmed_state(0))
        state["_grid_points"] = None
        state["_dual_coef"] = None
        state["_pending"] = []
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        if "_kind" not in state:  # pickled before gradient observations existed
            self._kind = np.zeros(len(self._y), dtype=np.int8)
            self.gradient_scale = 1.0
        self.__dict__.update(self._trimmed_state(16))
        self._grid_points = self.grid.points if self.grid is not None else None

    def __repr__(self) -> str:
        return (
            f"GPISPosterior(n_observations={self.n_observations}, kernel={self.kernel!r}, "
            f"grid={self.grid!r}, prior_mean={self._prior!r})"
        )


class _QueueView(GPISPosterior):
    """:meth:`GPISPosterior.queue_view`: shares the state, so it must never apply an update."""

    def _flush(self) -> None:
        if self._pending:
            raise RuntimeError(
                "a queue_view() of a posterior cannot be queried; read pending_observations()"
            )


class MeanGradient:
    """The gradient of one GPIS posterior mean, ``grad m(x) + sum_j alpha_j grad cov(f(x), y_j)``
    (value rows and gradient rows alike), frozen at the moment it was taken
    (:meth:`GPISPosterior.mean_gradient`). Picklable; called on (p, 3) points."""

    def __init__(
        self,
        prior: PriorMean,
        alpha: np.ndarray,
        xs: np.ndarray,
        kinds: np.ndarray,
        kernel: SquaredExponentialKernel,
    ) -> None:
        self.prior, self.alpha, self.xs, self.kinds, self.kernel = prior, alpha, xs, kinds, kernel

    def __call__(self, points: np.ndarray, *, chunk_size: int = 8192) -> np.ndarray:
        pts = points_array(points, "points")
        chunk_size = positive_int(chunk_size, "chunk_size")
        grad = self.prior.gradient(pts).astype(np.float64)
        xs, kinds, alpha = self.xs, self.kinds, self.alpha
        if len(xs) and len(pts):
            inv_l2 = 1.0 / self.kernel.sigma_l**2
            for lo in range(0, len(pts), chunk_size):
                sl = slice(lo, min(lo + chunk_size, len(pts)))
                ka = self.kernel.cross(pts[sl], xs) * alpha[None, :]
                if not np.any(kinds):
                    grad[sl] -= inv_l2 * (pts[sl] * ka.sum(axis=1)[:, None] - ka @ xs)
                    continue
                grad[sl] += self._gradient_rows_term(pts[sl], ka, xs, kinds, inv_l2)
        return grad

    @staticmethod
    def _gradient_rows_term(
        p: np.ndarray, ka: np.ndarray, xs: np.ndarray, kinds: np.ndarray, inv_l2: float
    ) -> np.ndarray:
        """``sum_j alpha_j d/dp cov(f(p), y_j)`` for mixed rows; ``ka = k(p, x_j) alpha_j``.

        Value row: ``-k r / l^2``; gradient row of axis ``d``: ``k (e_d / l^2 - r r_d / l^4)``,
        ``r = p - x_j``.
        """
        value = kinds == VALUE
        kv = ka[:, value]
        out = -inv_l2 * (p * kv.sum(axis=1)[:, None] - kv @ xs[value])
        gidx = np.flatnonzero(~value)
        axes = kinds[gidx].astype(np.intp) - 1
        kg = ka[:, gidx]  # (p, g)
        xg = xs[gidx]
        rd = p[:, axes] - xg[np.arange(len(gidx)), axes][None, :]  # (p, g)
        for c in range(3):
            out[:, c] += inv_l2 * kg[:, axes == c].sum(axis=1)
        s = kg * rd
        out -= inv_l2 * inv_l2 * (p * s.sum(axis=1)[:, None] - s @ xg)
        return out
