"""Append-only results files and a job runner for long evaluations that survive interruption.

A long sweep (``scripts/evaluate.py``, ``scripts/evaluate_grasp.py``) writes each finished job as
one JSON line to a :class:`ResultsFile` as soon as it finishes (flushed and fsynced), so a kill at
any moment loses at most the jobs in flight; ``--resume`` reads the file back and skips the jobs
already recorded. Summaries and figures are rebuilt from the file, so they always agree with it.

:func:`run_jobs` runs the jobs serially, in a pool of worker processes, or as Ray tasks
(``backend="ray"``: one task per job with one CPU, on a local Ray runtime or a cluster; the
results stream back with ``ray.wait`` and are handled as they arrive, like the pool's):

* an exception in a job is caught and reported as that job's error; the other jobs go on;
* SIGTERM is turned into ``KeyboardInterrupt`` in the parent, so a scheduler's ``timeout`` is
  handled like Ctrl-C (the workers are stopped, what finished is on disk);
* while a :class:`ResultsFile` is open its folder is locked, so two runs never write one file;
* workers never outlive the parent, whatever kills it (SIGKILL included): on Linux each worker
  asks the kernel for SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``), and on every
  platform a watchdog thread in the worker exits when its parent process is gone.

File format: the first line is a header ``{"kind": ..., "schema_version": 1, "config": {...}}``;
every other line is one record with the key fields, ``"status": "ok"`` or ``"error"`` (then
``"error"`` holds the message) and the job's payload. Non-finite floats are written as ``null``
so that every line is strict JSON. A record for a key replaces earlier records for that key (a
job that failed and then succeeded on ``--resume``).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import json
import math
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

__all__ = [
    "BACKENDS",
    "MISSING_RAY",
    "RESULTS_SCHEMA_VERSION",
    "JobOutcome",
    "ResultsFile",
    "handle_sigterm",
    "import_ray",
    "run_jobs",
]

#: Where :func:`run_jobs` runs the jobs: this machine's processes, or Ray tasks.
BACKENDS: tuple[str, ...] = ("local", "ray")
MISSING_RAY = "--backend ray needs the 'ray' extra: pip install 'tactile-envs[ray]'"

RESULTS_SCHEMA_VERSION = 1


def _strict(value: Any) -> Any:
    """``value`` with NumPy types converted and non-finite floats replaced by ``None``."""
    if isinstance(value, dict):
        return {str(k): _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return _strict(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class ResultsFile:
    """An append-only JSON-lines file of job records, keyed by ``key_fields``.

    Parameters
    ----------
    path:
        The file (its folder is created).
    kind:
        What the file holds (e.g. ``"tactile_envs.evaluate"``); checked on resume.
    key_fields:
        Record fields that identify a job (e.g. ``("object", "policy", "seed", "noise")``).
    config:
        The settings every record depends on (JSON-serialisable); on resume they must equal the
        file's, so that results of different settings are never mixed.
    resume:
        ``True``: keep the records already in the file (a torn last line, from a kill in the
        middle of a write, is dropped). ``False``: start a new, empty file (replacing any old one).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        kind: str,
        key_fields: Sequence[str],
        config: dict[str, Any],
        resume: bool = False,
    ) -> None:
        self.path = Path(path)
        self.kind = str(kind)
        self.key_fields = tuple(key_fields)
        if not self.key_fields:
            raise ValueError("key_fields must name at least one field")
        self.config = _strict(config)
        self._records: dict[tuple, dict[str, Any]] = {}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = _lock_folder(self.path.parent)
        try:
            self._open(resume)
        except BaseException:
            _unlock(self._lock)
            raise

    def _open(self, resume: bool) -> None:
        if resume and self.path.is_file() and self.path.stat().st_size > 0:
            self._load()
        else:
            from .io import atomic_write_text

            header = {
                "kind": self.kind,
                "schema_version": RESULTS_SCHEMA_VERSION,
                "config": self.config,
            }
            atomic_write_text(self.path, json.dumps(header, allow_nan=False) + "\n")
        self._fh = open(self.path, "ab")

    # ------------------------------------------------------------------ reading
    def _load(self) -> None:
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        torn = lines.pop()  # b"" when the file ends with a newline
        if torn:
            print(
                f"{self.path}: dropping a torn last line ({len(torn)} bytes, an interrupted write)",
                file=sys.stderr,
            )
            with open(self.path, "r+b") as fh:
                fh.truncate(len(data) - len(torn))
                fh.flush()
                os.fsync(fh.fileno())
        if not lines:
            raise ValueError(f"{str(self.path)!r} is empty: not a results file")
        try:
            header = json.loads(lines[0])
        except json.JSONDecodeError as exc:
            raise ValueError(f"{str(self.path)!r} line 1: not a results header ({exc})") from None
        if not isinstance(header, dict) or header.get("kind") != self.kind:
            got = header.get("kind") if isinstance(header, dict) else header
            raise ValueError(
                f"{str(self.path)!r} holds {got!r} results, not {self.kind!r}; use another folder"
            )
        if header.get("schema_version") != RESULTS_SCHEMA_VERSION:
            raise ValueError(
                f"{str(self.path)!r} has schema_version {header.get('schema_version')!r}; "
                f"this code reads version {RESULTS_SCHEMA_VERSION}"
            )
        if header.get("config") != self.config:
            old, new = header.get("config") or {}, self.config
            diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
            details = ", ".join(f"{k}: {old.get(k)!r} there, {new.get(k)!r} now" for k in diff)
            raise ValueError(
                f"cannot resume {str(self.path)!r}: it was run with other settings ({details}); "
                "rerun with the same settings or use another output folder"
            )
        for i, line in enumerate(lines[1:], start=2):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                key = self.key(rec)
            except (json.JSONDecodeError, KeyError, TypeError) as exc:
                msg = f"{str(self.path)!r} line {i}: not a valid record ({exc})"
                raise ValueError(msg) from None
            self._records[key] = rec

    def key(self, record: dict[str, Any]) -> tuple:
        """The key of ``record``: its ``key_fields`` values, as a tuple."""
        return tuple(_key_value(record[f]) for f in self.key_fields)

    @property
    def records(self) -> list[dict[str, Any]]:
        """The latest record of each key, in the order they were first written."""
        return list(self._records.values())

    def finished_keys(self) -> set[tuple]:
        """Keys whose latest record succeeded (``--resume`` skips these)."""
        return {k for k, r in self._records.items() if r.get("status") == "ok"}

    def failed(self) -> list[dict[str, Any]]:
        """The latest records that are errors."""
        return [r for r in self._records.values() if r.get("status") != "ok"]

    # ------------------------------------------------------------------ writing
    def append(self, record: dict[str, Any]) -> None:
        """Write ``record`` as one line, flushed and fsynced before returning."""
        rec = _strict(record)
        key = self.key(rec)
        line = json.dumps(rec, allow_nan=False, separators=(",", ":")) + "\n"
        self._fh.write(line.encode("utf-8"))
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._records.pop(key, None)
        self._records[key] = rec

    def close(self) -> None:
        """Close the file and release the folder (records stay readable via :attr:`records`)."""
        self._fh.close()
        _unlock(self._lock)
        self._lock = None

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _lock_folder(folder: Path) -> int | None:
    """An exclusive lock on ``folder`` (released when the process ends, however it ends)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return None
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise ValueError(
            f"another process is writing results to {str(folder)!r}; wait for it to finish or "
            "use another output folder"
        ) from None
    return fd


def _unlock(fd: int | None) -> None:
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)


def _key_value(v: Any) -> Any:
    # 0 and 0.0 are the same key; JSON turns tuples into lists.
    if isinstance(v, bool):
        return v
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, list):
        return tuple(_key_value(x) for x in v)
    return v


# ---------------------------------------------------------------------- signals
@contextlib.contextmanager
def handle_sigterm() -> Iterator[None]:
    """Within the block, SIGTERM raises ``KeyboardInterrupt`` like SIGINT (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_term(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    old = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


# ---------------------------------------------------------------------- workers
_PR_SET_PDEATHSIG = 1


def _die_with_parent(
    parent_pid: int,
    initializer: Callable[..., None] | None = None,
    initargs: tuple = (),
) -> None:
    """Worker initializer: never outlive ``parent_pid``; leave SIGINT to the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()
    if initializer is not None:
        initializer(*initargs)


class JobOutcome:
    """What :func:`run_jobs` reports per job: ``value`` or ``error`` (a one-line message)."""

    __slots__ = ("error", "index", "job", "seconds", "traceback", "value")

    def __init__(
        self, index: int, job: Any, value: Any, error: str | None, tb: str | None, seconds: float
    ) -> None:
        self.index, self.job, self.value = index, job, value
        self.error, self.traceback, self.seconds = error, tb, seconds

    @property
    def ok(self) -> bool:
        return self.error is None


def _call(fn: Callable[[Any], Any], job: Any) -> tuple[Any, str | None, str | None, float]:
    t0 = time.perf_counter()
    try:
        value = fn(job)
    except Exception as exc:  # reported as the job's error; the others go on
        msg = f"{type(exc).__name__}: {exc}".splitlines()[0] if str(exc) else type(exc).__name__
        return None, msg, traceback.format_exc(), time.perf_counter() - t0
    return value, None, None, time.perf_counter() - t0


def run_jobs(
    fn: Callable[[Any], Any],
    jobs: Iterable[Any],
    *,
    workers: int = 1,
    on_outcome: Callable[[JobOutcome], None] | None = None,
    progress: Callable[[int], Any] | None = None,
    initializer: Callable[..., None] | None = None,
    initargs: tuple = (),
    start_method: str = "spawn",
    backend: str = "local",
    address: str | None = None,
) -> list[JobOutcome]:
    """Run ``fn(job)`` for every job; call ``on_outcome`` in the parent as each one finishes.

    ``backend="ray"`` runs each job as one Ray task (:func:`_run_ray`; ``address`` names the
    cluster, else a Ray runtime already started in this process is used, else a local one with
    ``workers`` CPUs is started); ``workers`` is then only the local runtime's size.

    ``fn`` must be picklable (a module-level function) when ``workers > 1``. An exception in a job
    becomes that job's :class:`JobOutcome` error; a worker that dies (e.g. killed for memory) is an
    error for the jobs it took down. ``KeyboardInterrupt`` (SIGINT, and SIGTERM within
    :func:`handle_sigterm`) stops the workers and propagates. ``progress(n)`` is called with the
    number of finished jobs (e.g. a tqdm bar's ``update``). ``initializer(*initargs)`` runs once
    per worker before its first job (in this process when running serially). Returns the
    outcomes in job order.
    """
    jobs = list(jobs)
    outcomes: list[JobOutcome | None] = [None] * len(jobs)

    def record(o: JobOutcome) -> None:
        outcomes[o.index] = o
        if on_outcome is not None:
            on_outcome(o)
        if progress is not None:
            progress(1)

    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if not jobs:
        return []
    if backend == "ray":
        _run_ray(fn, jobs, record, workers, address, initializer, tuple(initargs))
        return [o for o in outcomes if o is not None]
    if workers <= 1 or len(jobs) <= 1:
        if initializer is not None:
            initializer(*initargs)
        for i, job in enumerate(jobs):
            value, err, tb, sec = _call(fn, job)
            record(JobOutcome(i, job, value, err, tb, sec))
        return [o for o in outcomes if o is not None]

    ctx = mp.get_context(start_method)
    pool = ProcessPoolExecutor(
        min(workers, len(jobs)),
        mp_context=ctx,
        initializer=_die_with_parent,
        initargs=(os.getpid(), initializer, tuple(initargs)),
    )
    try:
        futures = {pool.submit(_call, fn, job): i for i, job in enumerate(jobs)}
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                i = futures[fut]
                try:
                    value, err, tb, sec = fut.result()
                except BrokenProcessPool as exc:
                    value, err, tb, sec = None, f"worker process died ({exc})", None, 0.0
                record(JobOutcome(i, jobs[i], value, err, tb, sec))
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return [o for o in outcomes if o is not None]


# ---------------------------------------------------------------------- Ray
def import_ray() -> Any:
    """The ``ray`` module; ``ImportError`` with the one-line :data:`MISSING_RAY` if it is absent."""
    try:
        import ray
    except ImportError:
        raise ImportError(MISSING_RAY) from None
    return ray


#: Initializers already run in this (Ray worker) process, by (function, arguments).
_INITIALISED: set[tuple[str, bytes]] = set()


def _ray_call(
    fn: Callable[[Any], Any],
    job: Any,
    initializer: Callable[..., None] | None,
    initargs: tuple,
) -> tuple[Any, str | None, str | None, float]:
    """One job in a Ray worker: the initializer once per worker process, one BLAS thread."""
    from threadpoolctl import threadpool_limits

    if initializer is not None:
        import pickle

        key = (f"{initializer.__module__}.{initializer.__qualname__}", pickle.dumps(initargs))
        if key not in _INITIALISED:
            initializer(*initargs)
            _INITIALISED.add(key)
    with threadpool_limits(1):  # the task has one CPU: BLAS (numpy, scipy) gets one thread
        return _call(fn, job)


def _run_ray(
    fn: Callable[[Any], Any],
    jobs: list[Any],
    record: Callable[[JobOutcome], None],
    workers: int,
    address: str | None,
    initializer: Callable[..., None] | None,
    initargs: tuple,
) -> None:
    """Every job as a Ray task (``num_cpus=1``, no retries); outcomes as they arrive.

    Uses the Ray runtime this process has already started, else connects to ``address`` (a
    cluster head, ``"auto"``), else starts a local runtime with ``workers`` CPUs (and shuts down
    what it started). A task that raises reports its error like a local job; a task whose worker
    dies (e.g. a node lost) is that job's error. ``KeyboardInterrupt`` cancels the tasks.
    """
    ray = import_ray()
    started = False
    if not ray.is_initialized():
        env = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        for name in ("MUJOCO_GL", "PYOPENGL_PLATFORM"):
            if name in os.environ:
                env[name] = os.environ[name]
        kwargs: dict[str, Any] = {
            "include_dashboard": False,
            "runtime_env": {"env_vars": env},
        }
        if address is None:
            kwargs["num_cpus"] = max(1, int(workers))
        ray.init(address=address, **kwargs)
        started = True
    task = ray.remote(num_cpus=1, max_retries=0)(_ray_call)
    try:
        refs = {task.remote(fn, job, initializer, initargs): i for i, job in enumerate(jobs)}
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    i = refs[ref]
                    try:
                        value, err, tb, sec = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                        value, err, tb, sec = None, f"ray task failed ({first})", None, 0.0
                    record(JobOutcome(i, jobs[i], value, err, tb, sec))
        except BaseException:
            for ref in pending:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
            raise
    finally:
        if started:
            ray.shutdown()


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and kill the workers now (they hold nothing to save)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.kill()
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(timeout=5)
