"""Held-out check of a shape basis: the prior mean from a few surface points against the truth.

For each held-out lattice (true normalised signed distance ``d``), ``n`` points of its zero level
set (marching cubes, scikit-image) with their normals stand for ``n`` touches; each prior is
conditioned on them and scored by the RMS of ``m - d`` over the lattice nodes within ``band`` of
the true surface (where the zero level set of the estimate is decided). The sphere prior
(:func:`~tactile_envs.gpis.fit_sphere`, radius scale 0.8, the GPIS default) is scored the same
way, so the ratio says what the learned prior adds before any GP correction.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..gpis.prior import fit_sphere
from .data import lattice_points
from .model import VARIANTS, ShapeBasis

__all__ = ["surface_samples", "touch_fit_errors"]


def surface_samples(
    sdf: np.ndarray, n: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points of the zero level set of a (B, B, B) lattice over ``[-1, 1]^3`` and their
    unit outward normals (from the lattice's gradient)."""
    from skimage.measure import marching_cubes

    b = sdf.shape[0]
    h = 2.0 / (b - 1)
    verts, _, normals, _ = marching_cubes(
        np.asarray(sdf, dtype=np.float64), 0.0, spacing=(h, h, h), gradient_direction="ascent"
    )
    pick = rng.choice(len(verts), size=min(n, len(verts)), replace=False)
    nrm = normals[pick]
    return verts[pick] - 1.0, nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)


def touch_fit_errors(
    basis: ShapeBasis,
    lattices: np.ndarray,
    *,
    touches: tuple[int, ...] = (6, 20),
    band: float = 0.1,
    seed: int = 0,
    normals: bool = False,
) -> dict[str, Any]:
    """Median band RMS of each prior (the sphere and every variant) per touch count."""
    rng = np.random.default_rng(seed)
    pts = lattice_points(basis.lattice)
    b = basis.lattice
    errors: dict[str, list[float]] = {}
    for row in np.asarray(lattices, dtype=np.float64):
        d = row.reshape(b, b, b)
        near = np.abs(row) < band
        if not np.any(near):
            continue
        for n in touches:
            s, nr = surface_samples(d, n, rng)
            sphere = fit_sphere(s, radius_scale=0.8)
            errors.setdefault(f"sphere@{n}", []).append(
                float(np.sqrt(np.mean((sphere(pts[near]) - row[near]) ** 2)))
            )
            for v in VARIANTS:
                m = basis.fit(s, nr if normals else None, variant=v)
                errors.setdefault(f"{v}@{n}", []).append(
                    float(np.sqrt(np.mean((m(pts[near]) - row[near]) ** 2)))
                )
    return {f"band_rms_median_{k}": float(np.median(v)) for k, v in sorted(errors.items())}
