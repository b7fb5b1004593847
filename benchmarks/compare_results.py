"""Compare two result directories: every value of the first's JSON files (timings aside) unchanged.

Usage: ``python benchmarks/compare_results.py BASE_DIR NEW_DIR`` (e.g. two ``robotenis reproduce --quick``
outputs of two commits on the same seed). Keys only the new run has are listed, not counted as changes;
wall-clock keys are skipped. Exit 1 when a value changed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

TIMING_KEYS = {"wall_time", "solve_time_s", "wall_time_s", "timings", "capture_wall_s", "task_wall_s",
               "capture_cpu_s", "wall_s", "cpu_s", "total_s", "solve_s"}


def changed(old: object, new: object, path: str, added: list[str]) -> list[str]:
    """Paths where ``new`` differs from ``old`` (keys only in ``new`` go to ``added``)."""
    if isinstance(old, dict):
        if not isinstance(new, dict):
            return [path]
        out = []
        for key, value in old.items():
            if key in TIMING_KEYS:
                continue
            if key not in new:
                out.append(f"{path}/{key} missing")
            else:
                out += changed(value, new[key], f"{path}/{key}", added)
        added += [f"{path}/{key}" for key in new if key not in old]
        return out
    if isinstance(old, list):
        if not isinstance(new, list) or len(old) != len(new):
            return [path]
        return [p for i, (a, b) in enumerate(zip(old, new, strict=True))
                for p in changed(a, b, f"{path}[{i}]", added)]
    return [] if old == new else [path]


def main(argv: list[str]) -> int:
    base, new = (Path(a) for a in argv)
    added: list[str] = []
    diffs = []
    for f in sorted(base.rglob("*.json")):
        other = new / f.relative_to(base)
        if not other.exists():
            diffs.append(f"{f.relative_to(base)} missing")
            continue
        diffs += changed(json.loads(f.read_text()), json.loads(other.read_text()), str(f.relative_to(base)),
                         added)
    print("changed:", diffs or "none")
    print("added keys:", len(added))
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
