"""CPU code paths of NumPy and OpenBLAS, for .ci/run's reruns of the determinism tests.

``off GROUP...``  NumPy's CPU features of the groups (``avx512``, ``avx2``) that this CPU runs and
                  that ``NPY_DISABLE_CPU_FEATURES`` can turn off (the baseline cannot be),
                  space-separated; nothing if there are none. Both NumPy 1.x's names (AVX512F,
                  AVX512_SKX, ...) and NumPy 2.4's (X86_V4, AVX512_ICL, ...) are covered: on
                  NumPy 2.4, AVX512F alone leaves the AVX-512 loops (X86_V4) on.
``has FEATURE``   ``1`` if this CPU has the feature (NumPy's name, e.g. AVX), nothing otherwise.
``report``        the NumPy dispatch targets in use and the OpenBLAS kernel.
"""

from __future__ import annotations

import sys

try:
    from numpy._core import _multiarray_umath as _umath
except ImportError:  # NumPy 1.x
    from numpy.core import _multiarray_umath as _umath

GROUPS = {
    "avx512": lambda name: name.startswith("AVX512") or name == "X86_V4",
    "avx2": lambda name: name in ("AVX2", "FMA3", "X86_V3"),
}


def features_off(groups: list[str]) -> list[str]:
    feats = _umath.__cpu_features__
    names = (set(feats) | set(_umath.__cpu_dispatch__)) - set(_umath.__cpu_baseline__)
    return sorted(n for n in names if feats.get(n) and any(GROUPS[g](n) for g in groups))


def report() -> str:
    import threadpoolctl

    feats = _umath.__cpu_features__
    on = [t for t in _umath.__cpu_dispatch__ if feats.get(t)]
    blas = [
        f"{i.get('internal_api')} {i.get('architecture')}"
        for i in threadpoolctl.threadpool_info()
        if i.get("user_api") == "blas"
    ]
    return (
        f"ci: NumPy dispatch targets in use: {' '.join(on) or 'none'} "
        f"(baseline {' '.join(_umath.__cpu_baseline__)}); BLAS: {', '.join(blas) or 'none'}"
    )


def main(argv: list[str]) -> int:
    if argv[:1] == ["off"]:
        print(" ".join(features_off(argv[1:])))
    elif argv[:1] == ["has"] and len(argv) == 2:
        print("1" if _umath.__cpu_features__.get(argv[1]) else "")
    elif argv == ["report"]:
        print(report())
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
