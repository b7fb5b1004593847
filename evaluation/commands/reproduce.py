"""``robotenis reproduce``: the main job — calibrate, track, Table 2 (see :mod:`evaluation.reproduce`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from delta.camera import Camera
from evaluation.calibrate import IDENTIFY, MAX_IMAGES, MAX_POSES, MAX_WORKERS
from evaluation.commands.common import (
    add_force_option,
    add_seed_option,
    float_in_range,
    int_in_range,
    load_as_built,
    radius_or_as_built,
)
from evaluation.recording import add_viewer_options
from evaluation.reproduce import (
    MAX_DURATION,
    STANDARD_TRAJECTORIES,
    ReproduceConfig,
    ReproduceError,
    reproduce,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the main job: calibrate the simulated robot, then reproduce the paper's Table 2",
        description="Calibrate the as-built robot on the simulator the paper's way, track the ball "
        "along several trajectories with nominal, calibrated and as-built (oracle) parameters, "
        "and print Table 2 (TIP, eq. 23) beside the paper's. Writes table2.md, table2.json, "
        "trials.json, the calibration report, PNG figures and a Rerun recording to --out.",
    )
    p.add_argument("--robot", default="table1", metavar="FILE.json|table1|table1-real|...",
                   help="the as-built robot: parameters and optionally camera, ball_radius, "
                        "mount_rotation (table1-real: table1 with the realistic as-built camera, radius "
                        "and mount rotation); default table1, with the datasheet camera")
    add_seed_option(p)
    p.add_argument("--camera", default="datasheet", metavar="FILE.json|datasheet|calibrate|as-built",
                   help="the camera model the onboard software uses: a camera file, datasheet (the "
                        "default), calibrate (a chessboard calibration on the simulator first) or "
                        "as-built (the simulator's true camera: an oracle, for diagnosis only)")
    p.add_argument("--ball-radius", type=radius_or_as_built, default=None, metavar="R|as-built",
                   help="the ball's radius as measured (m; default: the datasheet's); as-built: the "
                        "truth (an oracle)")
    p.add_argument("--identify", action="append", choices=IDENTIFY, default=[], metavar="WHAT",
                   help="also fit in the kinematic calibration: mount-rotation (the camera's rotation "
                        "on its mount, then given to the calibrated controller)")
    p.add_argument("--chain", action="store_true",
                   help="the whole measurement chain with no oracle value: --camera calibrate "
                        "--identify mount-rotation (give the measured --ball-radius)")
    p.add_argument("--out", type=Path, default=Path("results"), metavar="DIR",
                   help="output directory (default: results)")
    p.add_argument("--quick", action="store_true",
                   help="a short preset (fewer poses, images and seconds; three trajectories)")
    p.add_argument("--trajectories", nargs="+", metavar="NAME|FILE.csv", default=None,
                   help=f"trajectories to track (default: {' '.join(STANDARD_TRAJECTORIES)})")
    p.add_argument("--poses", type=int_in_range(10, MAX_POSES), default=None,
                   help=f"calibration poses, 10-{MAX_POSES} (default: 300; quick: 60)")
    p.add_argument("--images", type=int_in_range(1, MAX_IMAGES), default=None,
                   help=f"images averaged per calibration pose, 1-{MAX_IMAGES} (default: 500; quick: 30)")
    p.add_argument("--duration", type=float_in_range(2.0, MAX_DURATION, "seconds"), default=None,
                   help="simulated seconds per tracking trial (default: 20; quick: 6)")
    p.add_argument("--error-scale", type=float_in_range(0.0, 20.0), default=None, metavar="K",
                   help="multiply the as-built robot's departure from nominal by K (default: 1; "
                        "e.g. 10 for a badly built robot, where calibration matters more)")
    p.add_argument("--solver", choices=("gn", "lm", "trf"), default="gn",
                   help="calibration solver (default: gn, Gauss-Newton with pseudoinverse)")
    p.add_argument("--workers", type=int_in_range(0, MAX_WORKERS), default=0,
                   help="processes (default: 0 = one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_force_option(p)
    add_viewer_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    overrides = {k: v for k, v in (("poses", args.poses), ("images", args.images),
                                   ("duration", args.duration), ("error_scale", args.error_scale))
                 if v is not None}
    if args.trajectories:
        overrides["trajectories"] = tuple(args.trajectories)
    robot = load_as_built(args.robot)
    camera_spec = "calibrate" if args.chain else args.camera
    identify = tuple(dict.fromkeys([*args.identify, *(["mount-rotation"] if args.chain else [])]))
    if args.chain and args.camera not in ("datasheet", "calibrate"):
        raise ReproduceError(f"--chain calibrates the camera; drop --camera {args.camera}")
    if args.ball_radius == "as-built":
        radius = robot.ball_radius  # the oracle, for diagnosis only
    else:
        radius = args.ball_radius
    camera = (camera_spec if camera_spec in ("datasheet", "calibrate", "as-built")
              else Camera.from_json(camera_spec))
    ideal_builtin = args.robot in ("nominal", "table1", "as-built", "ideal-camera")
    overrides.update(seed=args.seed, solver=args.solver, workers=args.workers,
                     robot=robot.params if ideal_builtin else robot, robot_label=args.robot,
                     camera=camera, ball_radius=radius, identify=identify)
    config = ReproduceConfig.quick(**overrides) if args.quick else ReproduceConfig(**overrides)
    reproduce(config, args.out, viewer=args, progress=not args.quiet, force=args.force)
    return 0
