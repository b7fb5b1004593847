"""In-hand camera render benchmark: speed per frame and silhouette accuracy.

``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_render.py [--json]``

Speed: median ms per frame (window 96x96 and full 640x480, with distortion and
read noise) for a ball at several depths, as process CPU time (one core; wall
time on a shared machine mostly measures the other processes) and as wall
time. Accuracy: :func:`sim.render_check.check_rendering` over 9 image
positions x 4 depths + 8 random poses, for the distortion resampling with
1 (plain bilinear), 2 and 3 (default) sub-samples per axis.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from delta.camera import BALL_RADIUS, Camera
from delta.interfaces import Window
from sim.render import InHandCamera
from sim.render_check import check_rendering

DEPTHS = (0.3, 0.5, 0.8)


def _median_ms(fn, repeat: int) -> tuple[float, float]:
    """Median (CPU ms, wall ms) of ``repeat`` calls of ``fn``."""
    cpu, wall = [], []
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return 1e3 * float(np.median(cpu)), 1e3 * float(np.median(wall))


def speed(camera: Camera, repeat_window: int = 300, repeat_full: int = 30, size: int = 96) -> dict:
    """Render times per frame (ms) by depth, window and full frame, noise on."""
    cam = InHandCamera(camera)
    rng = np.random.default_rng(0)
    R, t = np.eye(3), np.zeros(3)
    out = {}
    try:
        ball = cam.add_ball(BALL_RADIUS)
        for z in DEPTHS:
            # Off-axis, towards a corner, where distortion is strongest.
            c = np.array([0.25 * z, 0.18 * z, z])
            ball.move(c)
            u, v = camera.project(c)
            w = Window.around(camera, u, v, size)
            win_cpu, win_wall = _median_ms(lambda w=w: cam.render(R, t, w, rng), repeat_window)
            full_cpu, full_wall = _median_ms(lambda: cam.render(R, t, None, rng), repeat_full)
            out[f"{z:.1f}"] = {"window_cpu_ms": win_cpu, "window_wall_ms": win_wall,
                               "full_cpu_ms": full_cpu, "full_wall_ms": full_wall}
        ball.move(np.array([0.0, 0.0, -1.0]))  # behind the camera: the backdrop alone
        w = Window(0, 0, size, size)
        e_cpu, _ = _median_ms(lambda: cam.render(R, t, w, rng), repeat_window)
        f_cpu, _ = _median_ms(lambda: cam.render(R, t, None, rng), repeat_full)
        out["empty"] = {"window_cpu_ms": e_cpu, "full_cpu_ms": f_cpu}
    finally:
        cam.close()
    return out


def accuracy(camera: Camera) -> dict:
    """check_rendering for 1, 2 and 3 resampling sub-samples per axis."""
    table = {}
    for ss in (1, 2, 3):
        r = check_rendering(camera, np.random.default_rng(0), resample_subsamples=ss)
        table[str(ss)] = {k: r[k] for k in ("ball_centre_error_max_px", "ball_radius_error_max_rel",
                                            "window_vs_full_crop_max_grey")}
        table[str(ss)]["ball_radius_error_mean_rel"] = r["full"]["ball_radius_error_mean_rel"]
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON only")
    parser.add_argument("--window", type=int, default=96, help="window size (px)")
    args = parser.parse_args()
    camera = Camera.default()
    t0 = time.perf_counter()
    InHandCamera(camera).close()  # builds the per-camera resampling kernel
    init_s = time.perf_counter() - t0
    result = {"init_s": init_s, "speed_ms": speed(camera, size=args.window), "accuracy": accuracy(camera)}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"first camera init (resampling kernel): {init_s:.2f} s")
    print(f"\nms per frame (median; CPU = one core), window {args.window}x{args.window}, full 640x480")
    print(f"{'depth':>6} {'win CPU':>8} {'win wall':>9} {'full CPU':>9} {'full wall':>10}")
    for z, r in result["speed_ms"].items():
        if z == "empty":
            print(f"{'empty':>6} {r['window_cpu_ms']:8.3f} {'':>9} {r['full_cpu_ms']:9.2f}")
            continue
        print(f"{z:>6} {r['window_cpu_ms']:8.3f} {r['window_wall_ms']:9.3f} "
              f"{r['full_cpu_ms']:9.2f} {r['full_wall_ms']:10.2f}")
    print("\naccuracy vs analytic silhouette (44 poses, both modes), by resampling sub-samples")
    print(f"{'ss':>3} {'centre max px':>14} {'radius max rel':>15} {'radius mean rel':>16} "
          f"{'win-crop grey':>14}")
    for ss, r in result["accuracy"].items():
        print(f"{ss:>3} {r['ball_centre_error_max_px']:14.4f} {r['ball_radius_error_max_rel']:15.2e} "
              f"{r['ball_radius_error_mean_rel']:16.2e} {r['window_vs_full_crop_max_grey']:14d}")


if __name__ == "__main__":
    main()
