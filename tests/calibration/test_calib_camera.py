"""Camera calibration: the chessboard render is a real target, OpenCV's fit recovers the camera."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from calibration.camera import CameraCalibrationError, calibrate_views, detect_corners
from delta.asbuilt import AS_BUILT_CAMERA, rotation_xyz
from delta.camera import Camera
from sim.board import Chessboard, render_board

BOARD = Chessboard()
DATASHEET = Camera.default()


def _pose(angles_deg, cam_xyz):
    R_wb = rotation_xyz(np.radians(angles_deg))
    t_wb = np.array([0.0, 0.0, 1.40]) - R_wb @ BOARD.centre
    return np.eye(3), np.asarray(cam_xyz, float), R_wb, t_wb


POSES = [((25, -10, 17), (0.02, -0.01, 0.95)), ((0, 30, 0), (-0.1, 0.05, 0.9)),
         ((0, 0, 5), (0.05, 0.04, 1.0)), ((30, 0, 0), (0.1, -0.08, 0.97))]


def _detection_error(angles, cam, rng, frames=None, lens=DATASHEET):
    """Detected minus as-built-projected corners (px, (n, 2)), and the corners' image radius (px)."""
    R_wc, t_wc, R_wb, t_wb = _pose(angles, cam)
    image = render_board(AS_BUILT_CAMERA, BOARD, R_wc, t_wc, R_wb, t_wb, rng, frames=frames)
    first = image if frames is None else image[0]
    corners, why = detect_corners(first, BOARD.inner, frames=None if frames is None else image, lens=lens)
    assert why is None
    P = (BOARD.corners() @ R_wb.T + t_wb - t_wc) @ R_wc
    uv = AS_BUILT_CAMERA.project(P)
    # OpenCV may number the corners from either end of an asymmetric board.
    err = min((corners - uv, corners[::-1] - uv), key=lambda e: np.abs(e).max())
    return err, uv - [AS_BUILT_CAMERA.cx, AS_BUILT_CAMERA.cy]


def _rms(err):
    return float(np.sqrt(np.mean(err**2)))


@pytest.mark.parametrize("angles, cam", POSES)
def test_corners_found_where_the_true_projection_puts_them(angles, cam):
    # Noiseless: what is left is the symmetry fit's own error (pixel phase, the lens undone
    # with the datasheet's, not the true, distortion): measured 0.0009-0.0012 px RMS, 0.005 max.
    err, _ = _detection_error(angles, cam, None)
    assert _rms(err) < 0.002 and np.abs(err).max() < 0.008
    # One noisy frame (sigma 2.5 grey levels on a 180-level contrast): measured 0.007-0.008 px
    # RMS, 0.03 max; 16 frames averaged: 0.002 px RMS, 0.007 max (noise / 4 over the floor).
    err, _ = _detection_error(angles, cam, np.random.default_rng(3))
    assert _rms(err) < 0.012 and np.abs(err).max() < 0.045
    err, _ = _detection_error(angles, cam, np.random.default_rng(3), frames=16)
    assert _rms(err) < 0.003 and np.abs(err).max() < 0.01


@pytest.mark.parametrize("angles, cam", POSES[1:])
def test_undoing_the_lens_removes_the_radial_corner_bias(angles, cam):
    # Barrel distortion shrinks the image outwards, so a corner's neighbourhood is not
    # point-symmetric: the raw symmetry fit pulls corners 100-300 px off-axis inwards by
    # 0.001-0.002 px (noiseless), a bias of k1, k2; undoing the datasheet lens leaves < 0.0006.
    def radial_mean(lens):
        err, d = _detection_error(angles, cam, None, lens=lens)
        return float(np.mean(np.sum(err * d, axis=1) / np.linalg.norm(d, axis=1)))

    assert radial_mean(None) < -0.0008
    assert abs(radial_mean(DATASHEET)) < 0.0006


def test_frames_of_another_size_are_refused():
    R_wc, t_wc, R_wb, t_wb = _pose((0, 0, 5), (0.05, 0.04, 1.0))
    image = render_board(AS_BUILT_CAMERA, BOARD, R_wc, t_wc, R_wb, t_wb, None)
    with pytest.raises(CameraCalibrationError, match="frames must have shape"):
        detect_corners(image, BOARD.inner, frames=np.zeros((2, 480, 630)))


def test_board_out_of_view_is_reported_not_guessed():
    R_wc, t_wc, R_wb, t_wb = _pose((0, 0, 0), (0.25, 0.0, 1.0))  # board mostly outside the image
    image = render_board(AS_BUILT_CAMERA, BOARD, R_wc, t_wc, R_wb, t_wb, np.random.default_rng(0))
    corners, why = detect_corners(image, BOARD.inner)
    assert corners is None and "not found" in why


def _exact_views(camera: Camera, n: int = 12):
    rng = np.random.default_rng(5)
    obj = BOARD.corners()
    views = []
    K, dist = camera.K, camera.dist_coeffs
    for _ in range(n):
        rvec = rng.uniform(-0.5, 0.5, 3)
        tvec = np.array([rng.uniform(-0.1, 0.0), rng.uniform(-0.08, 0.0), rng.uniform(0.35, 0.55)])
        uv, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
        views.append(uv.reshape(-1, 2))
    return views


def test_calibration_on_exact_corners_recovers_the_camera():
    views = _exact_views(AS_BUILT_CAMERA)
    fit = calibrate_views(BOARD.corners(), views, Camera.default())
    got, want = fit.camera, AS_BUILT_CAMERA
    for name in ("fx", "fy", "cx", "cy"):
        # Exact synthetic corners: the fit is limited by the solver's tolerance only.
        assert abs(getattr(got, name) - getattr(want, name)) < 1e-6, name
    for name in ("k1", "k2", "p1", "p2"):
        assert abs(getattr(got, name) - getattr(want, name)) < 1e-8, name
    assert fit.rms < 1e-6 and not fit.rejected


def test_too_few_views_raise():
    views = _exact_views(AS_BUILT_CAMERA, 3)
    with pytest.raises(CameraCalibrationError, match="usable chessboard views"):
        calibrate_views(BOARD.corners(), views + [None, None], Camera.default())


def test_calibrate_camera_workflow_meets_its_figures():
    from evaluation.calibrate_camera import CameraCalibrationConfig, calibrate_camera

    run = calibrate_camera(CameraCalibrationConfig(views=6, seed=1))
    rep = run.report
    # 16 frames per view: the corners' noise 0.002 px RMS, the reprojection RMS 0.0025 px.
    assert rep["rms_reprojection_px"] < 0.005 and rep["settings"]["frames_per_view"] == 16
    for name in ("fx", "fy", "cx", "cy"):
        row = rep["parameters"][name]
        assert abs(row["error"]) <= 3 * row["std"], (name, row)
    assert rep["focal_and_principal_point_within_3_sigma"]
    assert math.isclose(run.camera.fx, rep["parameters"]["fx"]["estimate"])
    # The full correlation goes with the report (diagonal 1, over the fitted intrinsics).
    corr = rep["correlation"]
    assert corr["names"] == ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"]
    np.testing.assert_allclose(np.diag(corr["matrix"]), 1.0)
    np.testing.assert_array_equal(run.correlation, np.array(corr["matrix"]))  # the same array, indexed


def test_a_corner_without_a_saddle_is_refused_not_moved_anywhere():
    from calibration.saddle import MAX_SHIFT, SaddleError, refine_saddles

    flat = np.full((60, 60), 128.0)
    # A flat window: no gradient, a singular normal matrix — the corner stays put.
    np.testing.assert_allclose(refine_saddles(flat, np.array([[30.0, 30.0]])), [[30.0, 30.0]], atol=1e-9)
    # A single straight edge is symmetric about every point on it: start off it and the fit
    # slides along to wherever; started 2 px to the side it must move > MAX_SHIFT and is refused.
    edge = np.where(np.arange(60)[None, :] < 30, 40.0, 200.0) * np.ones((60, 1))
    edge = cv2.GaussianBlur(edge, (0, 0), 1.0)
    with pytest.raises(SaddleError, match=f"limit {MAX_SHIFT:g} px"):
        refine_saddles(edge, np.array([[27.5, 30.0]]))
