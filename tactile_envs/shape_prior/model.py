"""The learned shape basis: what the object suite teaches about shapes, as a GPIS prior mean.

A signed distance field ``d(u)`` in the region's normalised frame (:mod:`.data`) is modelled as
the mean shape plus a linear combination of the ``r`` leading principal components of the
training shapes,

    d(u) ~ m_0(u) + sum_i a_i phi_i(u),     a_i ~ N(0, lambda_i),

with ``lambda_i`` the variance of the training shapes along component ``i`` (a probabilistic PCA
of the suite's signed distances). The fields are stored on a ``B^3`` lattice over ``[-1, 1]^3``
and read anywhere by trilinear interpolation, so one model serves every grid resolution ``R``.

Conditioned on the touches (:meth:`ShapeBasis.fit`), the coefficients' posterior mean gives a
prior mean ``m(u) = m_0(u) + phi(u)^T a`` (:class:`LearnedShapeMean`) that the GPIS refits as
touches arrive; the GPIS models the residual ``f - m`` with its SE kernel, so its posterior mean
and variance keep their meaning (Eq. 3.7, 3.8 with a data-dependent ``m``). Three ways to
choose ``a`` (``variant``):

* ``"basis"``: Bayesian linear regression of the touches on the basis (contacts observe
  ``d = 0``, contact normals observe ``grad d = n``, free-space points that the fit would put
  inside are pulled to a small positive distance), from the prior ``a ~ N(0, Lambda)``;
* ``"template"``: the training shape (its coefficients) that agrees best with the same
  observations: a nearest-neighbour shape retrieval;
* ``"refined"`` (the shipped model's): the same regression, from a prior centred on the mean of
  the ``templates`` best training shapes with ``refine_scale`` times their spread: a retrieved
  shape, adjusted to the touches.

File format: an ``.npz`` written by :func:`tactile_envs.io.atomic_save_npz` (kind
:data:`MODEL_KIND`, version :data:`MODEL_VERSION`) with the arrays ``mean`` (B, B, B),
``components`` (r, B, B, B), ``variances`` (r,), ``coefficients`` (N, r) and a header holding the
lattice, the region margin it was trained for, the conditioning settings and its training and
validation records.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..gpis.prior import PriorMean
from ..io import atomic_save_npz, load_versioned_npz

__all__ = [
    "MODEL_KIND",
    "MODEL_VERSION",
    "VARIANTS",
    "FitCache",
    "LearnedShapeMean",
    "ShapeBasis",
    "fit_shape_basis",
]

MODEL_KIND = "tactile-envs-shape-prior"
MODEL_VERSION = 1
VARIANTS = ("basis", "template", "refined")
_ARRAYS = ("mean", "components", "variances", "coefficients")
_SHORTLIST = 64  # library shapes whose free-space agreement is checked
_GRID_CACHE = 4  # point arrays (grids) whose trilinear corners are kept


@dataclass(frozen=True, eq=False)
class ShapeBasis:
    """Mean shape, principal components and their variances on a ``lattice^3`` lattice.

    Parameters
    ----------
    mean, components:
        ``m_0`` (B, B, B) and ``phi`` (r, B, B, B), normalised signed distances (float32).
    variances:
        ``lambda`` (r,): the training shapes' variance along each component.
    coefficients:
        (N, r) coefficients of the training shapes (the ``"template"`` variant's library).
    margin:
        Region margin (fraction of the object's largest extent) the shapes were boxed with; an
        estimate on a region with another margin sees shapes at another scale.
    surface_noise:
        Variance of the basis's own error at the surface (normalised units squared): the noise of
        a contact's ``d = 0`` observation in :meth:`fit`.
    normal_noise:
        Variance of a sensed normal's components in :meth:`fit`.
    variant:
        The conditioning :meth:`fit` uses by default (``"basis"`` or ``"template"``), chosen at
        training by the held-out comparison.
    refine_scale:
        ``"refined"``: the coefficients' prior around the chosen template has ``refine_scale``
        times the training variances.
    templates:
        ``"refined"``: the fit starts from the mean coefficients of this many best templates.
    """

    mean: np.ndarray
    components: np.ndarray
    variances: np.ndarray
    coefficients: np.ndarray
    margin: float
    surface_noise: float
    normal_noise: float = 0.05
    variant: str = "refined"
    refine_scale: float = 0.2
    templates: int = 5
    explained: float = float("nan")
    training: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        b = self.mean.shape[0]
        if self.mean.shape != (b, b, b) or self.components.shape[1:] != (b, b, b):
            raise ValueError(
                f"mean must be (B, B, B) and components (r, B, B, B), got {self.mean.shape} and "
                f"{self.components.shape}"
            )
        r = self.components.shape[0]
        if (
            self.variances.shape != (r,)
            or self.coefficients.ndim != 2
            or (self.coefficients.shape[1] != r)
        ):
            raise ValueError(
                f"variances must be ({r},) and coefficients (N, {r}), got "
                f"{self.variances.shape} and {self.coefficients.shape}"
            )
        if not np.all(self.variances > 0):
            raise ValueError("variances must be > 0")
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {self.variant!r}")
        flat = np.ascontiguousarray(self.components.reshape(r, -1), dtype=np.float32)
        object.__setattr__(self, "_flat", flat)
        object.__setattr__(self, "_mean_flat", np.ascontiguousarray(self.mean.reshape(-1)))
        object.__setattr__(self, "_library", np.asarray(self.coefficients, dtype=np.float32))
        object.__setattr__(self, "_grid_cache", {})

    # ------------------------------------------------------------------ shape
    @property
    def lattice(self) -> int:
        """Lattice nodes per axis ``B``."""
        return int(self.mean.shape[0])

    @property
    def rank(self) -> int:
        """Number of components ``r``."""
        return int(self.components.shape[0])

    def project(self, sdf_rows: np.ndarray) -> np.ndarray:
        """Least-squares coefficients (N, r) of lattices (N, B^3) (orthonormal components)."""
        rows = np.asarray(sdf_rows, dtype=np.float32).reshape(len(sdf_rows), -1)
        return (rows - self._mean_flat) @ self._flat.T

    def reconstruct(self, coefficients: np.ndarray) -> np.ndarray:
        """Lattices (N, B^3) of coefficients (N, r)."""
        c = np.asarray(coefficients, dtype=np.float32).reshape(-1, self.rank)
        return self._mean_flat + c @ self._flat

    # ------------------------------------------------------------------ interpolation
    def _corners(
        self, points: np.ndarray, gradient: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Trilinear corners of points in ``[-1, 1]^3`` (clamped): flat indices (p, 8),
        weights (p, 8) and, with ``gradient``, their derivatives (p, 8, 3) in normalised units.

        The value corners of the last point array seen are kept (the GPIS asks for its grid at
        every refit)."""
        if not gradient:
            cached = self._grid_cache.get(id(points))
            if cached is not None and cached[0] is points:
                return cached[1], cached[2], None
        b = self.lattice
        h = 2.0 / (b - 1)
        t = (np.clip(np.asarray(points, dtype=np.float64), -1.0, 1.0) + 1.0) / h
        i0 = np.clip(np.floor(t).astype(np.int64), 0, b - 2)
        f = t - i0
        g = 1.0 - f
        base = (i0[:, 0] * b + i0[:, 1]) * b + i0[:, 2]
        offsets = np.array(
            [(dx * b + dy) * b + dz for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)]
        )
        idx = base[:, None] + offsets
        wx = np.stack([g[:, 0], f[:, 0]], axis=1)
        wy = np.stack([g[:, 1], f[:, 1]], axis=1)
        wz = np.stack([g[:, 2], f[:, 2]], axis=1)
        w = (wx[:, :, None, None] * wy[:, None, :, None] * wz[:, None, None, :]).reshape(-1, 8)
        if not gradient:
            if isinstance(points, np.ndarray) and len(points) > 1000:
                # the grids of the few latest posteriors (their arrays are kept alive here, so
                # an id is never reused while its entry exists)
                if len(self._grid_cache) >= _GRID_CACHE:
                    self._grid_cache.pop(next(iter(self._grid_cache)))
                self._grid_cache[id(points)] = (points, idx, w)
            return idx, w, None
        sgn = np.array([-1.0, 1.0]) / h
        dw = np.empty((len(t), 8, 3))
        dw[:, :, 0] = (
            sgn[None, :, None, None] * wy[:, None, :, None] * wz[:, None, None, :]
        ).reshape(-1, 8)
        dw[:, :, 1] = (
            wx[:, :, None, None] * sgn[None, None, :, None] * wz[:, None, None, :]
        ).reshape(-1, 8)
        dw[:, :, 2] = (
            wx[:, :, None, None] * wy[:, None, :, None] * sgn[None, None, None, :]
        ).reshape(-1, 8)
        return idx, w, dw

    def features(self, points: np.ndarray, gradient: bool = True) -> tuple[np.ndarray, ...]:
        """``m_0(u)`` (p,), ``phi(u)`` (p, r) and, with ``gradient``, ``grad m_0`` (p, 3) and
        ``grad phi`` (p, 3, r) (else ``None`` twice)."""
        idx, w, dw = self._corners(points, gradient=gradient)
        m0 = self._mean_flat[idx]  # (p, 8)
        ph = self._flat[:, idx]  # (r, p, 8)
        values = (np.einsum("pc,pc->p", w, m0), np.einsum("pc,rpc->pr", w, ph))
        if not gradient:
            return (*values, None, None)
        return (
            *values,
            np.einsum("pcd,pc->pd", dw, m0),
            np.einsum("pcd,rpc->pdr", dw, ph),
        )

    def field(self, coefficients: np.ndarray) -> np.ndarray:
        """The lattice (B^3,) of ``m_0 + phi^T a`` (float32, as the stored basis)."""
        a = np.asarray(coefficients, dtype=np.float32)
        return self._mean_flat + a @ self._flat

    # ------------------------------------------------------------------ conditioning
    def fit(
        self,
        surface: np.ndarray,
        normals: np.ndarray | None = None,
        free: np.ndarray | None = None,
        *,
        variant: str | None = None,
        free_distance: float = 0.02,
        contact_noise: float = 0.0,
        cache: FitCache | None = None,
    ) -> LearnedShapeMean:
        """The prior mean conditioned on touches in the region's normalised frame.

        ``surface`` (n, 3) contact points (``d = 0``); ``normals`` (n, 3) their unit outward
        normals or ``None``; ``free`` (m, 3) points known to be outside (free space along
        approaches, missed lines). ``contact_noise`` is the contacts' variance (normalised
        units squared), added to the basis's own :attr:`surface_noise`. ``variant`` defaults to
        the model's :attr:`variant`. ``cache`` (a :class:`FitCache`) keeps the per-touch rows of
        an episode's earlier fits, so that a refit after a touch computes only the new touch's
        rows (the result does not depend on what the cache holds).
        """
        variant = self.variant if variant is None else variant
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
        cache = FitCache() if cache is None else cache
        s = np.asarray(surface, dtype=np.float64).reshape(-1, 3)
        n = None if normals is None else np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        m0, ph, gm0, gph = cache.surface_features(self, s, n)
        sv = self.surface_noise + float(contact_noise)
        rows = [ph / np.sqrt(sv)]
        rhs = [-m0 / np.sqrt(sv)]
        if n is not None and len(s):
            sg = np.sqrt(self.normal_noise)
            rows.append(gph.reshape(-1, self.rank) / sg)
            rhs.append((n - gm0).reshape(-1) / sg)
        a_mat = np.concatenate(rows)
        b_vec = np.concatenate(rhs)
        prec = np.diag(1.0 / self.variances)
        centre = np.zeros(self.rank)
        k = None
        free_rows = None
        if free is not None and len(free):
            free_rows = cache.free_features(self, np.asarray(free, dtype=np.float64).reshape(-1, 3))
        if variant in ("template", "refined"):
            lib = self._library  # float32: the search only ranks the shapes
            err = cache.library_errors(self, s, n, sv)
            # free space only reorders the shapes that fit the contacts best
            short = np.arange(len(err))
            if len(err) > _SHORTLIST:
                short = np.sort(np.argpartition(err, _SHORTLIST)[:_SHORTLIST])
            err = err[short] + free_penalty(
                self, lib[short].astype(np.float64), free_rows, free_distance
            )
            order = short[np.argsort(err, kind="stable")]
            k = int(order[0])
            if variant == "template":
                return LearnedShapeMean(self, lib[k].astype(np.float64), variant, template=k)
            # refined: the basis fit around the mean of the best templates, within refine_scale
            # of the training spread
            centre = lib[order[: self.templates]].astype(np.float64).mean(axis=0)
            prec = prec / self.refine_scale
            b_vec = b_vec - a_mat @ centre
        a = centre + _ridge(a_mat, b_vec, prec)
        if free_rows is not None:
            fm0, fph = free_rows
            for _ in range(2):  # free space the fit puts inside: pull it to +free_distance
                bad = fm0 + fph @ a < free_distance
                if not np.any(bad):
                    break
                a = centre + _ridge(
                    np.concatenate([a_mat, fph[bad] / np.sqrt(sv)]),
                    np.concatenate(
                        [b_vec, (free_distance - fm0[bad] - fph[bad] @ centre) / np.sqrt(sv)]
                    ),
                    prec,
                )
        return LearnedShapeMean(self, a, variant, template=k)

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str], *, metrics: dict[str, Any] | None = None) -> Path:
        """Write the model atomically (see the module docstring for the format)."""
        header = {
            "kind": MODEL_KIND,
            "schema_version": MODEL_VERSION,
            "lattice": self.lattice,
            "rank": self.rank,
            "margin": self.margin,
            "surface_noise": self.surface_noise,
            "normal_noise": self.normal_noise,
            "variant": self.variant,
            "refine_scale": self.refine_scale,
            "templates": self.templates,
            "explained": self.explained,
            "training": self.training,
            "metrics": dict(self.metrics if metrics is None else metrics),
        }
        arrays = {
            "mean": self.mean.astype(np.float32),
            "components": self.components.astype(np.float16),
            "variances": self.variances.astype(np.float64),
            "coefficients": self.coefficients.astype(np.float16),
        }
        return atomic_save_npz(path, header, arrays)

    def __reduce__(self) -> Any:
        # a basis read from a file pickles as its path (an env sent to a worker process)
        source = getattr(self, "_source", None)
        if source is None:
            return super().__reduce__()
        from .prior import _unpickle_basis

        return (_unpickle_basis, source)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ShapeBasis:
        """Read a model file; a missing, corrupt or foreign file raises naming the file."""
        header, arrays = load_versioned_npz(
            path, MODEL_KIND, MODEL_VERSION, _ARRAYS, label="shape prior model"
        )
        try:
            basis = cls(
                arrays["mean"].astype(np.float32),
                arrays["components"].astype(np.float32),
                arrays["variances"].astype(np.float64),
                arrays["coefficients"].astype(np.float32),
                margin=float(header["margin"]),
                surface_noise=float(header["surface_noise"]),
                normal_noise=float(header.get("normal_noise", 0.05)),
                variant=str(header["variant"]),
                refine_scale=float(header["refine_scale"]),
                templates=int(header["templates"]),
                explained=float(header.get("explained", float("nan"))),
                training=dict(header.get("training") or {}),
                metrics=dict(header.get("metrics") or {}),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{str(path)!r} is not a valid shape prior model: {exc}") from None
        from ..io import sha256_file

        object.__setattr__(basis, "_source", (str(Path(path).resolve()), sha256_file(path)))
        return basis


class FitCache:
    """The per-touch rows of an episode's :meth:`ShapeBasis.fit` calls, kept between refits.

    The GPIS refits its learned prior after every touch on every contact, normal and free-space
    point so far, and those only grow: the points of one call start with the points of the
    last (a look-ahead's copy adds its own touch to the same points). The cache keeps, for the
    points of the last call, each point's basis features (``m_0``, ``phi`` and their gradients)
    and the running sums, point by point, of each library shape's squared fit error (the
    ``"template"`` and ``"refined"`` retrieval); a call reuses them up to the first point where
    its points differ and computes the rest. Each point's rows are computed alone and summed in
    point order whether or not they were cached, so a fit gives the same result with a full,
    partial or empty cache.

    Copies share the cache (its entries are never modified, only replaced, so threads may share
    it too); a pickled one arrives empty.
    """

    def __init__(self) -> None:
        self._surface: tuple | None = None  # (basis, gradient, points, (m0, ph, gm0, gph))
        self._free: tuple | None = None  # (basis, points, (fm0, fph))
        self._errors: tuple | None = None  # (basis, setting, key rows, running sums per point)

    def __deepcopy__(self, memo: dict) -> FitCache:
        return self

    def __reduce__(self) -> Any:
        return (FitCache, ())

    def surface_features(
        self, basis: ShapeBasis, points: np.ndarray, normals: np.ndarray | None
    ) -> tuple[np.ndarray | None, ...]:
        """``basis.features(points, gradient=normals is not None)``."""
        gradient = normals is not None
        entry = self._surface
        m = 0
        if entry is not None and entry[0] is basis and entry[1] == gradient:
            m = _common_prefix(entry[2], points)
        if entry is not None and m == len(points) == len(entry[2]):
            return entry[3]
        new = basis.features(points[m:], gradient=gradient)
        feats = (
            new
            if m == 0
            else tuple(
                None if old is None else np.concatenate([old[:m], add])
                for old, add in zip(entry[3], new)
            )
        )
        self._surface = (basis, gradient, points.copy(), feats)
        return feats

    def free_features(self, basis: ShapeBasis, points: np.ndarray) -> tuple[np.ndarray, ...]:
        """``m_0`` (m,) and ``phi`` (m, r) at free-space points."""
        entry = self._free
        m = _common_prefix(entry[1], points) if entry is not None and entry[0] is basis else 0
        if entry is not None and m == len(points) == len(entry[1]):
            return entry[2]
        fm0, fph, _, _ = basis.features(points[m:], gradient=False)
        if m:
            fm0 = np.concatenate([entry[2][0][:m], fm0])
            fph = np.concatenate([entry[2][1][:m], fph])
        self._free = (basis, points.copy(), (fm0, fph))
        return fm0, fph

    def library_errors(
        self, basis: ShapeBasis, points: np.ndarray, normals: np.ndarray | None, sv: float
    ) -> np.ndarray:
        """Per library shape (N,): the summed squared error of its fit to the contacts (their
        ``d = 0`` rows over ``sqrt(sv)``, and their normals' rows), in float32 as the search
        ranks, summed in float64 point by point."""
        key = points if normals is None else np.hstack([points, normals])
        setting = (float(sv), normals is None)
        entry = self._errors
        m = 0
        if entry is not None and entry[0] is basis and entry[1] == setting:
            m = _common_prefix(entry[2], key)
        sums = list(entry[3][:m]) if m else []
        if len(sums) < len(points):
            m0, ph, gm0, gph = self.surface_features(basis, points, normals)
            lib_t = basis._library.T
            total = sums[-1] if sums else np.zeros(lib_t.shape[1])
            for i in range(len(sums), len(points)):
                rows = [ph[i : i + 1] / np.sqrt(sv)]
                rhs = [np.array([-m0[i]]) / np.sqrt(sv)]
                if normals is not None:
                    sg = np.sqrt(basis.normal_noise)
                    rows.append(gph[i] / sg)
                    rhs.append((normals[i] - gm0[i]) / sg)
                a = np.concatenate(rows).astype(np.float32)
                b = np.concatenate(rhs).astype(np.float32)
                total = total + ((a @ lib_t - b[:, None]) ** 2).sum(axis=0, dtype=np.float64)
                sums.append(total)
        if entry is None or len(sums) != len(entry[3]) or m != len(sums):
            self._errors = (basis, setting, key.copy(), tuple(sums))
        return sums[-1] if sums else np.zeros(len(basis._library))


def _common_prefix(cached: np.ndarray, rows: np.ndarray) -> int:
    """How many leading rows of ``rows`` equal those of ``cached``."""
    m = min(len(cached), len(rows))
    if m == 0 or cached.shape[1:] != rows.shape[1:]:
        return 0
    differ = np.flatnonzero(np.any(cached[:m] != rows[:m], axis=1))
    return int(differ[0]) if len(differ) else m


def _ridge(a: np.ndarray, b: np.ndarray, prec: np.ndarray) -> np.ndarray:
    """``argmin ||a x - b||^2 + x^T prec x`` by a Cholesky solve of the normal equations."""
    import scipy.linalg

    lhs = a.T @ a + prec
    return scipy.linalg.cho_solve(scipy.linalg.cho_factor(lhs, lower=True), a.T @ b)


def free_penalty(
    basis: ShapeBasis,
    lib: np.ndarray,
    free_rows: tuple[np.ndarray, np.ndarray] | None,
    distance: float,
) -> np.ndarray:
    """Per library shape (N,): squared violations of ``d >= distance`` at the free points whose
    features are ``free_rows`` (``m_0`` (m,), ``phi`` (m, r)), over the surface noise."""
    if free_rows is None:
        return np.zeros(len(lib))
    fm0, fph = free_rows
    d = fm0[:, None] + fph @ lib.T
    return (np.minimum(d - distance, 0.0) ** 2).sum(axis=0) / basis.surface_noise


class LearnedShapeMean(PriorMean):
    """``m(u) = m_0(u) + phi(u)^T a``: a :class:`ShapeBasis` field with fixed coefficients.

    Its values are signed distances (``signed_distance = True``): the GPIS takes exterior and
    interior observations as signs under it (residual zero where the mean has the observed sign,
    else up to ``sign_margin`` across; :meth:`~tactile_envs.gpis.GPISPosterior._residuals`).
    """

    signed_distance = True
    sign_margin = 0.02

    def __init__(
        self,
        basis: ShapeBasis,
        coefficients: np.ndarray,
        variant: str = "basis",
        template: int | None = None,
    ) -> None:
        self.basis = basis
        self.coefficients = np.asarray(coefficients, dtype=np.float64).copy()
        self.coefficients.setflags(write=False)
        self.variant = variant
        self.template = template
        self._field = basis.field(self.coefficients)

    def __repr__(self) -> str:
        return (
            f"LearnedShapeMean(variant={self.variant!r}, rank={self.basis.rank}, "
            f"|a|={float(np.linalg.norm(self.coefficients)):.3g})"
        )

    def __call__(self, points: np.ndarray) -> np.ndarray:
        idx, w, _ = self.basis._corners(points, gradient=False)
        return np.einsum("pc,pc->p", w, self._field[idx])

    def gradient(self, points: np.ndarray) -> np.ndarray:
        idx, _, dw = self.basis._corners(points)
        return np.einsum("pcd,pc->pd", dw, self._field[idx])


def fit_shape_basis(
    sdf_rows: np.ndarray,
    *,
    lattice: int,
    margin: float,
    rank: int,
    seed: int = 0,
    training: dict[str, Any] | None = None,
    surface_band: float = 0.05,
    variant: str = "refined",
    refine_scale: float = 0.2,
    templates: int = 5,
) -> ShapeBasis:
    """Probabilistic PCA of training lattices (N, B^3): mean, ``rank`` components, variances.

    Uses scikit-learn's randomized PCA. The basis's surface noise is the mean squared
    reconstruction error of the training lattices at nodes within ``surface_band`` of their
    surface.
    """
    from sklearn.decomposition import PCA

    rows = np.asarray(sdf_rows, dtype=np.float32)
    if rows.ndim != 2 or rows.shape[1] != lattice**3:
        raise ValueError(f"sdf_rows must be (N, {lattice}^3), got {rows.shape}")
    if not 1 <= rank < min(rows.shape):
        raise ValueError(f"rank must be in [1, {min(rows.shape) - 1}], got {rank}")
    pca = PCA(n_components=rank, svd_solver="randomized", random_state=seed)
    coeffs = pca.fit_transform(rows).astype(np.float32)
    recon = pca.inverse_transform(coeffs)
    band = np.abs(rows) < surface_band
    surface_noise = float(np.mean((recon[band] - rows[band]) ** 2))
    shape = (lattice,) * 3
    return ShapeBasis(
        pca.mean_.astype(np.float32).reshape(shape),
        pca.components_.astype(np.float32).reshape((rank, *shape)),
        pca.explained_variance_.astype(np.float64),
        coeffs,
        margin=float(margin),
        surface_noise=surface_noise,
        explained=float(np.sum(pca.explained_variance_ratio_)),
        training=dict(training or {}),
        variant=variant,
        refine_scale=float(refine_scale),
        templates=int(templates),
    )
