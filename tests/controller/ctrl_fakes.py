"""A small ideal robot behind RobotInterface, for controller tests without the simulator.

Kinematics are exact (``fk`` of the *true* parameters), the inner joint loop
follows the commanded ramp through a first-order lag, and the "vision" is a
function that reads the truth and adds Gaussian noise with the anisotropic
covariance of :class:`controller.estimator.MeasurementNoise`. Frames carry a
1x1 dummy image; the fake measurement ignores it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controller.estimator import MeasurementNoise
from delta.camera import BALL_RADIUS, Camera, CameraMount
from delta.errors import RobotenisError
from delta.interfaces import Frame, ResolverReading, Window
from delta.kinematics import fk, ik
from delta.params import DeltaParams


class FakeBallNotFound(RobotenisError):
    """The fake vision saw no ball."""


@dataclass
class FakeMeasurement:
    position: np.ndarray
    ok: bool = True


def static_ball(p: np.ndarray) -> Callable[[float], tuple[np.ndarray, np.ndarray]]:
    p = np.asarray(p, dtype=float)
    return lambda t: (p.copy(), np.zeros(3))


def circle_ball(centre, radius: float, speed: float) -> Callable[[float], tuple[np.ndarray, np.ndarray]]:
    """A horizontal circle (robot frame, z down) at ``speed`` m/s."""
    c = np.asarray(centre, dtype=float)
    w = speed / radius

    def f(t: float):
        p = c + radius * np.array([np.cos(w * t), np.sin(w * t), 0.0])
        v = speed * np.array([-np.sin(w * t), np.cos(w * t), 0.0])
        return p, v

    return f


class IdealRobot:
    """An ideal Delta with one camera in hand; the truth is public for scoring.

    Parameters
    ----------
    true_params : DeltaParams
        The robot as built.
    ball : callable
        ``ball(t) -> (position, velocity)`` in the robot frame (m, m/s).
    rng : numpy.random.Generator
        Measurement noise.
    true_offset : array (3,), optional
        The camera's as-built offset (default: the design offset + 1 mm in x).
    tau : float
        Time constant (s) of the inner joint loops.
    hidden : callable, optional
        ``hidden(t) -> bool``: the ball is not seen at exposure time t.
    """

    def __init__(self, true_params: DeltaParams, ball, rng: np.random.Generator, *,
                 true_offset=None, tau: float = 0.002, hidden=None,
                 noise: MeasurementNoise | None = None, start_P=None) -> None:
        self.camera = Camera.default()
        self.mount = CameraMount()
        self.frame_period = 1.0 / 120.0
        self.true_params = true_params
        self.true_offset = (np.asarray(true_offset, dtype=float) if true_offset is not None
                            else self.mount.offset + np.array([0.001, 0.0, 0.0]))
        self.ball = ball
        self.rng = rng
        self.tau = tau
        self.hidden = hidden or (lambda t: False)
        self.noise = noise or MeasurementNoise()
        self.t = 0.0
        start_P = np.array([0.0, 0.0, 0.8]) if start_P is None else np.asarray(start_P, dtype=float)
        self.q = ik(true_params, start_P)
        self._cmd = (0.0, self.q.copy(), np.zeros(3))
        self.index = -1
        self.log_t: list[float] = []
        self.log_P: list[np.ndarray] = []
        self.log_ball: list[np.ndarray] = []
        self.log_ball_v: list[np.ndarray] = []

    # ------------------------------------------------------ RobotInterface
    def read_resolvers(self) -> ResolverReading:
        return ResolverReading(self.t, self.q.copy())

    def command_joints(self, q_ref, qd_ref=None) -> None:
        qd = np.zeros(3) if qd_ref is None else np.asarray(qd_ref, dtype=float)
        self._cmd = (self.t, np.asarray(q_ref, dtype=float).copy(), qd)

    def next_frame(self, window: Window | None = None) -> Frame:
        dt = 5e-4
        n = round(self.frame_period / dt)
        for _ in range(n):
            t0, q_ref, qd_ref = self._cmd
            self.t += dt
            target = q_ref + qd_ref * (self.t - t0)
            self.q = self.q + (target - self.q) * (1 - np.exp(-dt / self.tau))
        self.index += 1
        self.t = (self.index + 1) * self.frame_period  # no rounding drift
        P = fk(self.true_params, self.q)
        pb, vb = self.ball(self.t)
        self.log_t.append(self.t)
        self.log_P.append(P)
        self.log_ball.append(pb)
        self.log_ball_v.append(vb)
        self._c_true = self.mount.R_robot_cam.T @ (pb - P - self.true_offset)
        return Frame(self.t, np.zeros((1, 1), np.uint8), window or Window.full(self.camera),
                     self.q.copy(), self.index)

    # ------------------------------------------------------ fake vision
    def measure(self, image, camera, radius, method="exact", roi=None) -> FakeMeasurement:
        c = self._c_true
        if self.hidden(self.t) or c[2] <= 0.05:
            raise FakeBallNotFound("no ball in this frame")
        uv = camera.project(c)
        if not (0 <= uv[0] < camera.width and 0 <= uv[1] < camera.height):
            raise FakeBallNotFound("ball outside the image")
        cov = self.noise.covariance_cam(c, camera.fx, radius)
        return FakeMeasurement(self.rng.multivariate_normal(c, cov))

    # ------------------------------------------------------ truth
    def true_error(self, distance: float) -> np.ndarray:
        """True ball-relative-to-camera minus (0, 0, distance), per logged frame, (N, 3)."""
        P = np.array(self.log_P)
        b = np.array(self.log_ball)
        c = (b - P - self.true_offset) @ self.mount.R_robot_cam
        return c - np.array([0.0, 0.0, distance])


BALL_R = BALL_RADIUS
