"""The BLAS thread limit of envs and look-ahead policies (threadpoolctl).

A step makes many small factorisations (K x K); a threaded BLAS on a loaded machine (vector envs,
parallel evaluation) was measured 100x slower on them, so envs (``blas_threads=1``) and the
look-ahead oracle run them under a one-thread limit.
"""

from __future__ import annotations

import contextlib
from typing import Any

__all__ = ["blas_limit"]

_BLAS_CONTROLLER: Any = None


def blas_limit(threads: int | None) -> Any:
    """Context limiting BLAS threads (a cached threadpoolctl controller: ~30 us per use)."""
    global _BLAS_CONTROLLER
    if threads is None:
        return contextlib.nullcontext()
    if _BLAS_CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _BLAS_CONTROLLER = ThreadpoolController()
    return _BLAS_CONTROLLER.limit(limits=threads, user_api="blas")
