"""Options and helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import math
import tempfile
from collections.abc import Callable
from pathlib import Path

from delta import DeltaParams
from delta.errors import RobotenisError
from delta.jsonio import write_json

__all__ = ["load_params", "write_json"]  # re-exported for the commands


class OutputDirError(RobotenisError):
    """An output directory that cannot be written."""


def ensure_output_dir(out: Path) -> Path:
    """Create ``out`` if needed and prove it writable — before any expensive work.

    Raises
    ------
    OutputDirError
        ``out`` is a file, or cannot be created or written.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"output directory {str(out)!r} is a file; choose another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".probe-"):
            pass
    except OSError as exc:
        raise OutputDirError(f"cannot write to output directory {str(out)!r}: {exc.strerror or exc}; "
                             "choose another --out") from None
    return out


def add_robot_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robot",
        metavar="FILE.json|nominal|table1",
        default="table1",
        help="the as-built robot: a parameter file (JSON, SI units) or a built-in set "
        "(default: table1, the paper's calibrated Table 1 column)",
    )


def add_seed_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")


#: A built-in set name or a parameter file's path -> DeltaParams.
load_params = DeltaParams.load


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def int_at_least(minimum: int, why: str = "") -> Callable[[str], int]:
    """argparse type factory: an integer >= ``minimum`` (``why`` explains the bound)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < minimum:
            reason = f" ({why})" if why else ""
            raise argparse.ArgumentTypeError(f"must be >= {minimum}{reason}, got {value}")
        return value

    return parse


#: argparse type: an integer >= 1.
positive_int = int_at_least(1)


def int_in_range(lo: int, hi: int, why: str = "") -> Callable[[str], int]:
    """argparse type factory: an integer in ``[lo, hi]`` (``why`` explains the bounds)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not lo <= value <= hi:
            reason = f" ({why})" if why else ""
            raise argparse.ArgumentTypeError(f"must lie in [{lo}, {hi}]{reason}, got {value}")
        return value

    return parse


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value
