"""PyBullet, imported once without its build-time banner on stdout.

``import pybullet`` prints "pybullet build time: ..." from C straight to file
descriptor 1, which would corrupt the JSON a ``--json`` command prints. Every
module of ``sim`` imports ``pb`` from here.
"""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def quiet_stdout():
    """Silence C-level writes to fd 1 (PyBullet prints banners there, not via Python)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


with quiet_stdout():
    import pybullet as pb

__all__ = ["pb", "quiet_stdout"]
