"""The one gate through which the project's JSON files are read.

Every failure is one ``error`` (the caller's exception class, a
:class:`delta.errors.RobotenisError`) whose message names the file, what is
wrong and what to do: unreadable or oversized file, bytes that are not UTF-8,
invalid JSON, nesting deeper than :data:`MAX_DEPTH`, NaN/Infinity, numbers
that overflow a float (``1e400``) or integers beyond :data:`MAX_INT_DIGITS`
digits, duplicate keys. A UTF-8 byte-order mark is accepted (editors on
Windows write one).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

#: Largest JSON file read (bytes). A 300-pose calibration data file is ~0.3 MB;
#: the limit keeps a wrong path (an image, a disk dump) from filling memory.
MAX_JSON_BYTES = 64 * 2**20
#: Deepest nesting accepted. The project's formats nest at most 4 deep; the
#: bound keeps a hostile file from exhausting Python's recursion limit.
MAX_DEPTH = 32
#: Longest integer literal accepted (a 64-bit integer has at most 20 digits);
#: longer ones are a corrupted file, and would overflow when made floats.
MAX_INT_DIGITS = 20


class _Reject(ValueError):
    """Raised from the decoder hooks; turned into the caller's error."""


def _parse_constant(name: str) -> float:
    raise _Reject(f"the non-finite value {name} is not allowed (values must be finite numbers)")


def _parse_float(text: str) -> float:
    value = float(text)
    if value in (float("inf"), float("-inf")):
        raise _Reject(f"the number {text[:40]!r} overflows a 64-bit float (|x| > 1.8e308)")
    return value


def _parse_int(text: str) -> int:
    digits = text.lstrip("-")
    if len(digits) > MAX_INT_DIGITS:
        raise _Reject(f"an integer literal of {len(digits)} digits ({text[:20]}...) is too large "
                      f"(at most {MAX_INT_DIGITS} digits)")
    return int(text)


def _unique_keys(pairs: list[tuple[str, object]]) -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in pairs:
        if key in out:
            raise _Reject(f"duplicate key {key[:40]!r}")
        out[key] = value
    return out


def _depth(data: object) -> int:
    """Nesting depth of a decoded value, without recursion."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict | list):
            deepest = max(deepest, depth)
            if depth <= MAX_DEPTH:
                stack.extend((v, depth + 1) for v in (item.values() if isinstance(item, dict) else item))
    return deepest


def read_bytes(path: str | Path, error: type[Exception], what: str, max_bytes: int) -> bytes:
    """The content of a regular file of at most ``max_bytes``, size checked *before* reading."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            size = path.stat().st_size
            if size > max_bytes:
                raise error(f"{what} {str(path)!r} is {size} bytes, over the limit of {max_bytes} "
                            "bytes; is it the right file?")
            data = f.read(max_bytes + 1)  # a device or pipe may report size 0
    except OSError as exc:
        raise error(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(f"{what} {str(path)!r} is over the limit of {max_bytes} bytes; is it the right file?")
    return data


def decode_text(data: bytes, path: str | Path, error: type[Exception], what: str) -> str:
    """UTF-8 text (a leading byte-order mark dropped); non-UTF-8 bytes name their offset."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start}: "
                    f"{data[exc.start:exc.start + 1]!r}); save it as UTF-8") from None


def read_json(path: str | Path, error: type[Exception], what: str,
              max_bytes: int = MAX_JSON_BYTES) -> object:
    """Parse a JSON file strictly (see the module docstring for what is refused).

    Raises ``error`` (the caller's exception class) with a one-line message
    naming ``what`` and the file.
    """
    path = Path(path)
    text = decode_text(read_bytes(path, error, what, max_bytes), path, error, what)
    where = f"{what} {str(path)!r}"
    try:
        data = json.loads(text, parse_constant=_parse_constant, parse_float=_parse_float,
                          parse_int=_parse_int, object_pairs_hook=_unique_keys)
    except _Reject as exc:
        raise error(f"{where}: {exc}; fix the file") from None
    except RecursionError:
        raise error(f"{where} is nested too deeply (limit {MAX_DEPTH} levels); is it the right "
                    "file?") from None
    except ValueError as exc:  # JSONDecodeError is a ValueError
        raise error(f"{where} is not valid JSON: {exc}; fix the file") from None
    if _depth(data) > MAX_DEPTH:
        raise error(f"{where} is nested too deeply (limit {MAX_DEPTH} levels); is it the right file?")
    return data


def check_keys(data: dict, allowed: Iterable[str], error: type[Exception], what: str) -> None:
    """Refuse keys of ``data`` outside ``allowed`` (a misspelt key would be silently ignored)."""
    allowed = list(allowed)
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise error(f"unknown key(s) {unknown[:5]} in {what}; allowed keys are {allowed}")


def load_json_file(path: str | Path, from_dict: Callable[[object], T], error: type[Exception],
                   what: str) -> T:
    """:func:`read_json`, then ``from_dict`` of its content; ``error`` from either names the file."""
    path = Path(path)
    data = read_json(path, error, what)
    try:
        return from_dict(data)
    except error as exc:
        raise error(f"{what} {str(path)!r}: {exc}") from None


def write_json(path: str | Path, data: object) -> None:
    """Write ``data`` as indented JSON, atomically (a temporary file renamed into place).

    NaN and infinities are refused (``ValueError``): every number a result
    file holds must be one that :func:`read_json` reads back.
    """
    path = Path(path)
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"  # refuses NaN before anything is written
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
