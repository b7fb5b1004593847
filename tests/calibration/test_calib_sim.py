"""End to end on the simulator: capture through SimRobot, solve, report (short runs)."""

import json

import numpy as np
from calib_fakes import pose_set

from calibration import model
from calibration.capture import CaptureSettings
from calibration.poses import DEFAULT_BALL
from calibration.solver import solve
from delta import DeltaParams
from delta.kinematics import fk
from evaluation.calibrate_sim import SimSetup, capture_in_sim
from evaluation.cli import main

TRUTH = DeltaParams.table1()


def test_oracle_vision_recovers_the_truth_through_the_simulator():
    # The true ball position instead of images: what remains is physics, servo,
    # resolver quantisation and the conventions (theta0 of absolute readings).
    setup = SimSetup(TRUTH, tuple(DEFAULT_BALL), seed=0, vision="oracle")
    q = pose_set(60, 2).q[:20]
    data, info = capture_in_sim(setup, q, CaptureSettings(n_images=3), workers=1)
    assert data.n_poses == 20 and not data.skipped
    res = solve(data, DeltaParams.nominal())
    err = res.U - model.pack(TRUTH, fk(TRUTH, data.q[0]))
    names = res.names
    lengths = [j for j, n in enumerate(names) if not model.is_angle(n)]
    angles = [j for j, n in enumerate(names) if model.is_angle(n)]
    # Physics vs FK is ~2e-7 m and resolvers quantise at 0.6 urad; with 20 poses the
    # condition of J (~300) leaves a few um: 0.02 mm / 0.002 deg are 10x margins.
    assert np.max(np.abs(err[lengths])) < 2e-5, err
    assert np.max(np.abs(np.rad2deg(err[angles]))) < 2e-3, err
    assert info["held_fraction"] > 0  # the static shortcut did its job


def test_cli_on_the_simulator_writes_loadable_outputs(tmp_path, capsys):
    out = tmp_path / "cal"
    code = main(["calibrate", "--poses", "12", "--images", "8", "--out", str(out), "--quiet",
                 "--workers", "1", "--heldout", "30", "--seed", "3"])
    assert code == 0
    calibrated = DeltaParams.from_json(out / "calibrated.json")
    assert calibrated.H.tolist() == DeltaParams.nominal().H.tolist()
    report = json.loads((out / "calibration.json").read_text())
    assert report["converged"] and report["n_poses"] + len(report["skipped"]) == 12
    region = report["heldout"]["calibration region (fresh poses, same selection)"]
    # Even a short noisy run beats the nominal parameters by far where it calibrated.
    assert region["calibrated"]["rms_mm"] < 0.5 * region["nominal"]["rms_mm"]
    raw = json.loads((out / "calibration_data.json").read_text())
    # Raw data only: no parameter set, no truth in the data file.
    assert raw["format"] == "robotenis-calibration-data"
    assert not {"a", "b", "h", "theta0"} & set(raw) and "truth" not in json.dumps(raw["meta"]).lower()
    md = (out / "calibration.md").read_text()
    assert "Table 1 layout" in md and "as-built" in md
    assert "calibrated 1" in capsys.readouterr().out


def test_static_scene_shortcuts_change_nothing():
    # Holding the physics still and reusing the noiseless coverage while nothing
    # moves must give the same numbers as stepping and rendering every frame
    # (the settled camera moves ~3e-11 m a frame, far below the 1e-9 m tolerance).
    q = pose_set(60, 2).q[:2]
    runs = []
    for fast in (True, False):
        setup = SimSetup(TRUTH, tuple(DEFAULT_BALL), seed=4, static_render=fast, hold_physics=fast)
        runs.append(capture_in_sim(setup, q, CaptureSettings(n_images=8), workers=1))
    (fast, info), (slow, _) = runs
    assert info["render_counts"]["reused"] > 0 and info["held_fraction"] > 0
    np.testing.assert_allclose(fast.c, slow.c, atol=1e-9, rtol=0)
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-12, rtol=0)
