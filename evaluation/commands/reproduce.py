"""``robotenis reproduce``: the main job — calibrate, track, Table 2 (see :mod:`evaluation.reproduce`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from evaluation.calibrate import MAX_IMAGES, MAX_POSES, MAX_WORKERS
from evaluation.commands.common import (
    add_force_option,
    add_robot_option,
    add_seed_option,
    float_in_range,
    int_in_range,
    load_params,
)
from evaluation.recording import add_viewer_options
from evaluation.reproduce import MAX_DURATION, STANDARD_TRAJECTORIES, ReproduceConfig, reproduce


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the main job: calibrate the simulated robot, then reproduce the paper's Table 2",
        description="Calibrate the as-built robot on the simulator the paper's way, track the ball "
        "along several trajectories with nominal, calibrated and as-built (oracle) parameters, "
        "and print Table 2 (TIP, eq. 23) beside the paper's. Writes table2.md, table2.json, "
        "trials.json, the calibration report, PNG figures and a Rerun recording to --out.",
    )
    add_robot_option(p)
    add_seed_option(p)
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
    overrides.update(seed=args.seed, solver=args.solver, workers=args.workers,
                     robot=load_params(args.robot), robot_label=args.robot)
    config = ReproduceConfig.quick(**overrides) if args.quick else ReproduceConfig(**overrides)
    reproduce(config, args.out, viewer=args, progress=not args.quiet, force=args.force)
    return 0
