"""Corner-detector error of calibrate-camera's views against the as-built projection (a diagnosis).

For the views ``robotenis calibrate-camera`` would take (same plan, seed,
board), the detected corners (:func:`calibration.camera.detect_corners`) are
compared with the true camera's projection of the board's corners — the truth
is read here only, to score. Per setting: the mean error (bias, px), the RMS
and max (px), the median per-view RMS, and the mean *radial* error (px,
positive outwards) in bands of image radius: a radial pattern is what biases
k1, k2. Settings: noiseless, one noisy frame, ``--frames`` noisy frames; the
symmetry fit with the datasheet lens undone (the default) and without.

    OMP_NUM_THREADS=1 python benchmarks/chessboard_corners.py [--seed S] [--views N] [--frames K]

writes ``benchmarks/results/chessboard_corners.json``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

from calibration.camera import detect_corners
from delta.kinematics import fk
from evaluation.calibrate_camera import BOARD_CENTRE, CameraCalibrationConfig, plan_views
from sim.board import render_board
from sim.world import WorldConfig

RADIUS_BANDS = (0, 100, 200, 300, 400)  # px from the principal point


def corner_errors(cfg: CameraCalibrationConfig, frames: int | None, noisy: bool, lens) -> list[tuple]:
    """Per detected view: (placement, true corners (n, 2) px, detected - true (n, 2) px)."""
    pose_seq, noise_seq = np.random.SeedSequence([cfg.seed, 11]).spawn(2)
    plan = plan_views(cfg, np.random.default_rng(pose_seq))
    rng = np.random.default_rng(noise_seq) if noisy else None
    mount = WorldConfig.from_as_built(cfg.robot).true_mount
    board, cam = cfg.board, cfg.robot.camera
    rows = []
    for p, q, R_wb in plan:
        t_wb = np.asarray(BOARD_CENTRE) - R_wb @ board.centre
        t_wc = fk(cfg.robot.params, q) + mount.offset
        uv = cam.project((board.corners() @ R_wb.T + t_wb - t_wc) @ mount.R_robot_cam)
        img = render_board(cam, board, mount.R_robot_cam, t_wc, R_wb, t_wb, rng, cfg.noise_sigma,
                           frames=frames)
        first = img if frames is None else img[0]
        found, _ = detect_corners(first, board.inner, frames=None if frames is None else img, lens=lens)
        if found is None:
            continue
        if np.abs(found - uv).max() > np.abs(found[::-1] - uv).max():
            found = found[::-1]  # OpenCV may number an asymmetric board from the other end
        rows.append((p, uv, found - uv))
    return rows


def summarize(rows: list[tuple], cam) -> dict:
    """Bias, RMS, max, per-view RMS (px) and the mean radial error per radius band (px)."""
    err = np.concatenate([r[2] for r in rows])
    d = np.concatenate([r[1] for r in rows]) - [cam.cx, cam.cy]
    radius = np.linalg.norm(d, axis=1)
    radial = np.sum(err * d, axis=1) / np.maximum(radius, 1e-9)
    bands = {}
    for lo, hi in itertools.pairwise(RADIUS_BANDS):
        sel = (radius >= lo) & (radius < hi)
        bands[f"{lo}-{hi}"] = float(radial[sel].mean()) if sel.any() else None
    return {"views": len(rows), "bias_px": err.mean(axis=0).tolist(),
            "rms_px": float(np.sqrt(np.mean(err**2))), "max_px": float(np.abs(err).max()),
            "view_rms_median_px": float(np.median([np.sqrt(np.mean(r[2] ** 2)) for r in rows])),
            "radial_mean_px_by_radius": bands}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--views", type=int, default=8, help="views per placement (default 8: 40 views)")
    ap.add_argument("--frames", type=int, default=16)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "chessboard_corners.json")
    args = ap.parse_args()
    cfg = CameraCalibrationConfig(views=args.views, seed=args.seed)
    sheet = cfg.datasheet
    settings = {"noiseless": (None, False, sheet), "noiseless, lens not undone": (None, False, None),
                "1 frame": (None, True, sheet), f"{args.frames} frames": (args.frames, True, sheet)}
    out = {"seed": args.seed, "views_per_placement": args.views}
    for name, (frames, noisy, lens) in settings.items():
        t0 = time.perf_counter()
        out[name] = summarize(corner_errors(cfg, frames, noisy, lens), cfg.robot.camera)
        r = out[name]
        bands = {k: None if v is None else round(v, 4) for k, v in r["radial_mean_px_by_radius"].items()}
        print(f"{name}: {r['views']} views, bias ({r['bias_px'][0]:+.4f}, {r['bias_px'][1]:+.4f}) px, "
              f"RMS {r['rms_px']:.4f}, max {r['max_px']:.4f}, radial by band {bands} "
              f"({time.perf_counter() - t0:.1f} s)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
