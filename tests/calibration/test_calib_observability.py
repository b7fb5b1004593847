"""Observability of the full parameter set (QR with pivoting, SVD)."""

import numpy as np
from calib_fakes import pose_set

from calibration.data import CalibrationData
from calibration.observability import analyse, observability_text
from calibration.poses import DEFAULT_BALL
from calibration.solver import solve
from calibration.synthetic import synthetic_data
from delta import DeltaParams


def test_full_set_loses_exactly_the_H_columns():
    data = synthetic_data(DeltaParams.table1(), pose_set(300, 1).q, DEFAULT_BALL)
    rep = analyse(data, DeltaParams.nominal())
    assert len(rep.names) == 21 and rep.rank == 18
    dropped = sorted(n for n, _ in rep.not_identifiable)
    # H_i and h_i enter only as H_i - h_i: QR keeps one of each pair. Which one it
    # drops is a tie broken by rounding; either way its partner must be named.
    assert len(dropped) == 3 and all(n[0] in "Hh" for n in dropped)
    assert sorted(n[-1] for n in dropped) == ["1", "2", "3"]
    np.testing.assert_allclose(rep.h_H_correlation, -1.0, atol=1e-12)
    assert "only as H" in rep.not_identifiable[0][1]
    paper = rep.studies["paper (a,b,h,theta0 + P0)"]
    with_phi = rep.studies["with phi (a,b,h,theta0,phi + P0)"]
    assert paper.rank == 15 and with_phi.rank == 18
    assert np.all(np.isfinite(paper.std_errors))
    assert not np.all(np.isfinite(rep.studies["full (a,b,h,theta0,H,phi + P0)"].std_errors))
    # Adding phi never makes the other parameters better determined.
    assert with_phi.condition_scaled >= paper.condition_scaled * 0.999
    text = observability_text(rep)
    assert "rank 18" in text and ("H1" in text or "h1" in text)
    d = rep.as_dict()
    assert d["rank"] == 18 and d["n_unknowns"] == 21


def test_common_phi_offset_is_a_camera_yaw():
    # Data whose R_robot_cam is off by a yaw eps: fitting phi too moves all three
    # phi_i by eps and leaves the rest exact — so phi is only as good as R_robot_cam.

    truth = DeltaParams.table1()
    good = synthetic_data(truth, pose_set(300, 1).q, DEFAULT_BALL)
    eps = np.deg2rad(0.1)
    Rz = np.array([[np.cos(eps), -np.sin(eps), 0], [np.sin(eps), np.cos(eps), 0], [0, 0, 1]])
    yawed = CalibrationData(good.q, good.q_std, good.c, good.c_cov, good.n_images, Rz @ good.R_robot_cam)
    free = ("a", "b", "h", "theta0", "phi")
    res = solve(yawed, DeltaParams.nominal(), free=free)
    # Noise-free and exactly expressible: recovered to rounding (1e-9 m / rad).
    np.testing.assert_allclose(res.params.phi - truth.phi, eps, atol=1e-9)
    for f in ("a", "b", "h", "theta0"):
        np.testing.assert_allclose(getattr(res.params, f), getattr(truth, f), atol=1e-9)


def test_a_vision_scale_error_is_a_robot_scale_error():
    # Eq. (4) is homogeneous in lengths and only H - h enters: increments 1e-3 too
    # large are fitted exactly (zero residual) by the robot scaled by 1.001 — the
    # calibration's length scale is the vision's (the known ball radius), and no
    # residual can reveal an error of it.

    truth = DeltaParams.table1()
    good = synthetic_data(truth, pose_set(300, 1).q, DEFAULT_BALL)
    s = 1e-3
    scaled = CalibrationData(good.q, good.q_std, good.c * (1 + s), good.c_cov, good.n_images,
                             good.R_robot_cam)
    res = solve(scaled, DeltaParams.nominal())
    np.testing.assert_allclose(res.params.a, truth.a * (1 + s), atol=1e-9)
    np.testing.assert_allclose(res.params.b, truth.b * (1 + s), atol=1e-9)
    np.testing.assert_allclose(res.params.h, truth.H - (1 + s) * (truth.H - truth.h), atol=1e-9)
    np.testing.assert_allclose(res.params.theta0, truth.theta0, atol=1e-9)
    assert np.max(np.abs(res.misfit_final)) < 1e-10
