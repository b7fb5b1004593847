"""``robotenis calibrate --data``: re-solving stored data without the simulator; bad input."""

import json

import numpy as np
from calib_fakes import pose_set

from calibration.poses import DEFAULT_BALL
from calibration.synthetic import synthetic_data
from delta import DeltaParams
from evaluation.cli import main


def _data_file(tmp_path, n=60):
    d = synthetic_data(DeltaParams.table1(), pose_set(60, 2).q[:n], DEFAULT_BALL, np.random.default_rng(0),
                       sigma_c=(2e-5, 2e-5, 1e-4), n_images=100)
    path = tmp_path / "data.json"
    d.save(path)
    return path


def test_resolve_stored_data_with_and_without_truth(tmp_path, capsys):
    path = _data_file(tmp_path)
    for solver in ("gn", "lm"):
        out = tmp_path / solver
        assert main(["calibrate", "--data", str(path), "--out", str(out), "--solver", solver]) == 0
        rep = json.loads((out / "calibration.json").read_text())
        assert "max_abs_error" not in rep and "heldout" not in rep  # no truth given
        DeltaParams.from_json(out / "calibrated.json")
    a = json.loads((tmp_path / "gn" / "calibration.json").read_text())["calibrated_params_si"]
    b = json.loads((tmp_path / "lm" / "calibration.json").read_text())["calibrated_params_si"]
    # GN and LM reach the same minimum (to far below the ~0.01 mm uncertainty).
    np.testing.assert_allclose(a["b"], b["b"], atol=1e-9)
    out = tmp_path / "scored"
    assert main(["calibrate", "--data", str(path), "--out", str(out), "--robot", "table1",
                 "--heldout", "20"]) == 0
    rep = json.loads((out / "calibration.json").read_text())
    assert rep["max_abs_error"]["b"] < 0.3 and "heldout" in rep
    assert rep["observability"]["rank"] == 18
    capsys.readouterr()


def test_corrupt_data_file_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "robotenis-calibration-data", "version": 1, "poses": "x"}))
    assert main(["calibrate", "--data", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robotenis calibrate: error:" in err[0] and "poses" in err[0]


def test_too_few_poses_in_data_is_one_line_and_exit_2(tmp_path, capsys):
    path = _data_file(tmp_path, n=4)
    assert main(["calibrate", "--data", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "too few" in capsys.readouterr().err
