"""PyBullet, imported once without its build-time banner.

``import pybullet`` prints "pybullet build time: ..." from C straight to a file
descriptor (stderr), and some solvers print banners to stdout; either would
spoil a ``--json`` output or the one-line error a command promises. Every
module of ``sim`` imports ``pb`` from here.
"""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def quiet_stdout(fds: tuple[int, ...] = (1,)):
    """Silence C-level writes to the file descriptors ``fds`` (PyBullet bypasses Python's streams)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(fd) for fd in fds]
    try:
        with open(os.devnull, "w") as devnull:
            for fd in fds:
                os.dup2(devnull.fileno(), fd)
            yield
    finally:
        for fd, copy in zip(fds, saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)


with quiet_stdout((1, 2)):
    import pybullet as pb

__all__ = ["pb", "quiet_stdout"]
