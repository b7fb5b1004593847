"""``robotenis kinematics``: FK, IK and Jacobian of one point or angle triple."""

from __future__ import annotations

import argparse
import json

import numpy as np

from delta.kinematics import fk, ik, jacobian
from delta.workspace import singularity_distance
from evaluation.commands.common import float_in_range, load_params

#: |coordinate| bound (mm): 10 m, the largest link the parameter files allow; any
#: point beyond is unreachable, and the bound keeps the arithmetic from overflowing.
MAX_POINT_MM = 1e4
#: |resolver angle| bound (deg): one turn.
MAX_Q_DEG = 360.0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "kinematics",
        help="forward/inverse kinematics and Jacobian for one pose",
        description="Forward kinematics of a resolver triple (--q, degrees) or inverse "
        "kinematics of a platform position (--point, mm), with the Jacobian dP/dq and the "
        "distance to the nearest singularity. Printed in mm and degrees.",
    )
    p.add_argument(
        "--robot",
        default="nominal",
        metavar="FILE.json|nominal|table1",
        help="parameter set: a JSON file or a built-in set (default: nominal)",
    )
    what = p.add_mutually_exclusive_group()
    what.add_argument("--q", nargs=3, type=float_in_range(-MAX_Q_DEG, MAX_Q_DEG, "degrees, one turn"),
                      metavar=("Q1", "Q2", "Q3"), help="resolver readings (deg); default 0 0 0")
    what.add_argument("--point", nargs=3, type=float_in_range(-MAX_POINT_MM, MAX_POINT_MM, "mm, 10 m"),
                      metavar=("X", "Y", "Z"), help="platform centre in the robot frame (mm, z down)")
    p.add_argument("--json", action="store_true", help="print JSON (SI units) instead of text")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    params = load_params(args.robot)
    if args.point is not None:
        P = np.array(args.point) * 1e-3
        q = ik(params, P)
    else:
        q = np.deg2rad(args.q if args.q is not None else [0.0, 0.0, 0.0])
        P = fk(params, q)
    J = jacobian(params, q)
    dist = float(singularity_distance(params, P))
    if args.json:
        print(json.dumps({"q_rad": q.tolist(), "P_m": P.tolist(), "jacobian_m_per_rad": J.tolist(),
                          "singularity_distance_m": dist}, indent=2))
        return 0
    print(f"q  [deg] : {np.array2string(np.rad2deg(q), precision=6)}")
    print(f"P  [mm]  : {np.array2string(P * 1e3, precision=6)}")
    print("dP/dq [mm/deg]:")
    for row in J * 1e3 * np.pi / 180:
        print("   " + "  ".join(f"{v:10.5f}" for v in row))
    print(f"distance to nearest singularity [mm]: {dist * 1e3:.3f}")
    return 0
