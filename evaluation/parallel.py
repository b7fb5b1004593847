"""A process pool for simulations on a small shared machine.

Workers are *spawned* (fresh interpreters) with ``OMP_NUM_THREADS=1`` and
``OPENBLAS_NUM_THREADS=1`` in their environment before numpy loads: with
threaded BLAS on 2 shared cores a pool ran 2x slower than serial (DESIGN.md).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_context

_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def _single_threaded() -> None:
    for name in _THREAD_VARS:
        os.environ[name] = "1"


@contextmanager
def process_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A spawn-context pool of ``workers`` single-threaded processes.

    The parent's thread variables are set only while the workers start (they
    inherit the environment) and restored afterwards.
    """
    saved = {name: os.environ.get(name) for name in _THREAD_VARS}
    _single_threaded()
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                 initializer=_single_threaded) as pool:
            yield pool
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
