"""Options and helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from pathlib import Path

from delta import DeltaParams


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


def load_params(spec: str) -> DeltaParams:
    """A built-in set name, or a path to a parameter file."""
    if spec in ("nominal", "table1", "as-built"):
        return DeltaParams.builtin(spec)
    return DeltaParams.from_json(spec)


def write_json(path: Path, data: object) -> None:
    """Write JSON atomically (a temporary file renamed into place)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    tmp.replace(path)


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


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value
