"""Tracking error of the visual servo vs its gain, latency and filter process noise.

How the operating point was chosen (tuned ONCE, on the as-built oracle, then
used unchanged for every parameter set): the true tracking error (RMS after a
1 s settling time) of short trials on the built-in trajectories, swept over

* the loop gain lambda (1/s) at the default latency and filter;
* the latency (camera periods, capture -> actuation) at the default gain —
  the controller's prediction horizon follows the latency it is told;
* the CA filter's jerk spectral density at the default gain.

Writes ``benchmarks/results/servo_sweep.json`` and ``servo_sweep.png``.

Run::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_servo_sweep.py [--quick] [--jobs 2]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"
GAINS = (5.0, 10.0, 20.0, 30.0, 40.0, 60.0, 90.0)
LATENCIES = (0, 1, 2, 3, 4, 6)
JERK_PSDS = (10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0)


def _trial(job: tuple) -> dict:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from controller.tracker import TrackerSettings
    from delta import DeltaParams
    from evaluation.experiment import run_trial

    sweep, value, traj, duration, params_label = job
    robot = DeltaParams.table1()
    params = robot if params_label == "as-built" else DeltaParams.nominal()
    key = {"gain": "gain", "latency": "latency_periods", "jerk_psd": "jerk_psd"}[sweep]
    settings = TrackerSettings(**{key: value})
    t0 = time.perf_counter()
    r = run_trial(robot, params, traj, seed=0, duration=duration, settings=settings)
    return {
        "sweep": sweep, "value": value, "trajectory": traj, "params": params_label,
        "error_true_rms_mm": r.error_true_rms_m * 1e3, "error_true_max_mm": r.error_true_max_m * 1e3,
        "error_rms_mm": r.error_rms_m * 1e3, "tip": r.tip, "tip_true": r.tip_true,
        "lost_frames": r.lost_frames, "stable": r.stable, "wall_s": time.perf_counter() - t0,
    }


def _plot(rows: list[dict], defaults: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    panels = (("gain", "gain λ (1/s)"), ("latency", "latency (periods of 8.33 ms)"),
              ("jerk_psd", "CA jerk PSD ((m/s³)²/Hz)"))
    for ax, (sweep, label) in zip(axes, panels, strict=True):
        for traj in sorted({r["trajectory"] for r in rows}):
            pts = sorted((r["value"], r["error_true_rms_mm"], r["stable"]) for r in rows
                         if r["sweep"] == sweep and r["trajectory"] == traj)
            x = [p[0] for p in pts]
            y = [p[1] if p[2] else np.nan for p in pts]
            ax.plot(x, y, "o-", label=traj)
        ax.axvline(defaults[sweep], color="k", ls="--", lw=1, label="operating point")
        ax.set_xlabel(label)
        ax.set_ylabel("true tracking error, RMS (mm)")
        ax.set_yscale("log")
        if sweep in ("gain", "jerk_psd"):
            ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Visual servo on the as-built oracle: error vs gain, latency, filter "
                 "(unstable points omitted)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> int:
    from controller.tracker import TrackerSettings

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="one trajectory, 2 s trials")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--duration", type=float, default=4.0, help="trial length (s, default 4)")
    args = ap.parse_args()
    trajs = ("circle",) if args.quick else ("circle", "figure-eight", "ping-pong")
    duration = 2.0 if args.quick else args.duration
    d = TrackerSettings()
    defaults = {"gain": d.gain, "latency": d.latency_periods, "jerk_psd": d.jerk_psd}
    jobs = [(s, v, t, duration, "as-built") for t in trajs
            for s, values in (("gain", GAINS), ("latency", LATENCIES), ("jerk_psd", JERK_PSDS))
            for v in values]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(_trial, jobs))
    wall = time.perf_counter() - t0
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = {"duration_s": duration, "settle_s": 1.0, "robot": "table1 (as-built), controller given the oracle",
           "defaults": defaults, "wall_s": wall, "rows": rows}
    (RESULTS / "servo_sweep.json").write_text(json.dumps(out, indent=2) + "\n")
    _plot(rows, defaults, RESULTS / "servo_sweep.png")
    for r in rows:
        print(f"{r['sweep']:9s} {r['value']:8g} {r['trajectory']:13s} rms {r['error_true_rms_mm']:8.3f} mm "
              f"max {r['error_true_max_mm']:8.3f} mm tip {r['tip']:.4f} lost {r['lost_frames']:4d} "
              f"stable {r['stable']}")
    print(f"{len(rows)} trials in {wall:.0f} s -> {RESULTS / 'servo_sweep.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
