"""Speed of controller.vision.measure_ball per frame: a 96x96 window and a full 640x480 frame.

Median wall time over ``--repeat`` calls, one core (set the thread variables):

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/vision_speed.py

The machine is shared: medians of several runs differ by tens of percent;
``--stages`` breaks the window time into the pipeline's steps.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from controller.vision import measure_ball
from controller.vision.conic import robust_fit
from controller.vision.detect import as_grey, scan_edges
from controller.vision.exact import cone_from_conic, sphere_from_cone
from controller.vision.measure import undistort_points
from controller.vision.paper import measure_paper
from delta.camera import BALL_RADIUS, Camera
from delta.interfaces import Window
from sim.exact_render import render_ball

GOALS_MS = {"window": 0.3, "full": 1.0}


def _median_ms(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts) * 1e3)


def _stages(cam: Camera, crop: np.ndarray, win: Window, repeat: int) -> dict[str, float]:
    """Median time (ms) of each pipeline step on one window."""
    grey = as_grey(crop, cam, win)
    scan = scan_edges(grey, (win.u0, win.v0))
    ideal = undistort_points(scan.points, cam)
    fit = robust_fit(ideal)
    cone = cone_from_conic(fit.conic, cam)
    return {
        "scan_edges": _median_ms(lambda: scan_edges(grey, (win.u0, win.v0)), repeat),
        "undistort_points": _median_ms(lambda: undistort_points(scan.points, cam), repeat),
        "robust_fit": _median_ms(lambda: robust_fit(ideal), repeat),
        "exact_cone": _median_ms(lambda: sphere_from_cone(cone, BALL_RADIUS), repeat),
        "paper_eqs_9_22": _median_ms(lambda: measure_paper(cone, BALL_RADIUS), repeat),
    }


def run(repeat: int, stages: bool) -> dict:
    cam = Camera.default()
    rng = np.random.default_rng(0)
    out: dict = {"repeat": repeat, "goals_ms": GOALS_MS, "cases": {}}
    for depth in (0.3, 0.5, 0.8):
        c = np.array([0.05, 0.03, depth])
        full = render_ball(cam, c, rng=rng, noise_sigma=3.0)
        u, v = cam.project(c)
        win = Window.around(cam, u, v, 96)
        crop = np.ascontiguousarray(full[win.v0 : win.v0 + 96, win.u0 : win.u0 + 96])
        for method in ("exact", "paper", "naive"):
            out["cases"][f"window/{method}/{depth}"] = _median_ms(
                lambda crop=crop, win=win, method=method: measure_ball(
                    crop, cam, BALL_RADIUS, method=method, roi=win
                ),
                repeat,
            )
            out["cases"][f"full/{method}/{depth}"] = _median_ms(
                lambda full=full, method=method: measure_ball(full, cam, BALL_RADIUS, method=method), repeat
            )
        if stages and depth == 0.5:
            out["stages_window_0.5m"] = _stages(cam, crop, win, repeat)
    t = time.perf_counter()
    a = np.ones(1000)
    for _ in range(2000):
        a = a + 1.0
    out["numpy_add_1000_us"] = (time.perf_counter() - t) / 2000 * 1e6  # machine-speed reference
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=300)
    ap.add_argument("--stages", action="store_true", help="also time the pipeline's steps")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = ap.parse_args()
    res = run(args.repeat, args.stages)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "vision_speed.json").write_text(json.dumps(res, indent=1))
    for k, v in res["cases"].items():
        print(f"{k:22s} {v:7.3f} ms  (goal {GOALS_MS[k.split('/')[0]]} ms)")
    for k, v in res.get("stages_window_0.5m", {}).items():
        print(f"  stage {k:18s} {v:7.3f} ms")
    print(f"numpy a + 1.0 (1000 floats): {res['numpy_add_1000_us']:.2f} us (machine-speed reference)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
