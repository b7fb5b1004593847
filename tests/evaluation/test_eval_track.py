"""TIP (eq. 23), one tracking trial on the simulator, and ``robotenis track``."""

import json

import numpy as np
import pytest

from controller.tracker import TrackerSettings, VisualTracker
from delta import DeltaParams
from evaluation.cli import main
from evaluation.experiment import run_trial
from evaluation.tip import tip
from sim.world import World, WorldConfig

T = 1.0 / 120.0


def test_tip_units_are_mm_over_mm_per_sample():
    """4 mm of error at 1 m/s (8.33 mm per sample) is a lag of 0.48 samples."""
    n = 50
    e = np.tile([0.004, 0.0, 0.0], (n, 1))
    v = np.tile([0.0, 1.0, 0.0], (n, 1))
    assert tip(e, v) == pytest.approx(0.004 / (1.0 * T))


def test_tip_skips_missing_samples_and_checks_shapes():
    e = np.array([[0.001, 0, 0], [np.nan, 0, 0], [0.001, 0, 0]])
    v = np.array([[1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]])
    assert tip(e, v) == pytest.approx(0.002 / (2 * T))
    assert np.isnan(tip(np.zeros((3, 3)), np.zeros((3, 3))))  # the ball never moved
    with pytest.raises(ValueError, match="shape"):
        tip(np.zeros((3, 3)), np.zeros((4, 3)))


@pytest.fixture(scope="module")
def trials():
    """The same short circle trial with the oracle twice and with nominal parameters once."""
    robot = DeltaParams.table1()
    kw = dict(seed=4, duration=1.0, settle_time=0.4)
    return (run_trial(robot, robot, "circle", **kw, keep_images_every=40),
            run_trial(robot, robot, "circle", **kw),
            run_trial(robot, DeltaParams.nominal(), "circle", **kw))


def test_trial_tracks_and_is_deterministic(trials):
    a, b, _ = trials
    assert a.stable and a.lost_frames == 0
    # 0.63 m/s circle, oracle: sub-millimetre (the 60 s runs give ~0.4 mm RMS);
    # 2 mm leaves room for the short settling time
    assert a.error_true_rms_m < 2e-3
    assert a.error_rms_m == pytest.approx(a.error_true_rms_m, rel=0.3)  # what it sees ~ the truth
    for name in ("q", "q_ref", "ball_est_pos", "error_true", "v_cmd"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.tip == b.tip
    n = len(a.t)
    assert n == 120 and a.error_vis.shape == (n, 3) and a.lost.shape == (n,)
    assert len(a.images) == 3 and a.images[0].image.dtype == np.uint8


def test_nominal_and_oracle_differ_on_the_same_seed(trials):
    oracle, _, nominal = trials
    # The controller's robot-frame ball estimate moves with its kinematic model
    # (Table 1 vs nominal: ~7.5 mm in z at the home pose) ...
    d = np.linalg.norm(nominal.ball_est_pos - oracle.ball_est_pos, axis=1)
    assert np.median(d) > 3e-3
    # ... and the tracking errors differ, though far less: a loop that
    # measures and acts through the same model cancels its errors to first
    # order. The size of the TIP difference is measured (evaluation/reproduce),
    # not asserted here.
    assert nominal.error_true_rms_m != oracle.error_true_rms_m
    assert nominal.tip != oracle.tip


def test_track_command_writes_metrics(tmp_path):
    out = tmp_path / "trk"
    rc = main(["track", "--trajectory", "line", "--duration", "0.6", "--settle", "0.3",
               "--params", "nominal", "--out", str(out)])
    assert rc == 0
    data = json.loads((out / "track.json").read_text())
    for key in ("tip", "error_rms_m", "error_max_m", "lost_frames", "stable", "tip_true"):
        assert key in data
    assert data["params"] == "nominal" and data["stable"] is True
    assert 0 < data["error_rms_m"] < 5e-3


@pytest.mark.parametrize("argv, message", [
    (["--trajectory", "spiral"], "unknown trajectory 'spiral'"),
    (["--duration", "1", "--settle", "2"], "--settle"),
    (["--robot", "missing.json"], "missing.json"),
    (["--faults", "bogus:x=1"], "unknown fault kind 'bogus'; valid kinds and keys: drop"),
    (["--faults", "burst:t=3,m=1"], "fault 'burst' has no key 'm'; keys of burst: t, n"),
    (["--faults", "occlude:t=4,dur=0.3,frac=2"], "outside [0, 1]"),
])
def test_track_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, message):
    out = tmp_path / "o"
    assert main(["track", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_track_faults_writes_events(tmp_path):
    out = tmp_path / "trk"
    assert main(["track", "--duration", "1.2", "--settle", "0.5", "--faults", "burst:t=0.8,n=12",
                 "--out", str(out)]) == 0
    data = json.loads((out / "track.json").read_text())
    assert data["faults"] == "burst:t=0.8,n=12"
    assert {"t", "kind", "action"} <= set(data["events"][0])
    assert [(e["kind"], e["action"], e["n"]) for e in data["events"]
            if e["kind"] == "frames_dropped"] == [("frames_dropped", "coast", 12)]
    assert data["lost_frames"] >= 12


def test_track_unreachable_csv_leaves_nothing(tmp_path, capsys):
    csv = tmp_path / "far.csv"
    csv.write_text("t,x,y,z\n0,0,0,1.45\n1,0.5,0,1.45\n2,1.0,0,1.45\n3,1.5,0,1.45\n")
    out = tmp_path / "o"
    assert main(["track", "--trajectory", str(csv), "--out", str(out)]) == 2
    assert "not trackable" in capsys.readouterr().err
    assert not out.exists()


def test_ball_leaving_the_view_stops_the_robot_safely():
    """On the simulator: the ball vanishes (moved far out of view); the robot coasts, stops, holds."""

    robot = DeltaParams.table1()
    settings = TrackerSettings(max_coast=0.1)
    with World(WorldConfig(params=robot), seed=1) as world:  # ball hanging 0.5 m below the camera
        tracker = VisualTracker(world.robot, robot, settings)
        before = tracker.run(24)
        assert not any(s.lost for s in before)
        world.set_ball(np.array([0.6, 0.6, 1.45]))  # far outside the field of view
        after = tracker.run(36)
        assert after[0].lost and after[0].coasting
        assert all(s.stopped for s in after[14:])  # 0.1 s of coasting, then stop
        assert np.allclose(after[-1].v_cmd, 0.0)
        # decelerated within the limit, and the platform holds still (< 0.1 mm/s)
        v = np.array([s.v_cmd for s in before + after])
        assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) <= 58.0 / 120 + 1e-9
        assert np.linalg.norm(world.truth.platform_velocity()) < 1e-4
        assert tracker.lost_frames == 36
