"""Speed of controller.vision.measure_ball per frame: a 96x96 window and a full 640x480 frame.

Also ``still/...``: the per-frame cost of ``measure_still`` on 500 windows of
a still ball (the frames a calibration pose averages), measured together.

Median CPU time (``time.process_time``; ``--clock wall`` for wall time) over
``--repeat`` calls, one core (set the thread variables):

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/vision_speed.py

The machine is shared: medians of several runs differ by tens of percent;
``--stages`` breaks the window time into the pipeline's steps. To compare
with an older version side by side (interleaved calls, same load),
``--baseline GITREF`` imports ``controller/vision`` as it was at GITREF (git
archive into a temporary directory) and times both on the same images:

    OMP_NUM_THREADS=1 python benchmarks/vision_speed.py --baseline 23ed7ea
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

from controller.vision import measure_ball, measure_still
from controller.vision.conic import robust_fit
from controller.vision.detect import as_grey
from controller.vision.edges import scan_edges
from controller.vision.exact import cone_from_conic, sphere_from_cone
from controller.vision.measure import undistort_points
from controller.vision.paper import measure_paper
from delta.camera import BALL_RADIUS, Camera
from delta.interfaces import Window
from sim.exact_render import render_ball

GOALS_MS = {"window": 0.3, "full": 1.0, "still": 0.3}
#: Frames of a still ball measured together for the ``still/...`` figures (a calibration pose's 500).
STILL_FRAMES = 500


_CLOCK = {"cpu": time.process_time, "wall": time.perf_counter}
clock = time.process_time


def _median_ms(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = clock()
        fn()
        ts.append(clock() - t)
    return float(np.median(ts) * 1e3)


def _median_pair_ms(fa, fb, repeat: int) -> tuple[float, float]:
    """Medians (ms) of two functions called alternately, so both see the same machine load."""
    ta, tb = [], []
    for _ in range(repeat):
        t = clock()
        fa()
        ta.append(clock() - t)
        t = clock()
        fb()
        tb.append(clock() - t)
    return float(np.median(ta) * 1e3), float(np.median(tb) * 1e3)


def load_baseline(ref: str):
    """``measure_ball`` of ``controller/vision`` at git ``ref``, imported as package ``vision_baseline``."""
    root = Path(__file__).resolve().parents[1]
    data = subprocess.run(["git", "archive", ref, "controller/vision"], cwd=root, check=True,
                          capture_output=True).stdout
    tmp = Path(tempfile.mkdtemp(prefix="vision_baseline_"))
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(tmp, filter="data")
    pkg = tmp / "vision_baseline"
    (tmp / "controller" / "vision").rename(pkg)
    for f in pkg.glob("*.py"):
        f.write_text(f.read_text().replace("controller.vision", "vision_baseline"))
    sys.path.insert(0, str(tmp))
    return importlib.import_module("vision_baseline").measure_ball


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


def run(repeat: int, stages: bool, baseline=None) -> dict:
    cam = Camera.default()
    rng = np.random.default_rng(0)
    out: dict = {"repeat": repeat, "goals_ms": GOALS_MS, "clock": clock.__name__, "cases": {},
                 "still_frames": STILL_FRAMES, "still_cases": {}}
    if baseline is not None:
        out["baseline_cases"] = {}
        out["baseline_max_position_change_pct_of_depth"] = 0.0
    for depth in (0.3, 0.5, 0.8):
        c = np.array([0.05, 0.03, depth])
        full = render_ball(cam, c, rng=rng, noise_sigma=3.0)
        u, v = cam.project(c)
        win = Window.around(cam, u, v, 96)
        crop = np.ascontiguousarray(full[win.v0 : win.v0 + 96, win.u0 : win.u0 + 96])
        for method in ("exact", "paper", "naive"):
            for kind, img, roi in (("window", crop, win), ("full", full, None)):
                key = f"{kind}/{method}/{depth}"

                def new(img=img, roi=roi, method=method):
                    return measure_ball(img, cam, BALL_RADIUS, method=method, roi=roi)

                if baseline is None:
                    out["cases"][key] = _median_ms(new, repeat)
                    continue

                def old(img=img, roi=roi, method=method):
                    return baseline(img, cam, BALL_RADIUS, method=method, roi=roi)

                change = float(np.linalg.norm(new().position - old().position) / depth * 100)
                out["baseline_max_position_change_pct_of_depth"] = max(
                    out["baseline_max_position_change_pct_of_depth"], change)
                out["baseline_cases"][key], out["cases"][key] = _median_pair_ms(old, new, repeat)
        # A still ball's frames measured together (measure_still), per frame:
        # what a calibration pose's 500 frames cost.
        stack = np.stack([
            render_ball(cam, c, rng=rng, noise_sigma=3.0)[win.v0 : win.v0 + 96, win.u0 : win.u0 + 96]
            for _ in range(STILL_FRAMES)])
        still_repeat = max(3, repeat // 60)
        out["still_cases"][f"still/exact/{depth}"] = _median_ms(
            lambda stack=stack, win=win: measure_still(stack, cam, BALL_RADIUS, roi=win), still_repeat
        ) / STILL_FRAMES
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
    ap.add_argument("--clock", choices=sorted(_CLOCK), default="cpu", help="CPU (default) or wall time")
    ap.add_argument("--baseline", metavar="GITREF", help="also time controller/vision at this git ref")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = ap.parse_args()
    global clock
    clock = _CLOCK[args.clock]
    baseline = load_baseline(args.baseline) if args.baseline else None
    res = run(args.repeat, args.stages, baseline)
    if baseline is not None:
        res["baseline_ref"] = args.baseline
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "vision_speed.json").write_text(json.dumps(res, indent=1))
    for k, v in res["cases"].items():
        old = res.get("baseline_cases", {}).get(k)
        vs = f"  baseline {old:7.3f} ms  x{old / v:4.2f}" if old is not None else ""
        print(f"{k:22s} {v:7.3f} ms  (goal {GOALS_MS[k.split('/')[0]]} ms){vs}")
    if baseline is not None:
        change = res["baseline_max_position_change_pct_of_depth"]
        print(f"largest position change vs baseline: {change:.2e} % of depth")
    for k, v in res["still_cases"].items():
        print(f"{k:22s} {v:7.3f} ms per frame of {res['still_frames']}, measured together "
              f"(goal {GOALS_MS['still']} ms)")
    for k, v in res.get("stages_window_0.5m", {}).items():
        print(f"  stage {k:18s} {v:7.3f} ms")
    print(f"numpy a + 1.0 (1000 floats): {res['numpy_add_1000_us']:.2f} us (machine-speed reference)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
