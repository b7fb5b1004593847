"""Strict JSON file reading shared by the project's file formats."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed (values must be finite numbers)")


def read_json(path: str | Path, error: type[Exception], what: str) -> object:
    """Parse a JSON file, refusing NaN and Infinity.

    Raises ``error`` (the caller's exception class) with a message naming
    ``what`` and the file when it cannot be read or is not valid JSON.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise error(f"cannot read {what} {str(path)!r}: {exc.strerror}") from exc
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:  # JSONDecodeError is a ValueError
        raise error(f"{what} {str(path)!r} is not valid JSON: {exc}") from exc


def load_json_file(path: str | Path, from_dict: Callable[[object], T], error: type[Exception],
                   what: str) -> T:
    """:func:`read_json`, then ``from_dict`` of its content; ``error`` from either names the file."""
    path = Path(path)
    data = read_json(path, error, what)
    try:
        return from_dict(data)
    except error as exc:
        raise error(f"{what} {str(path)!r}: {exc}") from exc


def write_json(path: str | Path, data: object) -> None:
    """Write ``data`` as indented JSON, atomically (a temporary file renamed into place).

    NaN and infinities are refused (``ValueError``): every number a result
    file holds must be one that :func:`read_json` reads back.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)
