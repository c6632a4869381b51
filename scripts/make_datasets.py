"""Build the offline datasets (Minari format) of the project's experts into the local Minari root.

    python scripts/make_datasets.py                       # all three, default sizes
    python scripts/make_datasets.py --datasets multi_fidelity --episodes 200 --seed 0
    nohup python scripts/make_datasets.py --resume > datasets.log 2>&1 &   # long builds

Datasets (``policies.datasets``; ``docs/datasets.md``): ``tactile-envs/exploration/
multi_fidelity-v0`` (the thesis's sampler on the object suite's train split),
``tactile-envs/exploration/oracle-v0`` (the ground-truth look-ahead, same seeds; slower: fewer
episodes by default) and ``tactile-envs/grasp/demonstrator-v0`` (the scripted demonstrator's best
grasp per ``TaskGrasp`` trial on train-family mugs). ``--datasets`` takes ids or their short
names. Each id is built whole or not at all: an existing id is an error unless ``--resume``
(skip it) or ``--overwrite`` (replace it once the new one is collected). The root is ``--root``,
else ``MINARI_DATASETS_PATH``, else Minari's default; read back offline with
``minari.load_dataset(id)``.
"""

from __future__ import annotations

import os
import sys
import time

from tactile_scripts.cli import script_parser

os.environ.setdefault("MUJOCO_GL", "egl")

SHORT_NAMES = {
    "multi_fidelity": "tactile-envs/exploration/multi_fidelity-v0",
    "oracle": "tactile-envs/exploration/oracle-v0",
    "demonstrator": "tactile-envs/grasp/demonstrator-v0",
}


def _parser():
    p = script_parser(__doc__, "make_datasets.py", whole_doc=True)
    p.add_argument(
        "--datasets",
        nargs="+",
        default=list(SHORT_NAMES),
        metavar="ID",
        help=f"datasets to build: ids or short names {list(SHORT_NAMES)}",
    )
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="episodes (grasp trials) per dataset; unset: each dataset's default "
        "(multi_fidelity 100, oracle 40, demonstrator 50)",
    )
    p.add_argument("--seed", type=int, default=0, help="episode i is reset with seed SEED + i")
    p.add_argument(
        "--root", default=None, help="Minari root folder (sets MINARI_DATASETS_PATH for the build)"
    )
    group = p.add_mutually_exclusive_group()
    group.add_argument("--resume", action="store_true", help="skip the ids that already exist")
    group.add_argument("--overwrite", action="store_true", help="replace the ids that exist")
    p.add_argument("--list", action="store_true", help="list the datasets built under the root")
    p.add_argument("--quiet", action="store_true", help="no line per episode")
    return p


def main(argv: list[str] | None = None) -> int:
    p = _parser()
    a = p.parse_args(argv)
    if a.root is not None:
        os.environ["MINARI_DATASETS_PATH"] = os.path.abspath(a.root)
    from policies import datasets as D

    if a.list:
        import minari

        for dataset_id, meta in sorted(minari.list_local_datasets().items()):
            print(
                f"{dataset_id}: {meta.get('total_episodes')} episodes, "
                f"{meta.get('total_steps')} steps, {meta.get('dataset_size')} MB"
            )
        return 0
    ids = [SHORT_NAMES.get(d, d) for d in a.datasets]
    unknown = [d for d in ids if d not in D.DATASET_IDS]
    if unknown:
        p.error(f"unknown datasets {unknown}; known: {list(SHORT_NAMES)} or {list(D.DATASET_IDS)}")
    if a.episodes is not None and a.episodes < 1:
        p.error("--episodes must be >= 1")
    if a.seed < 0:
        p.error("--seed must be >= 0")
    mode = "skip" if a.resume else "overwrite" if a.overwrite else "error"
    print(f"Minari root: {D.datasets_root()}", flush=True)
    there = [d for d in ids if D.dataset_exists(d)]
    if mode == "error" and there:
        print(
            f"already built: {there}; --resume skips them, --overwrite replaces them",
            file=sys.stderr,
        )
        return 2
    for dataset_id in ids:
        if mode == "skip" and dataset_id in there:
            print(f"{dataset_id}: exists, skipped", flush=True)
            continue

        def report(i: int, n: int, row: dict, dataset_id: str = dataset_id) -> None:
            if a.quiet:
                return
            if "final_chamfer_norm" in row:
                what = f"chamfer_norm {row['final_chamfer_norm']:.4f}"
            else:
                what = f"{row['task']} on {row['mug']}, {row['attempts']} attempts"
            print(
                f"{dataset_id} {i}/{n}: return {row['return']:.3f}, {what}, {row['seconds']:.1f} s",
                flush=True,
            )

        t0 = time.perf_counter()
        ds = D.build_dataset(
            dataset_id, episodes=a.episodes, seed=a.seed, if_exists=mode, progress=report
        )
        meta = ds.storage.metadata
        print(
            f"{dataset_id}: {ds.total_episodes} episodes, {ds.total_steps} steps, "
            f"{meta.get('dataset_size')} MB, {time.perf_counter() - t0:.0f} s",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
