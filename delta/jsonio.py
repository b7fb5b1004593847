"""Strict JSON file reading shared by the project's file formats."""

from __future__ import annotations

import json
from pathlib import Path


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
