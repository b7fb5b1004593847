"""Closed-form ball centre from the image conic of a sphere (``method="exact"``).

The silhouette of a sphere (centre ``c``, radius R) back-projects to the
circular cone ``Q = (|c|^2 - R^2) I - c c^T`` (normalised camera coordinates,
up to scale). ``Q`` has a double eigenvalue ``mu (|c|^2 - R^2)`` across the axis
and a single one ``-mu R^2`` along it, so the cone's axis is the single
eigenvalue's eigenvector and ``|c| = R sqrt(1 - lambda_double / lambda_single)``
— which is ``R / sin(half-angle)``. No approximation: the only errors are
those of the fitted conic.
"""

from __future__ import annotations

import numpy as np

from controller.vision.errors import BallOccludedError
from delta.camera import Camera


def cone_from_conic(conic_px: np.ndarray, camera: Camera) -> np.ndarray:
    """The back-projected cone ``K^T C K`` (3x3, normalised coordinates, unit norm) of a pixel conic."""
    c = conic_px
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    # Written out: K is sparse, and 3x3 numpy products cost more than this.
    r0 = c[0, 0] * cx + c[0, 1] * cy + c[0, 2]
    r1 = c[0, 1] * cx + c[1, 1] * cy + c[1, 2]
    q22 = cx * r0 + cy * r1 + c[0, 2] * cx + c[1, 2] * cy + c[2, 2]
    q = np.array([
        [fx * fx * c[0, 0], fx * fy * c[0, 1], fx * r0],
        [fx * fy * c[0, 1], fy * fy * c[1, 1], fy * r1],
        [fx * r0, fy * r1, q22],
    ])
    return q / np.linalg.norm(q)


def sphere_from_cone(cone: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    """Sphere centre (m, shape (3,)) and cone circularity from a back-projected cone.

    Returns
    -------
    center : ndarray, shape (3,)
        Sphere centre in the camera frame (m), z > 0.
    asymmetry : float
        Relative difference of the two across-axis eigenvalues: 0 for the
        image of a sphere, a few 1e-4 for noisy edges; large when the
        fitted ellipse is not the image of a sphere (occlusion, a wrong
        camera model).

    Raises
    ------
    BallOccludedError
        If the cone is not a real elliptic cone in front of the camera.
    """
    w, v = np.linalg.eigh(cone)
    signs = np.sign(w)
    # Two eigenvalues of one sign (across the axis), one of the other (along it).
    if signs[0] == signs[1] == signs[2] or 0 in signs:
        raise BallOccludedError("the fitted conic does not back-project to a cone: not a ball's image")
    single = 0 if signs[0] != signs[1] and signs[1] == signs[2] else 2
    pair = [i for i in range(3) if i != single]
    lam_s, lam_p = w[single], 0.5 * (w[pair[0]] + w[pair[1]])
    asymmetry = float(abs(w[pair[0]] - w[pair[1]]) / abs(lam_p))
    ratio = 1.0 - lam_p / lam_s
    if not ratio > 1.0:
        raise BallOccludedError("the fitted cone is degenerate: not a ball's image")
    axis = v[:, single]
    if axis[2] < 0:
        axis = -axis
    return radius * np.sqrt(ratio) * axis, asymmetry


def measure_exact(conic_px: np.ndarray, camera: Camera, radius: float) -> tuple[np.ndarray, float]:
    """Ball centre (m, camera frame) and cone asymmetry from an ideal-pixel conic."""
    return sphere_from_cone(cone_from_conic(conic_px, camera), radius)
