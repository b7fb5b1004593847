"""A process pool for simulations on a small shared machine.

Workers are *spawned* (fresh interpreters) with ``OMP_NUM_THREADS=1`` and
``OPENBLAS_NUM_THREADS=1`` in their environment before numpy loads: with
threaded BLAS on 2 shared cores a pool ran 2x slower than serial (docs/ARCHITECTURE.md, "Measured facts").

The parent owns the workers' lives: they ignore SIGINT (a Ctrl-C reaches the
whole process group; the parent decides), and when the ``with`` block exits by
an exception (an error, Ctrl-C, SIGTERM via :mod:`evaluation.signals`) the
workers are terminated and joined instead of finishing their queue: nothing is
left running.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_context

_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
#: Seconds a terminated worker gets to exit before it is killed.
_JOIN_TIMEOUT = 5.0


def _single_threaded() -> None:
    for name in _THREAD_VARS:
        os.environ[name] = "1"


def _worker_init() -> None:
    _single_threaded()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop ``pool`` now: cancel what is queued, terminate and join the workers."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(_JOIN_TIMEOUT)
        if p.is_alive():
            p.kill()
            p.join()


@contextmanager
def process_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A spawn-context pool of ``workers`` single-threaded processes.

    The parent's thread variables are set only while the workers start (they
    inherit the environment) and restored afterwards.
    """
    saved = {name: os.environ.get(name) for name in _THREAD_VARS}
    _single_threaded()
    try:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                   initializer=_worker_init)
        try:
            yield pool
        except BaseException:
            _terminate(pool)
            raise
        pool.shutdown(wait=True)
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
