"""A study's results on disk: ``trials.jsonl``, one finished trial per line, appended as it completes.

Each line is ``{"index", "hash", "metrics"}`` written whole and flushed to the
disk before the next, so an interrupted study leaves a file of complete
records (at worst a torn last line, which :meth:`TrialStore.load` drops).
``--resume`` keeps the records whose hash matches the spec of the same index
and refuses to mix in records of a changed spec.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from delta.errors import RobotenisError


class StudyStoreError(RobotenisError):
    """A results file that does not belong to the study being resumed, or is damaged."""


class TrialStore:
    """Append-only JSON-lines file of trial results."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def load(self, hashes: list[str]) -> dict[int, dict]:
        """The stored results by index, checked against the current specs' ``hashes``.

        Raises
        ------
        StudyStoreError
            A record whose index or hash is not the current study's (its spec
            changed), or a damaged line before the last.
        """
        if not self.path.exists():
            return {}
        try:
            lines = self.path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise StudyStoreError(f"cannot read {self.path}: {exc}; remove it to start over") from None
        records: dict[int, dict] = {}
        for n, line in enumerate(lines, 1):
            try:
                rec = json.loads(line)
                index, digest = int(rec["index"]), str(rec["hash"])
                rec["metrics"]
            except (ValueError, KeyError, TypeError):
                if n == len(lines):  # torn by an interruption: that trial simply runs again
                    break
                raise StudyStoreError(f"{self.path} line {n} is damaged; remove the file to start over") \
                    from None
            if not 0 <= index < len(hashes) or hashes[index] != digest:
                raise StudyStoreError(
                    f"{self.path} holds trial {index} of a different study spec (hash {digest}); "
                    "--resume only continues the same study: choose another --out or remove the file")
            records[index] = rec
        return records

    def rewrite(self, records: dict[int, dict]) -> None:
        """Keep exactly ``records`` (drops a torn last line before appending resumes)."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", encoding="utf-8") as f:
            for index in sorted(records):
                f.write(json.dumps(records[index], allow_nan=False) + "\n")
        os.replace(tmp, self.path)

    def append(self, record: dict) -> None:
        with self.path.open("a", encoding="utf-8") as f:
            f.write(json.dumps(record, allow_nan=False) + "\n")
            f.flush()
            os.fsync(f.fileno())
