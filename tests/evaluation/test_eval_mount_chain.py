"""Issue 14 downstream: the identified mount rotation, the onboard camera and the measured
radius reach the controller; ``reproduce``'s chain hands on only what the software could know."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

import evaluation.reproduce as reproduce_mod
from controller.vision import measure_ball
from delta.asbuilt import AsBuilt, rotation_xyz
from evaluation.experiment import run_trial
from evaluation.reproduce import ReproduceConfig, reproduce
from sim.world import World, WorldConfig

TRUTH = AsBuilt.load("table1-real")  # realistic camera, radius +0.015 mm, mount (0.3, -0.2, 0.4) deg
IDENTIFIED = (0.0052, -0.0035, 0.0070)  # rad: what a calibration might have found


def test_sim_robot_reports_the_onboard_mount_and_the_truth_keeps_the_true_one():
    cfg = WorldConfig.from_as_built(TRUTH, render=False, onboard_mount_rotation=IDENTIFIED)
    with World(cfg) as world:
        design = cfg.mount.R_robot_cam
        np.testing.assert_array_equal(world.robot.mount.R_robot_cam, design @ rotation_xyz(IDENTIFIED))
        np.testing.assert_array_equal(world.robot.mount.offset, cfg.mount.offset)  # design offset
        np.testing.assert_array_equal(world.truth.mount.R_robot_cam, design @ TRUTH.R_mount_deviation)
    # Unset: the software keeps the design mount, bit for bit.
    plain = WorldConfig.from_as_built(TRUTH)
    assert plain.onboard_mount is plain.mount


def test_run_trial_gives_the_controller_the_onboard_camera_and_radius():
    camera = replace(TRUTH.camera, fx=TRUTH.camera.fx + 1.0)
    seen = []

    def spy(image, cam, radius, **kw):
        seen.append((cam, radius))
        return measure_ball(image, cam, radius, **kw)

    res = run_trial(TRUTH, TRUTH.params, "line", duration=0.1, settle_time=0.0, measure=spy,
                    camera=camera, ball_radius=0.01902, mount_rotation=IDENTIFIED)
    assert seen and all(c == camera and r == 0.01902 for c, r in seen)
    assert res.stable or res.failure == ""


class _Stop(Exception):
    pass


def test_reproduce_chain_hands_on_only_what_the_software_knows(tmp_path, monkeypatch):
    fitted = replace(TRUTH.camera, fx=TRUTH.camera.fx - 0.03, cx=TRUTH.camera.cx - 0.2)  # a chessboard fit
    calls: dict = {}

    def fake_camera_calibration(config):
        calls["camera_config"] = config
        return SimpleNamespace(camera=fitted, report={"rms_reprojection_px": 0.04})

    real_calibrate = reproduce_mod.calibrate

    def calibrate_spy(config, **kw):
        calls["calibrate_config"] = config
        calls["run"] = real_calibrate(config, **kw)
        return calls["run"]

    def trials_spy(jobs, workers, on_done=None):
        calls["jobs"] = list(jobs)
        raise _Stop

    monkeypatch.setattr(reproduce_mod, "calibrate_camera", fake_camera_calibration)
    monkeypatch.setattr(reproduce_mod, "calibrate", calibrate_spy)
    monkeypatch.setattr(reproduce_mod, "run_trials", trials_spy)
    config = ReproduceConfig.quick(robot=TRUTH, robot_label="table1-real", poses=20, images=3,
                                   trajectories=("line",), workers=1, camera="calibrate",
                                   ball_radius=0.01902, identify=("mount-rotation",))
    with pytest.raises(_Stop):
        reproduce(config, tmp_path / "out", progress=False)
    cal = calls["calibrate_config"]
    # The kinematic calibration measures with the fitted camera and the user's radius.
    assert cal.camera == fitted != TRUTH.camera and cal.ball_radius == 0.01902
    assert cal.identify == ("mount-rotation",)
    mount = calls["run"].mount_rotation
    assert mount is not None and mount != TRUTH.mount_rotation
    jobs = {j.label: j for j in calls["jobs"]}
    for label in ("nominal", "calibrated"):
        assert jobs[label].camera == fitted and jobs[label].ball_radius == 0.01902
    assert jobs["nominal"].mount_rotation is None  # the design mount
    assert jobs["calibrated"].mount_rotation == mount and jobs["calibrated"].params is calls["run"].params
    # Only the oracle row sees the truth.
    o = jobs["as_built"]
    assert (o.camera, o.ball_radius, o.mount_rotation) == (TRUTH.camera, TRUTH.ball_radius,
                                                           TRUTH.mount_rotation)


def test_chain_options_are_validated():
    from evaluation.reproduce import ReproduceError

    with pytest.raises(ReproduceError, match="camera must be"):
        ReproduceConfig(camera="chessboard")
    with pytest.raises(ReproduceError, match="identify"):
        ReproduceConfig(identify=("offsets",))
    with pytest.raises(ReproduceError, match="ball radius"):
        ReproduceConfig(ball_radius=19.0)


def test_track_cli_takes_camera_radius_and_mount_files(tmp_path, capsys):
    import json

    from evaluation.calibrate import write_mount_rotation
    from evaluation.cli import main

    cam = tmp_path / "camera.json"
    replace(TRUTH.camera, fx=TRUTH.camera.fx - 0.03).to_json(cam)
    mount = tmp_path / "mount_rotation.json"
    write_mount_rotation(mount, IDENTIFIED)
    out = tmp_path / "t"
    assert main(["track", "--robot", "table1-real", "--params", "nominal", "--duration", "0.5",
                 "--settle", "0", "--camera", str(cam), "--ball-radius", "0.01902",
                 "--mount-rotation", str(mount), "--out", str(out)]) == 0
    rep = json.loads((out / "track.json").read_text())
    assert rep["camera"]["fx"] == pytest.approx(TRUTH.camera.fx - 0.03)
    assert rep["ball_radius_m"] == 0.01902 and rep["mount_rotation_rad"] == list(IDENTIFIED)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"mount_rotation": [30, 0, 0]}))  # degrees by mistake
    capsys.readouterr()
    assert main(["track", "--robot", "table1-real", "--duration", "2", "--mount-rotation", str(bad),
                 "--out", str(tmp_path / "u")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "mount-rotation file" in err[0] and "radians" in err[0]
