"""Self-checks of the simulator against the analytic model (``robotenis check-sim``).

Each check builds its own :class:`~sim.world.World` for the robot under test
and returns plain numbers (SI units) in a dict:

* :func:`fk_static` — the platform at rest at >= 50 workspace poses versus
  ``delta.kinematics.fk`` at the resolver readings, and the platform tilt;
* :func:`fk_moving` — the same sampled every frame during fast moves (a
  2 m/s circle and minimum-jerk point-to-point moves peaking at 2 m/s);
* :func:`fast_move` — a 1 m straight move peaking at 6 m/s and 58 m/s^2 (the
  real robot's figures), to show the drives can do it;
* :func:`ball_silhouette` — the rendered ball versus the analytic distorted
  silhouette of the true sphere, across the field of view and depth, in
  full-frame and window modes (sim-camera's :mod:`sim.render_check`), and
  :func:`ball_render`, an independent cross-check against the ray-cast
  renderer :mod:`sim.exact_render` (keys ``ball_raycast_*``).

"Tilt" is the platform's total rotation angle (its orientation should stay
the identity: the parallelogram forearms forbid rotation).

The moves are driven the way a controller would: per frame, the joint ramp
``q_ref + qd_ref (t - t_now)`` that reaches the IK of the path point at the
next exposure with the path's joint velocity.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from delta.camera import CAMERA_PERIOD, sphere_ellipse
from delta.interfaces import Window
from delta.kinematics import fk, ik, jacobian
from delta.params import DeltaParams
from delta.workspace import sample_workspace
from sim.exact_render import ball_coverage
from sim.render import InHandCamera
from sim.render_check import check_rendering
from sim.tiny_render import CameraPose
from sim.world import World, WorldConfig

#: The simulator's acceptance thresholds (SI): check-sim exits 1 when one is exceeded.
THRESHOLDS = {
    "fk_error_static_max_m": 0.02e-3,
    "fk_error_moving_max_m": 0.1e-3,
    "tilt_static_max_deg": 0.01,
    "tilt_moving_max_deg": 0.05,
    "ball_centre_error_max_px": 0.1,
    "ball_radius_error_max_rel": 5e-4,
    # The independent cross-check against the ray-cast renderer, same limits.
    "ball_raycast_centre_error_max_px": 0.1,
    "ball_raycast_radius_error_max_rel": 5e-4,
}

#: Where the moves happen: a horizontal slab in the middle of the workspace (m).
_MOVE_Z = 0.95
#: Static poses are drawn at least this far (m) from any singularity.
_STATIC_MARGIN = 0.05


def tilt_deg(R: np.ndarray) -> float:
    """Rotation angle (deg) of a rotation matrix, accurate near zero (via its skew part)."""
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    return math.degrees(math.atan2(float(np.linalg.norm(skew)), (np.trace(R) - 1) / 2))


Path = Callable[[float], tuple[np.ndarray, np.ndarray]]


def _min_jerk(a: np.ndarray, b: np.ndarray, duration: float) -> Path:
    """Minimum-jerk straight move a -> b (m) in ``duration`` s: position and velocity at t."""
    d = b - a

    def path(t: float) -> tuple[np.ndarray, np.ndarray]:
        s = min(max(t / duration, 0.0), 1.0)
        pos = 10 * s**3 - 15 * s**4 + 6 * s**5
        vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
        return a + pos * d, vel * d

    return path


def _circle(centre: np.ndarray, radius: float, speed: float, ramp: float, duration: float) -> Path:
    """A horizontal circle from centre + (radius, 0, 0) for ``duration`` s.

    The speed ramps linearly up over the first ``ramp`` s and down over the
    last, so the path starts and ends at rest (no velocity jump).
    """
    w = speed / radius
    cruise = duration - 2 * ramp

    def path(t: float) -> tuple[np.ndarray, np.ndarray]:
        t = min(max(t, 0.0), duration)
        if t < ramp:
            phase, rate = 0.5 * w * t * t / ramp, w * t / ramp
        elif t < ramp + cruise:
            phase, rate = w * (t - 0.5 * ramp), w
        else:
            left = duration - t
            phase, rate = w * (cruise + ramp) - 0.5 * w * left * left / ramp, w * left / ramp
        c, s = math.cos(phase), math.sin(phase)
        return centre + radius * np.array([c, s, 0.0]), radius * rate * np.array([-s, c, 0.0])

    return path


def follow(world: World, path: Path, duration: float, on_frame=None) -> None:
    """Drive the platform along ``path`` (t from 0 at the call) for ``duration`` s.

    ``on_frame(world, P_planned)`` is called after every frame.
    """
    params = world.truth.params
    t_start = world.t
    for _ in range(round(duration / CAMERA_PERIOD)):
        t_next = world.t + CAMERA_PERIOD - t_start
        P, V = path(t_next)
        q = ik(params, P)
        qd = np.linalg.solve(jacobian(params, q), V)
        world.robot.command_joints(q - qd * CAMERA_PERIOD, qd)
        world.robot.next_frame()
        if on_frame is not None:
            on_frame(world, P)


class _Recorder:
    """Worst FK error (m), tilt (deg), tracking error (m), speed and acceleration seen."""

    def __init__(self) -> None:
        self.fk = self.tilt = self.track = self.speed = self.accel = self.torque = 0.0
        self._v_prev: np.ndarray | None = None

    def __call__(self, world: World, planned: np.ndarray) -> None:
        P = world.truth.platform_position()
        q = world.robot.read_resolvers().q
        self.fk = max(self.fk, float(np.linalg.norm(P - fk(world.truth.params, q))))
        self.tilt = max(self.tilt, tilt_deg(world.truth.platform_rotation()))
        self.track = max(self.track, float(np.linalg.norm(P - planned)))
        v = world.truth.platform_velocity()
        self.speed = max(self.speed, float(np.linalg.norm(v)))
        if self._v_prev is not None:
            self.accel = max(self.accel, float(np.linalg.norm(v - self._v_prev)) / CAMERA_PERIOD)
        self._v_prev = v
        self.torque = max(self.torque, float(np.max(np.abs(world.mechanism.motor_torques()))))


def _world(params: DeltaParams, home: np.ndarray) -> World:
    return World(WorldConfig(params=params, render=False, home=tuple(float(v) for v in home)))


def fk_static(params: DeltaParams, rng: np.random.Generator, n_poses: int = 50,
              settle: float = 0.1) -> dict:
    """Platform at rest at ``n_poses`` random workspace poses vs FK at the resolver readings.

    Each pose is reached by a minimum-jerk move (peak 2 m/s) from the previous
    one, then held ``settle`` s under gravity before measuring.
    """
    poses = sample_workspace(params, rng, n_poses, distance_range=(_STATIC_MARGIN, np.inf),
                             box=np.array([[-0.5, 0.5], [-0.5, 0.5], [0.7, 1.2]]))
    errors, tilts = [], []
    home = poses[0]
    with _world(params, home) as world:
        for a, b in zip(np.vstack([home, poses[:-1]]), poses, strict=True):
            dist = float(np.linalg.norm(b - a))
            move = max(0.1, 1.875 * dist / 2.0)  # minimum jerk peaking at 2 m/s
            follow(world, _min_jerk(a, b, move), move + settle)
            P = world.truth.platform_position()
            errors.append(float(np.linalg.norm(P - fk(params, world.robot.read_resolvers().q))))
            tilts.append(tilt_deg(world.truth.platform_rotation()))
    return {
        "n_poses_static": len(errors),
        "fk_error_static_max_m": max(errors),
        "fk_error_static_median_m": float(np.median(errors)),
        "tilt_static_max_deg": max(tilts),
    }


def fk_moving(params: DeltaParams, rng: np.random.Generator, speed: float = 2.0,
              n_moves: int = 10) -> dict:
    """FK error and tilt every frame during a ``speed`` m/s circle and point-to-point moves."""
    rec = _Recorder()
    centre = np.array([0.0, 0.0, _MOVE_Z])
    radius = 0.25
    with _world(params, centre + [radius, 0.0, 0.0]) as world:
        circle = _circle(centre, radius, speed, ramp=0.5, duration=2.5)
        follow(world, circle, 2.5, rec)
        a = circle(2.5)[0]
        follow(world, _min_jerk(a, centre, 0.5), 0.5, rec)
        targets = sample_workspace(params, rng, n_moves, distance_range=(_STATIC_MARGIN, np.inf),
                                   box=np.array([[-0.4, 0.4], [-0.4, 0.4], [0.8, 1.1]]))
        a = centre
        for b in targets:
            # Minimum jerk peaks at 1.875 D / T: choose T for the requested peak speed.
            duration = 1.875 * float(np.linalg.norm(b - a)) / speed
            follow(world, _min_jerk(a, b, duration), duration + 2 * CAMERA_PERIOD, rec)
            a = b
    return {
        "fk_error_moving_max_m": rec.fk,
        "tilt_moving_max_deg": rec.tilt,
        "moving_speed_max_mps": rec.speed,
        "moving_tracking_error_max_m": rec.track,
    }


def fast_move(params: DeltaParams, speed: float = 6.0, accel: float = 58.0) -> dict:
    """A straight minimum-jerk move peaking at ``speed`` m/s and ``accel`` m/s^2, out and back.

    Minimum jerk over distance D in time T peaks at 1.875 D/T and
    5.7735 D/T^2; both are met with D = 5.7735 (1.875)^-2 speed^2 / accel.
    """
    D = 5.7735 * speed**2 / (1.875**2 * accel)
    T = 1.875 * D / speed
    a = np.array([-D / 2, 0.0, _MOVE_Z])
    b = np.array([D / 2, 0.0, _MOVE_Z])
    rec = _Recorder()
    with _world(params, a) as world:
        follow(world, _min_jerk(a, b, T), T + 0.05, rec)
        follow(world, _min_jerk(b, a, T), T + 0.05, rec)
    return {
        "fast_move_distance_m": D,
        "fast_speed_max_mps": rec.speed,
        "fast_accel_max_mps2": rec.accel,
        "fast_fk_error_max_m": rec.fk,
        "fast_tilt_max_deg": rec.tilt,
        "fast_tracking_error_max_m": rec.track,
        "fast_torque_max_nm": rec.torque,
    }


def _moments(coverage: np.ndarray, u0: int, v0: int) -> tuple[np.ndarray, float]:
    """Centroid (full-image px) and equivalent radius sqrt(area / pi) (px) of a coverage map."""
    v, u = np.mgrid[0:coverage.shape[0], 0:coverage.shape[1]]
    area = float(coverage.sum())
    centre = np.array([(coverage * u).sum() + u0 * area, (coverage * v).sum() + v0 * area]) / area
    return centre, math.sqrt(area / math.pi)


def ball_render(config: WorldConfig | None = None, depths=(0.3, 0.5, 0.8),
                field=(0.0, 0.5, 0.85), window_size: int = 128) -> dict:
    """The rendered ball vs the exact silhouette of the true sphere, across the field of view.

    The camera looks straight down; the ball is placed at each depth (m) and
    at fractions ``field`` of the half-diagonal of the image. The noiseless
    coverage rendered by :class:`sim.render.InHandCamera` (full frame and a
    ``window_size`` window around the ball) is compared with
    :func:`sim.exact_render.ball_coverage` (ray-cast, supersampled): centroid
    offset (px) and equivalent radius ``sqrt(area / pi)`` relative error.
    """
    config = config or WorldConfig()
    cam = config.camera
    renderer = InHandCamera(cam, noise_sigma=0.0)
    try:
        ball = renderer.add_ball(config.ball_radius)
        pose = CameraPose(np.eye(3), np.zeros(3))
        worst = {"full": [0.0, 0.0], "window": [0.0, 0.0]}
        n = 0
        for depth in depths:
            for frac in field:
                for ang in (0.0, 2.3) if frac > 0 else (0.0,):
                    # Aim at a distorted pixel, then place the ball on that ray.
                    u = cam.cx + frac * cam.cx * math.cos(ang)
                    v = cam.cy + frac * cam.cy * math.sin(ang)
                    ray = cam.rays(np.array([u, v]))
                    c = ray / ray[2] * depth
                    e = sphere_ellipse(cam, c, config.ball_radius)
                    if e.center[0] - e.semi_major < 2 or e.center[0] + e.semi_major > cam.width - 3:
                        continue
                    if e.center[1] - e.semi_major < 2 or e.center[1] + e.semi_major > cam.height - 3:
                        continue
                    ball.move(c)
                    n += 1
                    for mode in ("full", "window"):
                        win = (Window.full(cam) if mode == "full"
                               else Window.around(cam, u, v, window_size))
                        got = renderer.render_coverage(pose, win)
                        exact = ball_coverage(cam, c, config.ball_radius, win)
                        cg, rg = _moments(got, win.u0, win.v0)
                        ce, re_ = _moments(exact, win.u0, win.v0)
                        worst[mode][0] = max(worst[mode][0], float(np.linalg.norm(cg - ce)))
                        worst[mode][1] = max(worst[mode][1], abs(rg / re_ - 1))
    finally:
        renderer.close()
    return {
        "n_ball_positions": n,
        "ball_centre_error_max_px": max(worst["full"][0], worst["window"][0]),
        "ball_radius_error_max_rel": max(worst["full"][1], worst["window"][1]),
        "ball_centre_error_full_max_px": worst["full"][0],
        "ball_radius_error_full_max_rel": worst["full"][1],
        "ball_centre_error_window_max_px": worst["window"][0],
        "ball_radius_error_window_max_rel": worst["window"][1],
    }


def ball_silhouette(config: WorldConfig, rng: np.random.Generator) -> dict:
    """The camera engineer's check (:func:`sim.render_check.check_rendering`), flattened.

    Rendered images' coverage moments vs the analytic distorted silhouette's
    polygon moments, over a 9-point field grid x 4 depths + random poses, both
    render modes; the issue's two keys are the worst over both modes.
    """
    raw = check_rendering(config.camera, rng, radius=config.ball_radius)
    out = {k: v for k, v in raw.items() if not isinstance(v, dict) and k != "method"}
    out["n_ball_poses"] = out.pop("n_poses")
    for mode in ("full", "window"):
        for key, value in raw[mode].items():
            out[key.replace("_max", f"_{mode}_max").replace("_rms", f"_{mode}_rms")
                .replace("_mean", f"_{mode}_mean")] = value
    return out


def run_all(params: DeltaParams, rng: np.random.Generator, *, n_poses: int = 50,
            ball: bool = True) -> dict:
    """Every check; the dict holds the figures and ``violations`` (keys over :data:`THRESHOLDS`)."""
    result = {}
    result.update(fk_static(params, rng, n_poses))
    result.update(fk_moving(params, rng))
    result.update(fast_move(params))
    if ball:
        result.update(ball_silhouette(WorldConfig(params=params), rng))
        raycast = ball_render(WorldConfig(params=params))
        result.update({k.replace("ball_", "ball_raycast_", 1): v for k, v in raycast.items()})
    result["thresholds"] = dict(THRESHOLDS)
    result["violations"] = sorted(k for k, limit in THRESHOLDS.items()
                                  if k in result and not result[k] <= limit)
    return result
