"""Tracking error of the visual servo vs its gain, latency and filter process noise.

How the operating point was chosen (tuned ONCE, on the as-built oracle, then
used unchanged for every parameter set): the true tracking error (RMS after a
1 s settling time) of short trials on the built-in trajectories, swept over

* the loop gain lambda (1/s) at the default latency and filter;
* the latency (camera periods, capture -> actuation) at the default gain —
  the controller's prediction horizon follows the latency it is told;
* the CA filter's jerk spectral density at the default gain.

Writes ``benchmarks/results/servo_sweep.json`` and ``servo_sweep.png``.

``--long``: instead, 60 s trials of every built-in trajectory (plus a 1 m/s
circle) with the as-built oracle and the nominal parameters at the operating
point — stability and steady error per trajectory; writes
``servo_long.json`` and ``servo_long.png`` (true tracking error over time).

``--scale``: how the nominal set's handicap grows with the size of the
kinematic errors: as-built robots ``nominal + s (table1 - nominal)`` for
s = 1, 2, 5, 10, tracked with the oracle and with the nominal set; writes
``servo_scale.json``.

Run::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_servo_sweep.py [--quick] [--jobs 2]
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_servo_sweep.py --long [--duration 60]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from controller.tracker import TrackerSettings
from delta import DeltaParams
from delta.kinematics import ik, jacobian
from evaluation.experiment import run_trial
from sim import trajectories

RESULTS = Path(__file__).resolve().parent / "results"
GAINS = (5.0, 10.0, 20.0, 30.0, 40.0, 60.0, 90.0)
LATENCIES = (0, 1, 2, 3, 4, 6)
JERK_PSDS = (10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0)


def _trial(job: tuple) -> dict:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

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


#: Long-run trajectories: the built-ins, and a circle at 1 m/s (r = 0.15 m, period 0.3 pi s).
LONG_TRAJECTORIES = ("line", "circle", "figure-eight", "smooth-random", "ping-pong", "circle-1mps")


def _long_trial(job: tuple) -> dict:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

    name, duration, params_label = job
    robot = DeltaParams.table1()
    params = robot if params_label == "as-built" else DeltaParams.nominal()
    traj = trajectories.circle(period=0.3 * np.pi) if name == "circle-1mps" else name
    t0 = time.perf_counter()
    r = run_trial(robot, params, traj, seed=0, duration=duration)
    speed = np.linalg.norm(r.ball_true_vel, axis=1)
    err = np.linalg.norm(r.error_true, axis=1)
    keep = r.t >= r.settle_time
    return {
        "trajectory": name, "params": params_label, "duration_s": duration,
        "ball_speed_max_m_s": float(speed.max()), "ball_speed_mean_m_s": float(speed.mean()),
        "error_true_rms_mm": r.error_true_rms_m * 1e3, "error_true_max_mm": r.error_true_max_m * 1e3,
        "error_true_median_mm": float(np.median(err[keep])) * 1e3,
        "error_rms_mm": r.error_rms_m * 1e3, "tip": r.tip, "tip_true": r.tip_true,
        "lost_frames": r.lost_frames, "stable": r.stable, "failure": r.failure,
        "saturated_frames": int(r.saturated.sum()), "wall_s": time.perf_counter() - t0,
        "series_t": r.t[::6].tolist(), "series_error_true_mm": (err[::6] * 1e3).tolist(),
    }


SCALES = (1.0, 2.0, 5.0, 10.0)


def _scale_trial(job: tuple) -> dict:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

    scale, traj, duration, params_label = job
    nominal, table1 = DeltaParams.nominal(), DeltaParams.table1()
    robot = nominal.with_vector(nominal.to_vector() + scale * (table1.to_vector() - nominal.to_vector()))
    q = ik(robot, np.array([0.0, 0.0, 0.89]))
    D = jacobian(robot, q) @ np.linalg.inv(jacobian(nominal, q)) - np.eye(3)
    params = robot if params_label == "as-built" else nominal
    r = run_trial(robot, params, traj, seed=0, duration=duration)
    return {"scale": scale, "trajectory": traj, "params": params_label,
            "jacobian_mismatch": float(np.linalg.norm(D, 2)),
            "error_true_rms_mm": r.error_true_rms_m * 1e3, "tip": r.tip, "tip_true": r.tip_true,
            "lost_frames": r.lost_frames, "stable": r.stable}


def _plot_long(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in LONG_TRAJECTORIES if any(r["trajectory"] == n for r in rows)]
    fig, axes = plt.subplots(len(names), 1, figsize=(11, 2.0 * len(names)), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        for r in rows:
            if r["trajectory"] == name:
                ax.plot(r["series_t"], r["series_error_true_mm"], lw=0.7,
                        label=f"{r['params']}: RMS {r['error_true_rms_mm']:.2f} mm, TIP {r['tip']:.3f}")
        ax.set_ylabel("|e| (mm)")
        ax.set_yscale("log")
        vmax = max(r["ball_speed_max_m_s"] for r in rows if r["trajectory"] == name)
        ax.set_title(f"{name} (max speed {vmax:.2f} m/s)", fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("True tracking error over 60 s, operating point, as-built robot (table1)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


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

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="one trajectory, 2 s trials")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--duration", type=float, default=4.0, help="trial length (s, default 4)")
    ap.add_argument("--long", action="store_true", help="60 s trials per trajectory instead of sweeps")
    ap.add_argument("--scale", action="store_true",
                    help="nominal vs oracle for as-built robots with scaled Table-1 errors")
    args = ap.parse_args()
    RESULTS.mkdir(parents=True, exist_ok=True)
    if args.scale:
        jobs = [(sc, t, 5.0, p) for sc in SCALES for t in ("circle", "figure-eight")
                for p in ("as-built", "nominal")]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            rows = list(pool.map(_scale_trial, jobs))
        (RESULTS / "servo_scale.json").write_text(json.dumps({"rows": rows}, indent=2) + "\n")
        for r in rows:
            print(f"scale {r['scale']:4g} |J_true J_nom^-1 - I| {r['jacobian_mismatch']:.4f} "
                  f"{r['trajectory']:13s} {r['params']:8s} rms {r['error_true_rms_mm']:.3f} mm "
                  f"TIP {r['tip']:.4f} (true {r['tip_true']:.4f}) lost {r['lost_frames']} "
                  f"stable {r['stable']}")
        return 0
    if args.long:
        duration = args.duration if args.duration != 4.0 else 60.0
        jobs = [(n, duration, p) for n in LONG_TRAJECTORIES for p in ("as-built", "nominal")]
        t0 = time.perf_counter()
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            rows = list(pool.map(_long_trial, jobs))
        (RESULTS / "servo_long.json").write_text(json.dumps(
            {"rows": [{k: v for k, v in r.items() if not k.startswith("series")} for r in rows],
             "wall_s": time.perf_counter() - t0}, indent=2) + "\n")
        _plot_long(rows, RESULTS / "servo_long.png")
        for r in rows:
            print(f"{r['trajectory']:13s} {r['params']:8s} vmax {r['ball_speed_max_m_s']:.2f} m/s  rms "
                  f"{r['error_true_rms_mm']:7.3f} mm  median {r['error_true_median_mm']:7.3f} mm  max "
                  f"{r['error_true_max_mm']:7.3f} mm  TIP {r['tip']:.4f} (true {r['tip_true']:.4f})  "
                  f"lost {r['lost_frames']}  stable {r['stable']}  [{r['wall_s']:.0f} s]")
        return 0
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
