"""Capture through RobotInterface (a fake robot and a fake vision), skipping bad poses."""

import numpy as np
import pytest
from calib_fakes import FakeMeasure, FakeRobot, pose_set

from calibration import model
from calibration.capture import CaptureSettings, capture, merge
from calibration.errors import BallNotVisibleError
from calibration.solver import solve
from controller.vision import BallNotVisibleError as VisionBallNotVisible
from delta import DeltaParams
from delta.interfaces import RobotInterface
from delta.kinematics import fk, ik


def test_capture_stores_raw_data_and_recovers_the_robot():
    truth = DeltaParams.table1()
    robot = FakeRobot(truth)
    assert isinstance(robot, RobotInterface)
    q = pose_set(60, 2).q[:30]
    data = capture(robot, q, CaptureSettings(n_images=20),
                   measure=FakeMeasure(robot, np.random.default_rng(0)))
    assert data.n_poses == 30 and not data.skipped
    assert np.all(data.n_images == 20)
    # Raw resolver readings of a perfect servo are the targets themselves.
    np.testing.assert_allclose(data.q, q, atol=1e-12)
    # Per-frame spread is measured (sigma 0.02 / 0.1 mm on x, y / z), within sampling error.
    sd = np.sqrt(np.median(np.einsum("kii->ki", data.c_cov), axis=0))
    np.testing.assert_allclose(sd, [2e-5, 2e-5, 1e-4], rtol=0.2)
    res = solve(data, DeltaParams.nominal())
    z = (res.U - model.pack(truth, fk(truth, q[0]))) / res.std_errors
    assert np.max(np.abs(z)) < 4.5, z


def test_invisible_pose_is_skipped_and_reported():
    truth = DeltaParams.table1()
    robot = FakeRobot(truth)
    q = pose_set(60, 2).q[:8].copy()
    # Pose 3: far to the side, the ball is out of view.
    q[3] = ik(DeltaParams.nominal(), np.array([0.5, 0.0, 1.1]))
    data = capture(robot, q, CaptureSettings(n_images=5),
                   measure=FakeMeasure(robot, np.random.default_rng(1)), index_offset=100)
    assert data.n_poses == 7
    assert [s.index for s in data.skipped] == [103]
    assert "not visible" in data.skipped[0].reason
    assert data.meta["targets"] == [100, 101, 102, 104, 105, 106, 107]


def test_no_visible_pose_at_all_raises():
    robot = FakeRobot(DeltaParams.table1(), ball=[0.0, 0.0, 5.0])
    with pytest.raises(BallNotVisibleError, match="could not be measured at any of the 3 poses"):
        capture(robot, pose_set(60, 2).q[:3], CaptureSettings(n_images=3),
                measure=FakeMeasure(robot, np.random.default_rng(1)))


def test_moves_are_smooth_and_merge_keeps_the_first_reference():
    truth = DeltaParams.table1()
    q = pose_set(60, 2).q
    parts = []
    for j, chunk in enumerate((q[:6], q[6:12])):
        robot = FakeRobot(truth)
        parts.append(capture(robot, chunk, CaptureSettings(n_images=4, max_joint_speed=2.0),
                             measure=FakeMeasure(robot, np.random.default_rng(j)), index_offset=6 * j))
        stats = parts[-1].meta["stats"]
        assert stats["frames_measuring"] == 6 * 4 and stats["frames_moving"] > 6
    merged = merge(parts)
    assert merged.n_poses == 12 and merged.reference == 0
    np.testing.assert_allclose(merged.increments()[6:], -(parts[1].c - parts[0].c[0]), atol=1e-15)


def test_a_part_without_visible_poses_merges_into_skips():
    truth = DeltaParams.table1()
    q = pose_set(60, 2).q[:4]
    good_robot = FakeRobot(truth)
    good = capture(good_robot, q, CaptureSettings(n_images=3),
                   measure=FakeMeasure(good_robot, np.random.default_rng(0)))
    blind_robot = FakeRobot(truth, ball=[0.0, 0.0, 5.0])
    blind = capture(blind_robot, q, CaptureSettings(n_images=3), index_offset=4, allow_empty=True,
                    measure=FakeMeasure(blind_robot, np.random.default_rng(0)))
    assert blind.n_poses == 0 and len(blind.skipped) == 4
    merged = merge([blind, good])
    assert merged.n_poses == 4 and [s.index for s in merged.skipped] == [4, 5, 6, 7]
    with pytest.raises(BallNotVisibleError, match="could not be measured at any pose"):
        merge([blind])


class _StillMeasure(FakeMeasure):
    """A fake vision that measures a still pose's frames together, like the real one."""

    def __init__(self, robot, rng, drop=(), fail=False):
        super().__init__(robot, rng)
        self.drop, self.fail, self.batches = set(drop), fail, []

    def many(self, frames):
        self.batches.append(len(frames))
        if self.fail:
            raise VisionBallNotVisible("no ball in view: uniform image")
        return [None if j in self.drop else self(f)[0] for j, f in enumerate(frames)]


def test_still_pose_frames_are_measured_together_and_rejections_counted():
    truth = DeltaParams.table1()
    robot = FakeRobot(truth)
    measure = _StillMeasure(robot, np.random.default_rng(3), drop=(2, 5))
    data = capture(robot, pose_set(60, 2).q[:3], CaptureSettings(n_images=10), measure=measure)
    # One full frame alone, the other 9 of each pose in one batch; 2 of them
    # rejected (and perhaps one more by the 5-robust-sigma test on 8 samples).
    assert measure.batches == [9, 9, 9]
    rejected = np.array(data.meta["frames_rejected"])
    assert np.all(rejected >= 2) and np.all(data.n_images + rejected == 10)


def test_a_window_without_a_measurable_ball_skips_the_pose_with_the_reason():
    truth = DeltaParams.table1()
    robot = FakeRobot(truth)
    q = pose_set(60, 2).q[:2]
    data = capture(robot, q, CaptureSettings(n_images=6), allow_empty=True,
                   measure=_StillMeasure(robot, np.random.default_rng(4), fail=True))
    assert data.n_poses == 0 and len(data.skipped) == 2
    assert "not measurable in the" in data.skipped[0].reason and "uniform image" in data.skipped[0].reason


def test_a_many_that_loses_frames_is_a_bug_not_a_rejection():
    robot = FakeRobot(DeltaParams.table1())
    measure = _StillMeasure(robot, np.random.default_rng(5))
    measure.many = lambda frames: [None] * (len(frames) - 1)
    with pytest.raises(ValueError, match="returned 4 results for 5 frames"):
        capture(robot, pose_set(60, 2).q[:1], CaptureSettings(n_images=6), measure=measure)
