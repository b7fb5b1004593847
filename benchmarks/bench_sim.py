"""Simulator speed benchmark: ``python benchmarks/bench_sim.py [--repeat N]``.

The same figures as ``robotenis bench --json`` (implementation in
:mod:`evaluation.bench`), printed as JSON. Run with
``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`` on an otherwise idle core.
"""

from __future__ import annotations

import argparse
import json

from evaluation.bench import run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--window", type=int, default=96)
    args = parser.parse_args()
    print(json.dumps(run(repeat=args.repeat, window_size=args.window), indent=2))


if __name__ == "__main__":
    main()
