"""The camera calibration's full covariance: intrinsics and distortion, correlations included.

``calibrateCameraExtended`` reports standard deviations only, but the
parameters of Zhang's fit are strongly correlated (k1 with k2, fx with fy,
the principal point with p1, p2), and the kinematic calibration feels them
together: every ball centre is measured through all of them at once. This
module rebuilds the fit's Gauss–Newton normal matrix at the solution from
``cv2.projectPoints``' Jacobians, eliminates each view's six extrinsic
unknowns (Schur complement: the intrinsic block of the inverse), and scales
it by the residual variance — the same linearisation OpenCV's standard
deviations come from, so their diagonal agrees (tested).

    N = sum_v Ji_v^T Ji_v - (Je_v^T Ji_v)^T (Je_v^T Je_v)^-1 (Je_v^T Ji_v)
    Sigma = s^2 N^-1,   s^2 = sum r^2 / (2 n - p - 6 V)

with ``Ji_v`` (2n x p) the derivatives of view v's projected corners with
respect to the free intrinsics, ``Je_v`` (2n x 6) with respect to its
rotation vector and translation, ``r`` the reprojection residuals (px).
"""

from __future__ import annotations

import cv2
import numpy as np

from calibration.errors import CalibrationError
from delta.camera import Camera

#: The intrinsics in the order of ``cv2.projectPoints``' Jacobian columns 6-14.
INTRINSIC_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")


#: OpenCV flags that hold an intrinsic fixed, and the names they hold.
_FIXING_FLAGS = ((cv2.CALIB_FIX_K1, ("k1",)), (cv2.CALIB_FIX_K2, ("k2",)), (cv2.CALIB_FIX_K3, ("k3",)),
                 (cv2.CALIB_ZERO_TANGENT_DIST, ("p1", "p2")), (cv2.CALIB_FIX_PRINCIPAL_POINT, ("cx", "cy")),
                 # OpenCV >= 4.5 also holds p1, p2 at their guess (not at zero).
                 (getattr(cv2, "CALIB_FIX_TANGENT_DIST", 0), ("p1", "p2")))


def fixed_intrinsics(flags: int) -> tuple[str, ...]:
    """The intrinsics that calibration ``flags`` hold fixed (the names of :data:`INTRINSIC_NAMES`).

    Raises
    ------
    CalibrationError
        For flags whose constraint is not a fixed parameter (a fixed aspect ratio,
        rational or thin-prism models): their covariance is not this module's.
    """
    unsupported = flags & (cv2.CALIB_FIX_ASPECT_RATIO | cv2.CALIB_RATIONAL_MODEL | cv2.CALIB_THIN_PRISM_MODEL
                           | cv2.CALIB_TILTED_MODEL | cv2.CALIB_FIX_FOCAL_LENGTH)
    if unsupported:
        raise CalibrationError(f"calibration flags {unsupported:#x} constrain the intrinsics in a way "
                               "the covariance does not model")
    return tuple(dict.fromkeys(name for flag, names in _FIXING_FLAGS if flags & flag for name in names))


def intrinsic_covariance(board_points: np.ndarray, image_points: list[np.ndarray], camera: Camera,
                         rvecs: list, tvecs: list, fixed: tuple[str, ...] = ("k3",)
                         ) -> tuple[np.ndarray, tuple[str, ...]]:
    """The covariance of the free intrinsics of a chessboard fit (px², px, dimensionless).

    Parameters
    ----------
    board_points : array, shape (n, 3)
        The board's corners in its frame (m).
    image_points : list of (n, 2) arrays
        The detected corners of each view used by the fit (px).
    camera : Camera
        The fitted camera.
    rvecs, tvecs : lists of (3,) arrays
        The fitted pose of each view (OpenCV's rotation vectors, m).
    fixed : names held fixed by the fit (not estimated, excluded).

    Returns
    -------
    (cov, names)
        ``cov`` shape (p, p) over ``names``, the :data:`INTRINSIC_NAMES` not in ``fixed``.

    Raises
    ------
    CalibrationError
        Mismatched inputs, too few observations, or a singular normal matrix.
    """
    if not (len(image_points) == len(rvecs) == len(tvecs)) or not image_points:
        raise CalibrationError(f"need one pose per view: {len(image_points)} views, {len(rvecs)} "
                               f"rotations, {len(tvecs)} translations")
    unknown = [n for n in fixed if n not in INTRINSIC_NAMES]
    if unknown:
        raise CalibrationError(f"unknown fixed intrinsics {unknown}; choose among {list(INTRINSIC_NAMES)}")
    free = [i for i, name in enumerate(INTRINSIC_NAMES) if name not in fixed]
    obj = np.asarray(board_points, np.float64)
    K, dist = camera.K.astype(np.float64), camera.dist_coeffs.astype(np.float64)
    p = len(free)
    normal = np.zeros((p, p))
    sse, n_obs = 0.0, 0
    for img, r, t in zip(image_points, rvecs, tvecs, strict=True):
        img = np.asarray(img, np.float64).reshape(-1, 2)
        if len(img) != len(obj):
            raise CalibrationError(f"a view has {len(img)} corners, the board {len(obj)}")
        proj, jac = cv2.projectPoints(obj, np.asarray(r, np.float64), np.asarray(t, np.float64), K, dist)
        sse += float(np.sum((img - proj.reshape(-1, 2)) ** 2))
        n_obs += img.size
        je, ji = jac[:, :6], jac[:, 6:6 + len(INTRINSIC_NAMES)][:, free]
        cross = je.T @ ji
        normal += ji.T @ ji - cross.T @ np.linalg.solve(je.T @ je, cross)
    dof = n_obs - p - 6 * len(image_points)
    if dof <= 0:
        raise CalibrationError(f"{n_obs} corner coordinates cannot determine {p} intrinsics and "
                               f"{len(image_points)} poses")
    if np.linalg.cond(normal) > 1e15:
        raise CalibrationError("the camera fit's normal matrix is singular: the views do not "
                               "determine the intrinsics")
    cov = sse / dof * np.linalg.inv(normal)
    return (cov + cov.T) / 2, tuple(INTRINSIC_NAMES[i] for i in free)


def correlation(cov: np.ndarray) -> np.ndarray:
    """The correlation matrix of a covariance (diagonal 1), shape as ``cov``."""
    s = np.sqrt(np.diag(cov))
    if np.any(s <= 0):
        raise CalibrationError("a variance is zero or negative: no correlation defined")
    rho = cov / np.outer(s, s)
    return np.clip((rho + rho.T) / 2, -1.0, 1.0)
