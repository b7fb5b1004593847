"""``robotenis calibrate``: the paper's kinematic calibration, on the simulator or on stored data.

Without ``--data``: choose ``--poses`` calibration poses (nominal workspace,
5–10 cm from a singularity, ball in view), capture them on simulated worlds
of the as-built robot ``--robot`` averaging ``--images`` frames each, store the
raw data, solve, and score against the truth. With ``--data FILE``: re-solve
stored raw data (no simulator); ``--robot`` then names the truth to score
against, if given.

Writes to ``--out DIR``: ``calibrated.json`` (parameter file, H and phi
nominal), ``calibration.json`` (report), ``calibration.md`` (Table 1 etc.) and
``calibration_data.json`` (the raw data).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from calibration.capture import CaptureSettings
from calibration.data import CalibrationData
from calibration.errors import PoseSelectionError
from calibration.observability import analyse, observability_text
from calibration.poses import DEFAULT_BALL, select_poses
from calibration.report import build_report, heldout_errors, report_markdown, write_outputs
from calibration.solver import SOLVERS, WEIGHTS, solve
from delta.camera import Camera, CameraMount
from delta.kinematics import fk, ik
from delta.params import DeltaParams
from delta.workspace import sample_workspace
from evaluation.commands.common import finite_float, load_params, positive_int


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate",
        help="kinematic calibration with the camera in hand (paper sections III-V.A)",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    p.add_argument("--robot", default=None, metavar="FILE.json|nominal|table1",
                   help="the as-built robot to simulate (default: table1); with --data, the truth "
                        "to score against (default: none)")
    p.add_argument("--nominal", default="nominal", metavar="FILE.json|nominal",
                   help="the nominal parameters: start of the solver and pose planning (default: nominal)")
    p.add_argument("--poses", type=positive_int, default=300,
                   help="calibration poses (default: 300, the paper's)")
    p.add_argument("--images", type=positive_int, default=500,
                   help="images averaged per pose (default: 500, the paper's)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    p.add_argument("--solver", choices=SOLVERS, default="gn",
                   help="gn: Gauss-Newton with pseudoinverse (eq. 8); lm: Levenberg-Marquardt; "
                        "trf: trust region with Huber loss (default: gn)")
    p.add_argument("--weights", choices=WEIGHTS, default="spread",
                   help="spread: weight each pose's equations by the covariance propagated from the "
                        "measured image-to-image spread (generalised least squares; default); none: "
                        "the paper's plain sum of squares. Falls back to none when the data carry no "
                        "spread")
    p.add_argument("--out", type=Path, default=Path("calibration_out"), metavar="DIR",
                   help="output directory (default: calibration_out)")
    p.add_argument("--data", type=Path, default=None, metavar="FILE",
                   help="re-solve this raw data file instead of capturing")
    p.add_argument("--workers", type=positive_int, default=2, help="capture processes (default: 2)")
    p.add_argument("--method", choices=("exact", "paper", "naive"), default="exact",
                   help="vision method for the ball (default: exact)")
    p.add_argument("--ball", nargs=3, type=finite_float, metavar=("X", "Y", "Z"), default=None,
                   help=f"where the ball hangs, robot frame, mm (default: {(DEFAULT_BALL * 1e3).tolist()})")
    p.add_argument("--distance-range", nargs=2, type=finite_float, metavar=("LO", "HI"),
                   default=(5.0, 10.0),
                   help="keep poses LO-HI cm from the nearest singularity (default: 5 10, the paper's)")
    p.add_argument("--heldout", type=positive_int, default=200,
                   help="held-out poses per group for the accuracy check (default: 200)")
    p.add_argument("--vision", choices=("image", "oracle"), default="image",
                   help="image: measure rendered frames (default); oracle: use the simulator's true "
                        "ball position (diagnosis: what the calibration reaches with perfect vision)")
    p.add_argument("--exact-sim", action="store_true",
                   help="step the physics and render every frame (no static-scene shortcuts; slower, "
                        "same numbers to measurement precision)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _heldout(nominal: DeltaParams, truth: DeltaParams, calibrated: DeltaParams, seed: int, n: int,
             ball: np.ndarray) -> dict:
    rng_cal, rng_ws = (np.random.default_rng(s) for s in np.random.SeedSequence([seed, 7]).spawn(2))
    region = select_poses(nominal, rng_cal, n, camera=Camera.default(), mount=CameraMount(), ball=ball)
    ws = sample_workspace(nominal, rng_ws, n, distance_range=(0.05, np.inf))
    sets = {"nominal": nominal, "calibrated": calibrated}
    return {"calibration region (fresh poses, same selection)": heldout_errors(sets, truth, region.q),
            "whole workspace (>= 5 cm from singularities)": heldout_errors(sets, truth, ik(nominal, ws))}


def run(args: argparse.Namespace) -> int:
    t_start = time.perf_counter()
    nominal = load_params(args.nominal)
    ball = DEFAULT_BALL if args.ball is None else np.asarray(args.ball) * 1e-3
    timings: dict = {}
    info: dict = {}
    if args.data is not None:
        data = CalibrationData.load(args.data)
        truth = load_params(args.robot) if args.robot is not None else None
    else:
        truth = load_params(args.robot or "table1")
        data, info = _capture(args, nominal, truth, ball)
        timings["capture_wall_s"] = info["capture_wall_s"]
    weights = args.weights
    if weights == "spread" and np.any(np.einsum("kii->k", data.c_cov) <= 0):
        print("robotenis calibrate: note: the data carry no measured spread; using --weights none",
              file=sys.stderr)
        weights = "none"
    res = solve(data, nominal, solver=args.solver, weights=weights)
    timings["solve_s"] = res.solve_time
    obs = analyse(data, res.params, res.P0)
    heldout = _heldout(nominal, truth, res.params, args.seed, args.heldout, ball) if truth else None
    settings = {"poses": data.n_poses, "images": int(np.median(data.n_images)), "seed": args.seed,
                "solver": args.solver, "weights": weights, "data": str(args.data) if args.data else None,
                "ball_m": ball.tolist(), "method": args.method,
                "distance_range_cm": list(args.distance_range),
                "vision": args.vision if args.data is None else None}
    if info:
        settings["sim"] = {k: v for k, v in info.items() if k != "capture_wall_s"}
    vision_error = _vision_error(data, truth, info, ball) if info and truth is not None else None
    timings["total_s"] = time.perf_counter() - t_start
    report = build_report(res, data, nominal, truth=truth, heldout=heldout, observability=obs.as_dict(),
                          timings=timings, settings=settings)
    if vision_error is not None:
        report["vision_error_vs_truth"] = vision_error
    md = report_markdown(report, nominal, res.params, truth, observability_text(obs))
    paths = write_outputs(args.out, res, report, md, data)
    _summary(report, paths)
    return 0


def _vision_error(data: CalibrationData, truth: DeltaParams, info: dict, ball: np.ndarray) -> dict:
    """Scoring only (simulation): measured ball centres against the true ones.

    The true centre is the as-built robot's FK at the measured resolver
    readings seen through the true camera mount. The depth slope (error of
    the depth per metre of depth) is the part that acts like a scale error
    of the increments, which the calibration turns into length errors.
    """
    mount = CameraMount(data.R_robot_cam, info["true_mount_offset"])
    c_true = mount.camera_from_robot(fk(truth, data.q), ball)
    err = data.c - c_true
    slope, _ = np.polyfit(c_true[:, 2], err[:, 2], 1)
    inc = -(err - err[data.reference]) @ data.R_robot_cam.T
    return {"mean_mm": (err.mean(axis=0) * 1e3).tolist(), "std_mm": (err.std(axis=0) * 1e3).tolist(),
            "max_abs_mm": (np.abs(err).max(axis=0) * 1e3).tolist(),
            "depth_error_slope_mm_per_m": float(slope * 1e3),
            "increment_error_rms_mm": (np.sqrt(np.mean(inc**2, axis=0)) * 1e3).tolist()}


def _capture(args, nominal: DeltaParams, truth: DeltaParams, ball: np.ndarray):
    from evaluation.calibrate_sim import SimSetup, capture_in_sim

    camera, mount = Camera.default(), CameraMount()
    rng = np.random.default_rng(np.random.SeedSequence([args.seed, 1]))
    lo, hi = args.distance_range
    if not 0 <= lo < hi:
        raise PoseSelectionError(f"--distance-range must satisfy 0 <= LO < HI (cm), got {lo} {hi}")
    poses = select_poses(nominal, rng, args.poses, camera=camera, mount=mount, ball=ball,
                         distance_range=(lo * 1e-2, hi * 1e-2))
    setup = SimSetup(truth=truth, ball=tuple(ball.tolist()), seed=args.seed,
                     static_render=not args.exact_sim, hold_physics=not args.exact_sim,
                     vision=args.vision)
    settings = CaptureSettings(n_images=args.images, method=args.method)
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=args.poses, unit="pose", desc="capture", file=sys.stderr)
    try:
        data, info = capture_in_sim(setup, poses.q, settings, workers=args.workers,
                                    progress=bar.update if bar else None)
    finally:
        if bar:
            bar.close()
    return data, info


def _summary(report: dict, paths: dict) -> None:
    res = report["residuals"]
    print(f"calibrated {report['n_poses']} poses ({len(report['skipped'])} skipped) with "
          f"{report['solver']}, weights {report['weights']}: {report['message']}")
    print(f"residual RMS {res['before']['rms_mm']:.4f} mm (nominal) -> {res['after']['rms_mm']:.5f} mm")
    if "max_abs_error" in report:
        m = report["max_abs_error"]
        print("max |error| vs as-built: " + ", ".join(
            f"{k} {v:.4f} {'deg' if k == 'theta0' else 'mm'}" for k, v in m.items() if k != "P0_mm"))
    for group, h in report.get("heldout", {}).items():
        print(f"held-out {group}: nominal RMS {h['nominal']['rms_mm']:.3f} mm, "
              f"calibrated RMS {h['calibrated']['rms_mm']:.4f} mm")
    t = report.get("timings", {})
    print("timings: " + ", ".join(f"{k} {v:.3f}" for k, v in t.items()))
    for name, path in paths.items():
        print(f"{name}: {path}")
