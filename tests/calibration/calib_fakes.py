"""Shared helpers of the calibration tests: cached pose sets and a fake robot.

The fake robot implements :class:`delta.interfaces.RobotInterface` with a
perfect servo (the arms follow the commanded ramp exactly) and blank images;
its companion :class:`FakeMeasure` plays the vision: it knows the fake's true
pose and returns the ball centre in the camera frame with Gaussian noise, or
raises the vision's ``BallNotVisibleError`` where the ball is out of view.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from calibration.poses import DEFAULT_BALL, ball_visible, select_poses
from controller.vision import BallNotVisibleError
from delta import DeltaParams
from delta.camera import CAMERA_PERIOD, Camera, CameraMount
from delta.interfaces import Frame, ResolverReading, Window
from delta.kinematics import fk, ik


@lru_cache(maxsize=8)
def pose_set(n: int, seed: int):
    """n calibration poses for the nominal robot and the default camera/ball (cached)."""
    return select_poses(DeltaParams.nominal(), np.random.default_rng(seed), n,
                        camera=Camera.default(), mount=CameraMount())


class FakeRobot:
    """A RobotInterface with a perfect servo; ``truth`` and ``true_mount`` are for the fakes only."""

    def __init__(self, truth: DeltaParams, *, true_mount: CameraMount | None = None,
                 ball=DEFAULT_BALL, start_P=(0.0, 0.0, 1.3)) -> None:
        self.camera = Camera.default()
        self.mount = CameraMount()
        self.frame_period = CAMERA_PERIOD
        self.truth = truth
        self.true_mount = true_mount or CameraMount(offset=[0.0004, -0.0003, 0.0605])
        self.ball = np.asarray(ball, float)
        self.t = 0.0
        self.index = 0
        self._q = ik(truth, np.asarray(start_P, float))
        self._cmd = (self._q.copy(), np.zeros(3), 0.0)
        self.frames = 0

    @property
    def q(self) -> np.ndarray:
        q, qd, t0 = self._cmd
        return q + qd * (self.t - t0)

    def read_resolvers(self) -> ResolverReading:
        return ResolverReading(self.t, self.q.copy())

    def command_joints(self, q_ref, qd_ref=None) -> None:
        qd = np.zeros(3) if qd_ref is None else np.asarray(qd_ref, float)
        self._cmd = (np.asarray(q_ref, float).copy(), qd, self.t)

    def next_frame(self, window: Window | None = None) -> Frame:
        window = window or Window.full(self.camera)
        self.t += self.frame_period
        self.index += 1
        self.frames += 1
        return Frame(self.t, np.zeros((window.height, window.width), np.uint8), window, self.q.copy(),
                     self.index)

    def ball_in_camera(self) -> np.ndarray:
        return self.true_mount.camera_from_robot(fk(self.truth, self.q), self.ball)


class FakeMeasure:
    """Vision stand-in: the true ball centre + noise (m, per axis), or BallNotVisibleError."""

    def __init__(self, robot: FakeRobot, rng: np.random.Generator, sigma=(2e-5, 2e-5, 1e-4)) -> None:
        self.robot = robot
        self.rng = rng
        self.sigma = np.asarray(sigma, float)

    def __call__(self, frame: Frame):
        r = self.robot
        P = fk(r.truth, frame.q)
        if not ball_visible(r.camera, r.true_mount, P[None], r.ball, margin_px=0.0)[0]:
            raise BallNotVisibleError("no ball in the image")
        c = r.true_mount.camera_from_robot(P, r.ball)
        return c + self.rng.normal(size=3) * self.sigma, 30.0
