"""Choice of calibration poses (paper section V.A).

Candidates are drawn at random in the workspace computed with the *nominal*
parameters (the true robot is unknown before calibrating) and kept when they
are 5–10 cm from a singularity. Because the camera in hand must see the fixed
ball, a candidate is also kept only when, with the design camera mount, the
ball lies 0.3–0.8 m in front of the camera and its whole silhouette falls
inside the image with a margin (wide enough to absorb the pose error of an
uncalibrated robot, a few mm).

The kept poses are visited in a nearest-neighbour order in joint space so the
robot's moves between them are short.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calibration.errors import PoseSelectionError
from delta.camera import BALL_RADIUS, Camera, CameraMount, sphere_silhouette_pixels
from delta.errors import UnreachablePoseError
from delta.kinematics import ik
from delta.params import DeltaParams
from delta.workspace import sample_workspace, singularity_distance

#: Where the ball hangs by default (m, robot frame, z down): on the robot's
#: axis, below the lower boundary of the workspace (z ~ 1.43 m on the axis),
#: so that the boundary poses around the axis see it 0.3–0.8 m away.
DEFAULT_BALL = np.array([0.0, 0.0, 2.1])
#: The paper's band of distances to the nearest singularity (m).
PAPER_DISTANCE_RANGE = (0.05, 0.10)
#: Ball depth in front of the camera (m): the vision's calibrated range.
DEPTH_RANGE = (0.3, 0.8)
#: Pixels kept free between the ball's silhouette and the image border.
DEFAULT_MARGIN_PX = 24.0


@dataclass(frozen=True)
class PoseSet:
    """Calibration poses: platform targets (m) and nominal-IK joint targets (rad), shape (n, 3)."""

    P: np.ndarray
    q: np.ndarray
    singularity_distance: np.ndarray


def ball_visible(
    camera: Camera,
    mount: CameraMount,
    P: np.ndarray,
    ball: np.ndarray,
    *,
    radius: float = BALL_RADIUS,
    depth_range: tuple[float, float] = DEPTH_RANGE,
    margin_px: float = DEFAULT_MARGIN_PX,
) -> np.ndarray:
    """True where the platform at P (m, (n, 3)) sees the whole ball inside the image with a margin."""
    P = np.atleast_2d(np.asarray(P, dtype=float))
    c = mount.camera_from_robot(P, np.asarray(ball, dtype=float))
    ok = (c[:, 2] >= depth_range[0]) & (c[:, 2] <= depth_range[1])
    # Off-axis directions beyond ~60 deg are far outside any sane field of view
    # and would make the distortion polynomial meaningless.
    ok &= np.hypot(c[:, 0], c[:, 1]) < 1.7 * c[:, 2]
    if np.any(ok):
        px = sphere_silhouette_pixels(camera, c[ok], radius, n=16)
        inside = ((px[..., 0] >= margin_px) & (px[..., 0] <= camera.width - 1 - margin_px)
                  & (px[..., 1] >= margin_px) & (px[..., 1] <= camera.height - 1 - margin_px))
        ok[np.flatnonzero(ok)] = np.all(inside, axis=1)
    return ok


def select_poses(
    nominal: DeltaParams,
    rng: np.random.Generator,
    n: int,
    *,
    camera: Camera,
    mount: CameraMount,
    ball: np.ndarray = DEFAULT_BALL,
    distance_range: tuple[float, float] = PAPER_DISTANCE_RANGE,
    radius: float = BALL_RADIUS,
    depth_range: tuple[float, float] = DEPTH_RANGE,
    margin_px: float = DEFAULT_MARGIN_PX,
    start_q: np.ndarray | None = None,
    max_draws: int = 2_000_000,
) -> PoseSet:
    """``n`` random calibration poses, ordered for short moves.

    Candidates are drawn uniformly in the box of platform positions from which
    the ball can be in view (a cheap pre-filter), then kept when reachable
    with the nominal parameters, 5–10 cm (``distance_range``, m) from a
    singularity, and when :func:`ball_visible`.

    Parameters
    ----------
    start_q : array-like, shape (3,), optional
        Where the robot stands before the first pose (rad); the tour starts
        from the pose nearest to it.

    Raises
    ------
    PoseSelectionError
        If fewer than ``n`` candidates qualify within ``max_draws`` draws.
    """
    if n < 1:
        raise PoseSelectionError(f"the number of poses must be >= 1, got {n}")
    ball = np.asarray(ball, dtype=float)
    # Platform heights from which the ball can be at an allowed depth, and a
    # lateral box from the widest half field of view (with distortion slack).
    z_lo = ball[2] - mount.offset[2] - depth_range[1]
    z_hi = ball[2] - mount.offset[2] - depth_range[0]
    half = 0.7 * depth_range[1]
    box = np.array([[ball[0] - mount.offset[0] - half, ball[0] - mount.offset[0] + half],
                    [ball[1] - mount.offset[1] - half, ball[1] - mount.offset[1] + half],
                    [z_lo, z_hi]])
    def in_view(cand: np.ndarray) -> np.ndarray:
        return ball_visible(camera, mount, cand, ball, radius=radius, depth_range=depth_range,
                            margin_px=margin_px)

    lo, hi = distance_range
    try:
        P = sample_workspace(nominal, rng, n, distance_range=distance_range, box=box,
                             max_draws=max_draws, accept=in_view, batch=4096)
    except UnreachablePoseError as exc:
        raise PoseSelectionError(
            f"no {n} candidate poses are {lo * 100:g}-{hi * 100:g} cm from a singularity and see the "
            f"ball at {ball.tolist()} m within {depth_range} m depth ({exc}); move the ball, ask for "
            "fewer poses or widen the distance range"
        ) from exc
    try:
        q = ik(nominal, P)
    except UnreachablePoseError as exc:  # pragma: no cover - reachable() checked it
        raise PoseSelectionError(str(exc)) from exc
    order = tour_order(q, start_q)
    P, q = P[order], q[order]
    return PoseSet(P=P, q=q, singularity_distance=singularity_distance(nominal, P))


def tour_order(q: np.ndarray, start_q: np.ndarray | None = None) -> np.ndarray:
    """Greedy nearest-neighbour visiting order (max-norm in joint space); indices, shape (n,)."""
    q = np.asarray(q, dtype=float)
    n = len(q)
    current = np.zeros(3) if start_q is None else np.asarray(start_q, dtype=float)
    left = np.ones(n, dtype=bool)
    order = np.empty(n, dtype=int)
    for j in range(n):
        dist = np.max(np.abs(q - current), axis=1)
        dist[~left] = np.inf
        nxt = int(np.argmin(dist))
        order[j] = nxt
        left[nxt] = False
        current = q[nxt]
    return order
