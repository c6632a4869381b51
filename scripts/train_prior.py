"""Train the learned GPIS shape prior on the object suite (``prior_mean="learned"``).

    python scripts/train_prior.py --work runs/shape_prior --out assets/priors/shape_prior.npz
    python scripts/train_prior.py --work runs/shape_prior --out assets/priors/shape_prior.npz \
        --resume

Three stages, each checkpointed under ``--work`` so that a killed run loses at most one chunk:

1. **data**: every ``--train-objects`` suite:train object (ids spread evenly over the split, so
   the five families are balanced) and ``--val-objects`` suite:val object is placed at ``--yaws``
   yaws, boxed as an episode boxes it (``--margin``), and its signed distance is sampled on a
   ``--lattice``^3 lattice of the region's normalised frame
   (:func:`tactile_envs.shape_prior.data.region_frame_sdf`). Chunks of ``--chunk`` objects are
   written atomically; ``--resume`` skips the chunks already there (their settings must match).
   ``--workers`` processes build them side by side.
2. **fit**: the shape basis (:func:`tactile_envs.shape_prior.model.fit_shape_basis`): mean shape
   and the ``--rank`` leading principal components of the training lattices, with their
   variances, and every training shape's coefficients.
   The data settings are fixed per ``--work`` folder; ``--rank``, ``--variant``,
   ``--refine-scale`` and ``--templates`` may change on ``--resume`` (the fit reruns).
3. **validate**: on the suite:val lattices, the reconstruction error of the basis, and the
   estimate of each learned prior variant from the six initial touches against the sphere
   prior's (:func:`tactile_envs.shape_prior.validation.touch_fit_errors`).

The model is written atomically to ``--out`` with its manifest (``.json`` beside it: data,
settings, SHA-256 of the model file, validation metrics, times).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from tactile_scripts.cli import script_parser

SPLIT_STARTS = {"train": 0, "val": 8000}
SPLIT_SIZES = {"train": 8000, "val": 1000}


_INT_FLAGS = (
    ("--train-objects", 2000, "suite:train objects used"),
    ("--val-objects", 100, "suite:val objects used"),
    ("--yaws", 4, "placements (yaws) per object"),
    ("--lattice", 32, "lattice nodes per axis"),
    ("--rank", 48, "principal components kept"),
    ("--templates", 5, "refined: best templates averaged"),
    ("--chunk", 25, "objects per data checkpoint"),
    ("--workers", 1, "processes building the data"),
    ("--seed", 0, "seed of the yaws and the fit"),
    (
        "--fit-threads",
        2,
        "BLAS threads of the fit (its randomized SVD rounds differently per thread count; the "
        "shipped model was fitted with 2)",
    ),
)


def _parser():
    p = script_parser(__doc__, "train_prior.py", whole_doc=True)
    p.add_argument("--work", type=Path, required=True, help="folder of the checkpointed stages")
    p.add_argument("--out", type=Path, required=True, help="model file to write (.npz)")
    p.add_argument("--resume", action="store_true", help="continue the run in --work")
    for flag, default, text in _INT_FLAGS:
        p.add_argument(flag, type=int, default=default, help=text)
    p.add_argument("--margin", type=float, default=0.2, help="region margin (the env's default)")
    p.add_argument(
        "--variant",
        choices=("basis", "template", "refined"),
        default="refined",
        help="the model's default conditioning on touches (see tactile_envs.shape_prior.model)",
    )
    p.add_argument(
        "--refine-scale", type=float, default=0.2, help="refined: prior spread around templates"
    )
    return p


def spread_ids(split: str, count: int) -> list[int]:
    """``count`` ids spread evenly over a split (consecutive ids cycle through the families)."""
    size = SPLIT_SIZES[split]
    if not 1 <= count <= size:
        raise ValueError(f"--{split}-objects must be in [1, {size}], got {count}")
    blocks = (count + 4) // 5  # blocks of 5 consecutive ids: one of each family
    ids: list[int] = []
    for b in range(blocks):
        base = SPLIT_STARTS[split] + (b * size // blocks) // 5 * 5
        ids.extend(range(base, base + 5))
    return ids[:count]


def _chunk_settings(a) -> dict[str, Any]:
    return {"yaws": a.yaws, "lattice": a.lattice, "margin": a.margin, "seed": a.seed}


def _build_chunk(job: tuple[str, list[int], dict[str, Any], str]) -> str:
    split, ids, settings, path = job
    import numpy as np

    from tactile_envs.io import atomic_save_npz
    from tactile_envs.objects.suite import suite_object
    from tactile_envs.shape_prior.data import sample_objects
    from tactile_envs.threads import blas_limit

    with blas_limit(1):
        objs = [suite_object(i) for i in ids]
        sdf = sample_objects(
            objs,
            ids,
            n_yaws=settings["yaws"],
            margin=settings["margin"],
            resolution=settings["lattice"],
            seed=settings["seed"],
        )
    header = {
        "kind": "shape-prior-chunk",
        "schema_version": 1,
        "split": split,
        "ids": ids,
        **settings,
    }
    atomic_save_npz(path, header, {"sdf": sdf.astype(np.float16)})
    return path


def _load_chunk(path: Path, settings: dict[str, Any]):
    from tactile_envs.io import load_versioned_npz

    header, arrays = load_versioned_npz(path, "shape-prior-chunk", 1, ("sdf",))
    for k, v in settings.items():
        if header.get(k) != v:
            raise ValueError(
                f"{str(path)!r} was built with {k}={header.get(k)!r}, this run has {v!r}: "
                "use another --work folder or the same settings"
            )
    return header, arrays["sdf"]


def build_data(a, split: str, count: int) -> tuple[list[int], Any]:
    """Stage 1 for one split: the chunks (built or resumed) stacked, (objects * yaws, B^3)."""
    import numpy as np

    ids = spread_ids(split, count)
    folder = a.work / "data"
    folder.mkdir(parents=True, exist_ok=True)
    settings = _chunk_settings(a)
    jobs = []
    for lo in range(0, len(ids), a.chunk):
        part = ids[lo : lo + a.chunk]
        path = folder / f"{split}_{part[0]:05d}_{len(part)}.npz"
        if not path.exists():
            jobs.append((split, part, settings, str(path)))
    done = (len(ids) + a.chunk - 1) // a.chunk - len(jobs)
    print(f"[data] {split}: {len(ids)} objects, {done} chunks there, {len(jobs)} to build")
    t0 = time.perf_counter()
    if jobs:
        if a.workers > 1:
            import multiprocessing as mp

            with mp.get_context("spawn").Pool(a.workers) as pool:
                for k, path in enumerate(pool.imap_unordered(_build_chunk, jobs), 1):
                    print(
                        f"[data] {split}: {k}/{len(jobs)} {Path(path).name} "
                        f"({time.perf_counter() - t0:.0f} s)",
                        flush=True,
                    )
        else:
            for k, job in enumerate(jobs, 1):
                _build_chunk(job)
                print(
                    f"[data] {split}: {k}/{len(jobs)} ({time.perf_counter() - t0:.0f} s)",
                    flush=True,
                )
    rows = []
    for lo in range(0, len(ids), a.chunk):
        part = ids[lo : lo + a.chunk]
        header, sdf = _load_chunk(folder / f"{split}_{part[0]:05d}_{len(part)}.npz", settings)
        if header["ids"] != part:
            raise ValueError(f"chunk of {part[0]} holds other ids: rebuild it")
        rows.append(sdf)
    return ids, np.concatenate(rows).astype(np.float32)


def _fit(a, train, train_ids):
    """Stage 2 (:func:`tactile_envs.shape_prior.model.fit_shape_basis`)."""
    from tactile_envs.shape_prior.model import fit_shape_basis

    return fit_shape_basis(
        train,
        lattice=a.lattice,
        margin=a.margin,
        rank=a.rank,
        seed=a.seed,
        training={
            "split": "suite:train",
            "ids": [train_ids[0], train_ids[-1]],
            "objects": len(train_ids),
            "yaws": a.yaws,
        },
        variant=a.variant,
        refine_scale=a.refine_scale,
        templates=a.templates,
    )


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import json

    import numpy as np

    from tactile_envs.io import atomic_write_json, read_json, sha256_file
    from tactile_envs.shape_prior.validation import touch_fit_errors

    if a.out.suffix != ".npz":
        raise SystemExit(f"--out must end in .npz, got {str(a.out)!r}")
    a.work.mkdir(parents=True, exist_ok=True)
    config_path = a.work / "config.json"
    config = {
        **_chunk_settings(a),
        "train_objects": a.train_objects,
        "val_objects": a.val_objects,
        "chunk": a.chunk,
    }  # what the data depends on (the fit stage reruns on every call, in seconds)
    if config_path.exists():
        old = read_json(config_path, what="run config")
        if not a.resume:
            raise SystemExit(f"{str(a.work)!r} holds a run: pass --resume or another --work")
        if old != config:
            diff = {
                k: (old.get(k), config.get(k))
                for k in {*old, *config}
                if old.get(k) != config.get(k)
            }
            raise SystemExit(
                f"--resume with other data settings than the run in --work: {diff} "
                "(use another --work)"
            )
    atomic_write_json(config_path, config)
    t_start = time.perf_counter()
    train_ids, train = build_data(a, "train", a.train_objects)
    val_ids, val = build_data(a, "val", a.val_objects)
    t_data = time.perf_counter() - t_start
    print(f"[fit] {train.shape[0]} training lattices of {a.lattice}^3, rank {a.rank}")
    t0 = time.perf_counter()
    from threadpoolctl import threadpool_limits

    with threadpool_limits(a.fit_threads):
        basis = _fit(a, train, train_ids)
    t_fit = time.perf_counter() - t0
    print(f"[fit] {t_fit:.1f} s; explained variance {basis.explained:.4f}")
    t0 = time.perf_counter()
    metrics = touch_fit_errors(basis, val, seed=a.seed)
    metrics["reconstruction_rmse_val"] = float(
        np.sqrt(np.mean((basis.reconstruct(basis.project(val)) - val) ** 2))
    )
    t_val = time.perf_counter() - t0
    print("[validate] " + json.dumps(metrics, sort_keys=True))
    a.out.parent.mkdir(parents=True, exist_ok=True)
    basis.save(a.out, metrics=metrics)
    manifest = {
        "model": a.out.name,
        "model_sha256": sha256_file(a.out),
        "data": {
            "train": {
                "split": "suite:train",
                "objects": len(train_ids),
                "first_id": train_ids[0],
                "last_id": train_ids[-1],
            },
            "val": {"split": "suite:val", "objects": len(val_ids)},
        },
        "config": {
            **config,
            "rank": a.rank,
            "variant": a.variant,
            "refine_scale": a.refine_scale,
            "templates": a.templates,
        },
        "metrics": metrics,
        "seconds": {
            "data": round(t_data, 1),
            "fit": round(t_fit, 1),
            "validate": round(t_val, 1),
            "total": round(time.perf_counter() - t_start, 1),
        },
    }
    atomic_write_json(a.out.with_suffix(".json"), manifest)
    print(
        f"[done] {a.out} ({a.out.stat().st_size / 1e6:.1f} MB), manifest "
        f"{a.out.with_suffix('.json')}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
