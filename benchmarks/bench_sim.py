"""Simulator speed benchmark: ``python benchmarks/bench_sim.py [--repeat N] [--baseline GITREF]``.

The same figures as ``robotenis bench --json`` (implementation in
:mod:`evaluation.bench`), printed as JSON. Run with
``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`` on an otherwise idle core.

``--baseline GITREF`` times the tree as it was at GITREF (``git archive``
into a temporary directory) side by side with the working tree: ``--repeat``
rounds, each running one ``evaluation.bench.run(repeat=1)`` of either tree in
a fresh process, alternately, so that both see the same machine load; the
medians per figure of both and their ratios (current / baseline) are printed.
``--cpu K`` pins those processes to core K.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from evaluation.bench import run

ROOT = Path(__file__).resolve().parents[1]
_CHILD = ("import json, sys; from evaluation.bench import run; "
          "print(json.dumps(run(repeat=1, window_size=int(sys.argv[1]))))")


def _checkout(ref: str) -> Path:
    """The tree at git ``ref`` in a temporary directory (nothing in the work tree changes)."""
    data = subprocess.run(["git", "archive", ref], cwd=ROOT, check=True, capture_output=True).stdout
    tmp = Path(tempfile.mkdtemp(prefix="bench_sim_baseline_"))
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=data, check=True)
    return tmp


def _once(tree: Path, window: int, cpu: int | None) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    cmd = [sys.executable, "-c", _CHILD, str(window)]
    if cpu is not None:
        cmd = ["taskset", "-c", str(cpu), *cmd]
    # cwd = the tree itself: its packages come first on sys.path.
    out = subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def side_by_side(ref: str, repeat: int, window: int, cpu: int | None) -> dict:
    """Medians of ``repeat`` interleaved single runs of the tree at ``ref`` and of the work tree."""
    base_tree = _checkout(ref)
    runs: dict[str, list[dict]] = {"baseline": [], "current": []}
    for _ in range(repeat):
        runs["baseline"].append(_once(base_tree, window, cpu))
        runs["current"].append(_once(ROOT, window, cpu))
    keys = [k for k, v in runs["current"][0].items()
            if isinstance(v, float) and k in runs["baseline"][0] and not k.startswith("load")]
    med = {name: {k: float(np.median([r[k] for r in rs])) for k in keys} for name, rs in runs.items()}
    return {"baseline_ref": ref, "repeat": repeat, "window_size_px": window, "cpu": cpu,
            "baseline": med["baseline"], "current": med["current"],
            "ratio_current_over_baseline": {k: med["current"][k] / med["baseline"][k] for k in keys},
            "load_average_1min": os.getloadavg()[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--window", type=int, default=96)
    parser.add_argument("--baseline", metavar="GITREF", default=None,
                        help="also time the tree at GITREF, interleaved with the work tree")
    parser.add_argument("--cpu", type=int, default=None, help="pin the timed processes to this core")
    args = parser.parse_args()
    if args.baseline is None:
        result = run(repeat=args.repeat, window_size=args.window)
    else:
        result = side_by_side(args.baseline, args.repeat, args.window, args.cpu)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
