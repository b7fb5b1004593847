"""The raw data file: round trip, increments, corrupt files refused."""

import json

import numpy as np
import pytest
from calib_fakes import pose_set

from calibration.data import CalibrationData
from calibration.errors import CalibrationDataError
from calibration.poses import DEFAULT_BALL
from calibration.synthetic import synthetic_data
from delta import DeltaParams
from delta.kinematics import fk


def _data():
    return synthetic_data(DeltaParams.table1(), pose_set(40, 3).q[:10], DEFAULT_BALL,
                          np.random.default_rng(0), sigma_c=1e-5, n_images=7)


def test_round_trip_is_exact(tmp_path):
    d = _data()
    path = tmp_path / "data.json"
    d.save(path)
    back = CalibrationData.load(path)
    for name in ("q", "q_std", "c", "c_cov", "n_images", "R_robot_cam"):
        assert np.array_equal(getattr(back, name), getattr(d, name)), name
    assert back.reference == d.reference and back.meta == d.meta


def test_increments_are_platform_motion():
    truth = DeltaParams.table1()
    q = pose_set(40, 3).q[:10]
    d = synthetic_data(truth, q, DEFAULT_BALL)
    P = fk(truth, q)
    # Pi_k = P_k - P_ref whatever the camera offset and ball position (eq. 3).
    np.testing.assert_allclose(d.increments(), P - P[0], atol=1e-12)


def _write(tmp_path, text):
    path = tmp_path / "bad.json"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d.update(format="something-else"), "not a calibration data file"),
        (lambda d: d.update(version=99), "unsupported data file version"),
        (lambda d: d["poses"][0].pop("c"), "malformed calibration data"),
        (lambda d: d["poses"][2].update(q=[0.1, 0.2]), "malformed|shape"),
        (lambda d: d.update(R_robot_cam=[[2, 0, 0], [0, 1, 0], [0, 0, 1]]), "rotation matrix"),
        (lambda d: d["poses"][1].update(n_images=0), "n_images must be positive"),
        (lambda d: d["poses"][1]["c"].__setitem__(2, -0.5), "in front of the camera"),
        (lambda d: d.update(poses=[]), "non-empty list"),
        (lambda d: d.update(reference=50), "not a pose index"),
    ],
)
def test_corrupt_files_are_refused(tmp_path, mutate, match):
    d = _data().as_dict()
    mutate(d)
    with pytest.raises(CalibrationDataError, match=match):
        CalibrationData.load(_write(tmp_path, json.dumps(d)))


def test_not_json_nan_and_missing_file(tmp_path):
    with pytest.raises(CalibrationDataError, match="not valid JSON"):
        CalibrationData.load(_write(tmp_path, "{poses: "))
    text = json.dumps(_data().as_dict()).replace("0.0", "NaN", 1)
    with pytest.raises(CalibrationDataError, match=r"not valid JSON|non-finite"):
        CalibrationData.load(_write(tmp_path, text))
    with pytest.raises(CalibrationDataError, match="cannot read"):
        CalibrationData.load(tmp_path / "missing.json")
