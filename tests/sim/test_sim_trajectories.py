"""Ball trajectories: built-in families, CSV files, reachability."""

from __future__ import annotations

import numpy as np
import pytest

from delta import DeltaParams
from delta.camera import CameraMount
from sim import trajectories as tr
from sim.errors import TrajectoryError, UnreachableTrajectoryError

OFFSET = CameraMount().offset


def _builtins():
    return [tr.builtin(name, rng=np.random.default_rng(3)) for name in tr.BUILTINS]


@pytest.mark.parametrize("traj", _builtins(), ids=tr.BUILTINS)
def test_builtins_are_slow_smooth_and_trackable(traj):
    assert tr.max_speed(traj) < tr.DEFAULT_MAX_SPEED
    # Velocity is the derivative of position: central differences with h = 1e-5 s
    # are exact to ~h^2 |x'''| ~ 1e-8 m/s, far below the 1e-6 m/s tolerance.
    # (Avoid the ping-pong bounce instants, where velocity jumps.)
    t = np.array([0.13, 1.37, 7.71])
    h = 1e-5
    fd = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
    np.testing.assert_allclose(traj.velocity(t), fd, atol=1e-6)
    tr.check_trackable(DeltaParams.table1(), traj, OFFSET)


def test_smooth_random_is_seeded():
    a = tr.smooth_random(np.random.default_rng(7))
    b = tr.smooth_random(np.random.default_rng(7))
    c = tr.smooth_random(np.random.default_rng(8))
    t = np.linspace(0, 60, 101)
    np.testing.assert_array_equal(a.position(t), b.position(t))
    assert np.max(np.abs(a.position(t) - c.position(t))) > 1e-3


def test_positions_outside_the_duration_rest_at_the_ends():
    traj = tr.line(duration=2.0)
    np.testing.assert_array_equal(traj.position(5.0), traj.position(2.0))
    np.testing.assert_array_equal(traj.velocity(-1.0), np.zeros(3))


def test_unknown_builtin_lists_the_choices():
    with pytest.raises(TrajectoryError, match="choose one of"):
        tr.builtin("spiral")


def _write(tmp_path, text):
    path = tmp_path / "traj.csv"
    path.write_text(text)
    return path


GOOD = "t,x,y,z\n1.0,0,0,1.4\n1.5,0.1,0,1.4\n2.0,0.1,0.1,1.45\n2.5,0,0.1,1.4\n3.0,0,0,1.4\n"


def test_csv_interpolates_through_its_points(tmp_path):
    traj = tr.from_csv(_write(tmp_path, GOOD))
    # Time is relative to the first row (1.0 s in the file).
    assert traj.duration == pytest.approx(2.0)
    np.testing.assert_allclose(traj.position(1.0), [0.1, 0.1, 1.45], atol=1e-12)
    assert 0 < tr.max_speed(traj) < 1.0


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("t,x,y\n0,0,0\n1,0,0\n2,0,0\n3,0,0\n", r"missing column\(s\) \['z'\]"),
        ("t,x,y,z\n0,0,0,1\n1,0,0,1\n1,0,0,1\n3,0,0,1\n", r"row 4, column 't'.*does not increase"),
        ("t,x,y,z\n0,0,0,1\n1,nan,0,1\n2,0,0,1\n3,0,0,1\n", r"row 3, column 'x'.*not finite"),
        ("t,x,y,z\n0,0,0,1\n1,0,abc,1\n2,0,0,1\n3,0,0,1\n", r"row 3, column 'y'.*not a number"),
        ("t,x,y,z\n0,0,0,1\n1,0,0,1\n", r"2 data row\(s\); .* at least 4"),
        ("t,x,y,z\n0,0,0,1\n1,0,0\n2,0,0,1\n3,0,0,1\n", r"row 3, column 'z'.*not a number"),
    ],
    ids=["missing-column", "non-monotonic", "nan", "not-number", "too-few-rows", "short-row"],
)
def test_csv_errors_name_row_and_column(tmp_path, text, match):
    with pytest.raises(TrajectoryError, match=match):
        tr.from_csv(_write(tmp_path, text))


def test_missing_csv_file_is_reported(tmp_path):
    with pytest.raises(TrajectoryError, match="cannot read trajectory file"):
        tr.from_csv(tmp_path / "nope.csv")


def test_unreachable_trajectory_names_time_and_point():
    # A line that swings 1.5 m sideways leaves the ~0.75 m-radius workspace.
    traj = tr.line(amplitude=1.5, period=20.0, duration=10.0)
    with pytest.raises(UnreachableTrajectoryError, match=r"not trackable at t = \d+\.\d+ s") as info:
        tr.check_trackable(DeltaParams.table1(), traj, OFFSET)
    err = info.value
    assert 0 < err.t < 5.0
    assert len(err.point) == 3
    # The reported time is the first unreachable one: just before it, the point is fine.
    tr.check_trackable(DeltaParams.table1(), tr.line(amplitude=1.5, period=20.0,
                                                     duration=err.t - 0.02), OFFSET)
