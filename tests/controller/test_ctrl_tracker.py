"""The tracking loop on an ideal fake robot (no simulator): convergence, limits, lost ball."""

import numpy as np
import pytest
from ctrl_fakes import IdealRobot, circle_ball, static_ball

from controller.errors import ControllerSettingsError
from controller.servo import MAX_ACCEL, MAX_SPEED
from controller.tracker import TrackerSettings, VisualTracker
from delta import DeltaParams

TRUTH = DeltaParams.table1()
T = 1.0 / 120.0
START = np.array([0.0, 0.0, 0.85])
# The camera (design offset 0.06 m below P) looks down; desired depth 0.5 m.
BALL_ON_AXIS = START + np.array([0.0, 0.0, 0.56])


def _run(ball, n, params=TRUTH, seed=0, settings=None, **robot_kw):
    robot = IdealRobot(TRUTH, ball, np.random.default_rng(seed), start_P=START, **robot_kw)
    tracker = VisualTracker(robot, params, settings or TrackerSettings(), measure=robot.measure)
    steps = tracker.run(n)
    return robot, tracker, steps


def test_converges_on_a_static_ball_from_an_offset():
    ball = BALL_ON_AXIS + np.array([0.04, -0.03, 0.06])  # 5 cm off-axis, 6 cm too far
    robot, tracker, _ = _run(static_ball(ball), 180)  # 1.5 s
    e = np.linalg.norm(robot.true_error(0.5), axis=1)
    assert e[0] > 0.07
    # lambda = 20 /s: the error decays by e^-1 every 50 ms, so after 1 s only
    # what the filter passes of the measurement noise remains (0.11 mm per
    # frame along the ray at 0.5 m; ~0.15 mm RMS seen), and no bias.
    tail = robot.true_error(0.5)[-60:]
    assert np.sqrt(np.mean(np.sum(tail**2, axis=1))) < 3e-4
    assert np.linalg.norm(tail.mean(axis=0)) < 1e-4
    assert tracker.lost_frames == 0
    # first-order decay: monotone while the error is well above the noise
    # (frames 0-20, down to ~1 mm), no overshoot
    assert np.all(np.diff(e[:20]) < 1e-4)


def test_saturations_are_respected():
    """A high gain on a far-off ball asks for more than 6 m/s and 58 m/s^2: both limits hold."""
    ball = BALL_ON_AXIS + np.array([0.15, 0.10, 0.15])
    settings = TrackerSettings(gain=200.0)
    _, _, steps = _run(static_ball(ball), 90, settings=settings)
    v = np.array([s.v_cmd for s in steps])
    assert any(s.saturated for s in steps)
    assert np.max(np.linalg.norm(v, axis=1)) <= MAX_SPEED + 1e-9
    dv = np.diff(np.vstack([np.zeros(3), v]), axis=0)
    assert np.max(np.linalg.norm(dv, axis=1)) <= MAX_ACCEL * T + 1e-9


def test_lost_ball_coasts_then_stops_and_holds():
    hidden_from = 0.5
    settings = TrackerSettings(max_coast=0.2)
    robot, tracker, steps = _run(circle_ball(BALL_ON_AXIS, 0.1, 0.5), 150, settings=settings,
                                 hidden=lambda t: t >= hidden_from)
    t = np.array([s.t for s in steps])
    coasting = np.array([s.coasting for s in steps])
    stopped = np.array([s.stopped for s in steps])
    assert not np.any(stopped[t < hidden_from])
    # coasts for at most max_coast after the last measurement, then stops
    assert np.all(coasting[(t >= hidden_from) & (t < hidden_from + 0.2 - T)])
    assert np.all(stopped[t > hidden_from + 0.2 + T])
    assert tracker.lost_frames == np.sum(t >= hidden_from)
    # decelerates within the limit, then holds still
    v = np.array([s.v_cmd for s in steps])
    assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) <= MAX_ACCEL * T + 1e-9
    assert np.allclose(v[-20:], 0.0)
    P = np.array(robot.log_P)
    assert np.max(np.linalg.norm(P[-10:] - P[-1], axis=1)) < 1e-6  # m: holding


def test_short_occlusion_is_bridged():
    hidden = lambda t: 0.8 <= t < 0.9  # noqa: E731  (12 frames, under max_coast = 0.25 s)
    robot, tracker, steps = _run(circle_ball(BALL_ON_AXIS, 0.1, 0.5), 180, hidden=hidden)
    assert not any(s.stopped for s in steps[60:])
    assert tracker.lost_frames == 12
    e = np.linalg.norm(robot.true_error(0.5), axis=1)
    # 0.5 m/s circle (2.5 m/s^2): a 0.1 s coast on the CA prediction drifts by
    # well under a centimetre, and tracking is back to ~1 mm within 0.4 s
    assert np.max(e[96:110]) < 0.01
    assert np.max(e[-20:]) < 2e-3


def test_same_seed_same_numbers():
    runs = [_run(circle_ball(BALL_ON_AXIS, 0.1, 0.5), 60, seed=5)[2] for _ in range(2)]
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a.q_ref, b.q_ref) and np.array_equal(a.ball_pos, b.ball_pos)


def test_nominal_and_oracle_params_track_differently():
    """The kinematic model changes what the controller does (same robot, same seed).

    Here the paper's effect is measured, not asserted: the ideal robot shows
    that model errors of Table-1 size move the *absolute* estimates by mm while
    the relative tracking error changes far less (model errors cancel to first
    order in a loop that both measures and acts through the same model).
    """
    ball = circle_ball(BALL_ON_AXIS, 0.1, 0.6)
    r_o, _, s_o = _run(ball, 180, params=TRUTH, seed=3)
    r_n, _, s_n = _run(ball, 180, params=DeltaParams.nominal(), seed=3)
    p_o = np.array([s.ball_pos for s in s_o])[60:]
    p_n = np.array([s.ball_pos for s in s_n])[60:]
    # absolute ball estimates differ by the FK difference (~7.5 mm in z at home)
    assert np.mean(np.linalg.norm(p_n - p_o, axis=1)) > 2e-3
    e_o = np.linalg.norm(r_o.true_error(0.5), axis=1)[60:]
    e_n = np.linalg.norm(r_n.true_error(0.5), axis=1)[60:]
    assert np.max(np.abs(e_n - e_o)) > 1e-6  # the error series are not the same
    q_o = np.array([s.q_ref for s in s_o])
    q_n = np.array([s.q_ref for s in s_n])
    assert np.max(np.abs(q_o - q_n)) > 1e-5  # rad: different joint references


def test_bad_settings():
    with pytest.raises(ControllerSettingsError, match="latency_periods"):
        TrackerSettings(latency_periods=-1)
    with pytest.raises(ControllerSettingsError, match="estimator_model"):
        TrackerSettings(estimator_model="kalman")
    with pytest.raises(ControllerSettingsError, match="gain"):
        TrackerSettings(gain=float("nan"))
