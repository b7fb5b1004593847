"""The one gate through which the project's CSV files are read.

Like :mod:`delta.jsonio`: the file size is checked before anything is read,
bytes that are not UTF-8 and over-long fields are refused, a UTF-8
byte-order mark is accepted, and every failure is one ``error`` (the caller's
:class:`delta.errors.RobotenisError` subclass) naming the file and what to do.
"""

from __future__ import annotations

import csv
from pathlib import Path

from delta.jsonio import decode_text, read_bytes

#: Largest CSV file read (bytes): ~800 000 rows of ``t,x,y,z`` (over 10 minutes
#: sampled at 1 kHz); the limit keeps a wrong path from filling memory.
MAX_CSV_BYTES = 32 * 2**20
#: Longest field accepted (characters): a number needs ~25.
MAX_FIELD_CHARS = 100


def read_csv(path: str | Path, error: type[Exception], what: str,
             max_bytes: int = MAX_CSV_BYTES) -> tuple[list[str], list[list[str]]]:
    """The header (fields stripped of blanks) and the data rows of a CSV file, as strings.

    Row ``k`` of the returned list is line ``k + 2`` of the file (the header is line 1)
    when no field spans lines.
    """
    path = Path(path)
    text = decode_text(read_bytes(path, error, what, max_bytes), path, error, what)
    where = f"{what} {str(path)!r}"
    try:
        table = list(csv.reader(text.splitlines()))
    except csv.Error as exc:
        raise error(f"{where} is not valid CSV: {exc}; fix the file") from None
    if not table:
        raise error(f"{where} is empty; it needs a header line")
    for row_no, row in enumerate(table, start=1):
        for field in row:
            if len(field) > MAX_FIELD_CHARS:
                raise error(f"{where}: row {row_no} has a field of {len(field)} characters "
                            f"(limit {MAX_FIELD_CHARS}); fix the file")
    return [h.strip() for h in table[0]], table[1:]
