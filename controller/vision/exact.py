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

import math

import numpy as np

from controller.vision.errors import BallOccludedError
from delta.camera import Camera


def cone_from_conic(conic_px: np.ndarray, camera: Camera) -> np.ndarray:
    """The back-projected cone ``K^T C K`` (3x3, normalised coordinates, unit norm) of a pixel conic."""
    (c00, c01, c02), (_, c11, c12), (_, _, c22) = conic_px.tolist()
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    # Written out in scalars: K is sparse, and 3x3 numpy calls cost more than this.
    r0 = c00 * cx + c01 * cy + c02
    r1 = c01 * cx + c11 * cy + c12
    q00, q01, q02 = fx * fx * c00, fx * fy * c01, fx * r0
    q11, q12 = fy * fy * c11, fy * r1
    q22 = cx * r0 + cy * r1 + c02 * cx + c12 * cy + c22
    s = 1.0 / math.sqrt(q00 * q00 + q11 * q11 + q22 * q22 + 2 * (q01 * q01 + q02 * q02 + q12 * q12))
    q00, q01, q02, q11, q12, q22 = q00 * s, q01 * s, q02 * s, q11 * s, q12 * s, q22 * s
    return np.array([[q00, q01, q02], [q01, q11, q12], [q02, q12, q22]])


def _sym_eigenvalues(a00, a01, a02, a11, a12, a22) -> tuple[float, float, float]:
    """Eigenvalues (ascending) of a symmetric 3x3 matrix, closed form (trigonometric).

    Each is accurate to a few 1e-16 of the matrix norm; the difference of a
    near-double pair loses relative precision only when it is below ~1e-7
    of the norm, far below any quality threshold that uses it.
    """
    q = (a00 + a11 + a22) / 3
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2 * p1) / 6)
    if p == 0:
        return q, q, q
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02))
    r = min(max(det / (2 * p * p * p), -1.0), 1.0)
    phi = math.acos(r) / 3
    hi = q + 2 * p * math.cos(phi)
    lo = q + 2 * p * math.cos(phi + 2 * math.pi / 3)
    return lo, 3 * q - hi - lo, hi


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
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = cone.tolist()
    w = _sym_eigenvalues(a00, a01, a02, a11, a12, a22)
    # Two eigenvalues of one sign (across the axis), one of the other (along it).
    if not (w[0] < 0 < w[2]) or w[1] == 0:
        raise BallOccludedError("the fitted conic does not back-project to a cone: not a ball's image")
    lam_s = w[0] if w[1] > 0 else w[2]
    lam_p = 0.5 * (w[0] + w[1] + w[2] - lam_s)
    ratio = 1.0 - lam_p / lam_s
    if not ratio > 1.0:
        raise BallOccludedError("the fitted cone is degenerate: not a ball's image")
    # The axis: the null vector of cone - lam_s I, the largest cross product
    # of two of its rows (the single eigenvalue is well separated from the pair).
    r0 = (a00 - lam_s, a01, a02)
    r1 = (a01, a11 - lam_s, a12)
    r2 = (a02, a12, a22 - lam_s)
    best, best_n = r0, -1.0
    for u, v in ((r0, r1), (r0, r2), (r1, r2)):
        c = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        nc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
        if nc > best_n:
            best, best_n = c, nc
    inv = 1.0 / math.sqrt(best_n) if best[2] >= 0 else -1.0 / math.sqrt(best_n)
    x, y, z = best[0] * inv, best[1] * inv, best[2] * inv
    # The pair's difference from the cone restricted to the plane across the
    # axis (basis e1, e2): the closed-form eigenvalues would lose half the
    # digits of a near-double pair.
    h = math.hypot(x, y)
    e1 = (-y / h, x / h, 0.0) if h > 1e-6 else (1.0, 0.0, 0.0)
    e2 = (y * e1[2] - z * e1[1], z * e1[0] - x * e1[2], x * e1[1] - y * e1[0])
    ae1 = (a00 * e1[0] + a01 * e1[1] + a02 * e1[2], a01 * e1[0] + a11 * e1[1] + a12 * e1[2],
           a02 * e1[0] + a12 * e1[1] + a22 * e1[2])
    ae2 = (a00 * e2[0] + a01 * e2[1] + a02 * e2[2], a01 * e2[0] + a11 * e2[1] + a12 * e2[2],
           a02 * e2[0] + a12 * e2[1] + a22 * e2[2])
    m00 = e1[0] * ae1[0] + e1[1] * ae1[1] + e1[2] * ae1[2]
    m11 = e2[0] * ae2[0] + e2[1] * ae2[1] + e2[2] * ae2[2]
    m01 = e1[0] * ae2[0] + e1[1] * ae2[1] + e1[2] * ae2[2]
    asymmetry = math.hypot(m00 - m11, 2 * m01) / abs(lam_p)
    d = radius * math.sqrt(ratio)
    return np.array([x * d, y * d, z * d]), float(asymmetry)
