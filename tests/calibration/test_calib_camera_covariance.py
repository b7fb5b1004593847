"""The camera fit's full covariance: its diagonal is OpenCV's standard deviations, its
correlations enter the propagated uncertainty as S rho S^T."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from calibration.camera import DEFAULT_FLAGS, calibrate_views
from calibration.camera_covariance import correlation, fixed_intrinsics, intrinsic_covariance
from calibration.errors import CalibrationError
from delta.asbuilt import AS_BUILT_CAMERA
from delta.camera import Camera
from sim.board import Chessboard

BOARD = Chessboard()


def _noisy_views(camera: Camera, n: int = 15, sigma: float = 0.05, seed: int = 0) -> list[np.ndarray]:
    """Exact projections of the board from random poses plus N(0, sigma^2) px of corner noise."""
    rng = np.random.default_rng(seed)
    views = []
    for _ in range(n):
        rvec = rng.uniform(-0.5, 0.5, 3)
        tvec = np.array([rng.uniform(-0.1, 0.0), rng.uniform(-0.08, 0.0), rng.uniform(0.35, 0.55)])
        uv, _ = cv2.projectPoints(BOARD.corners(), rvec, tvec, camera.K, camera.dist_coeffs)
        views.append(uv.reshape(-1, 2) + rng.normal(0.0, sigma, (len(BOARD.corners()), 2)))
    return views


@pytest.fixture(scope="module")
def fit_and_views():
    views = _noisy_views(AS_BUILT_CAMERA)
    return calibrate_views(BOARD.corners(), views, Camera.default()), views


def test_diagonal_is_calibrate_camera_extended_std(fit_and_views):
    fit, views = fit_and_views
    cov, names = intrinsic_covariance(BOARD.corners(), [views[i] for i in fit.used], fit.camera,
                                      fit.rvecs, fit.tvecs, fixed=fixed_intrinsics(DEFAULT_FLAGS))
    assert names == ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2")
    # Same linearisation at the same solution: measured agreement ~1e-7 relative (OpenCV's
    # own Jacobian is computed at its last iterate, a step of ~1e-12 from the returned one).
    np.testing.assert_allclose(np.sqrt(np.diag(cov)), [fit.std[n] for n in names], rtol=1e-5)
    rho = correlation(cov)
    np.testing.assert_allclose(np.diag(rho), 1.0)
    np.testing.assert_allclose(rho, rho.T)
    assert np.min(np.linalg.eigvalsh(rho)) > 0
    # Zhang's fit couples the focal lengths and the two radial terms strongly.
    assert rho[0, 1] > 0.5 and rho[4, 5] < -0.5


def test_fixed_intrinsics_follow_the_flags():
    assert fixed_intrinsics(DEFAULT_FLAGS) == ("k3",)
    assert fixed_intrinsics(cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST) == ("k3", "p1", "p2")
    assert fixed_intrinsics(0) == ()
    assert fixed_intrinsics(cv2.CALIB_FIX_TANGENT_DIST | cv2.CALIB_ZERO_TANGENT_DIST) == ("p1", "p2")
    with pytest.raises(CalibrationError, match="constrain the intrinsics"):
        fixed_intrinsics(cv2.CALIB_FIX_ASPECT_RATIO)


def test_bad_covariance_inputs_raise(fit_and_views):
    fit, views = fit_and_views
    used = [views[i] for i in fit.used]
    with pytest.raises(CalibrationError, match="one pose per view"):
        intrinsic_covariance(BOARD.corners(), used[:-1], fit.camera, fit.rvecs, fit.tvecs)
    with pytest.raises(CalibrationError, match="corners, the board"):
        intrinsic_covariance(BOARD.corners(), [v[:-1] for v in used], fit.camera, fit.rvecs, fit.tvecs)
    with pytest.raises(CalibrationError, match="unknown fixed"):
        intrinsic_covariance(BOARD.corners(), used, fit.camera, fit.rvecs, fit.tvecs, fixed=("k9",))
    with pytest.raises(CalibrationError, match="cannot determine"):
        intrinsic_covariance(BOARD.corners()[:3], [v[:3] for v in used[:1]], fit.camera, fit.rvecs[:1],
                             fit.tvecs[:1])
