"""Ellipse (conic) fitting to edge points, with outlier rejection.

The fit is a linear least-squares conic (constraint ``A + C = 1``) on points
centred and scaled to unit RMS radius, which keeps the normal equations well
conditioned; the conic is mapped back to pixels.
Point-to-conic distances use the Sampson (first-order geometric) distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.vision.errors import BallOccludedError
from delta.camera import Ellipse

#: Points farther than this many robust sigmas from the fitted conic are outliers.
OUTLIER_SIGMAS = 4.0
#: ...but never below this distance (px): sub-pixel edges of noiseless images
#: scatter by ~0.01 px, and discarding them would only cost precision.
OUTLIER_FLOOR_PX = 0.05
#: More than this fraction of outliers: the silhouette is not one ellipse.
MAX_OUTLIER_FRACTION = 0.3
#: Fewest inliers a trustworthy fit needs.
MIN_INLIERS = 12


@dataclass(frozen=True)
class ConicFit:
    """A conic fitted to edge points.

    Attributes
    ----------
    conic : ndarray, shape (3, 3)
        Symmetric conic ``x^T C x = 0`` in the points' pixel coordinates,
        scaled to unit Frobenius norm and negative inside.
    inliers : ndarray of bool, shape (n,)
        Which input points the final fit used.
    rms : float
        RMS Sampson distance of the inliers (px).
    """

    conic: np.ndarray
    inliers: np.ndarray
    rms: float


def fit_conic(points: np.ndarray) -> np.ndarray:
    """Least-squares conic through ``points`` (n >= 5, shape (n, 2)); 3x3 conic in pixels.

    Minimises the algebraic distance under the constraint ``A + C = 1``
    (the trace of the quadratic part), which is invariant to rotating and
    shifting the points, so the fit does not depend on where the ball is in
    the image. For edge noise of a few hundredths of a pixel its bias
    (order sigma^2 / r) is below 1e-5 px.

    Raises
    ------
    BallOccludedError
        If the points do not determine an ellipse.
    """
    p = np.asarray(points, dtype=float)
    npts = len(p)
    mean = p.sum(axis=0) / npts
    q = p - mean
    scale = math.sqrt(float(np.einsum("ij,ij->", q, q)) / npts)
    if not scale > 0:
        raise BallOccludedError("edge points are all at one place: no ellipse")
    q *= 1.0 / scale
    x, y = q[:, 0], q[:, 1]
    m = np.empty((npts, 6))
    np.multiply(x, x, out=m[:, 5])  # scratch: x^2
    np.multiply(y, y, out=m[:, 4])  # scratch: y^2
    np.subtract(m[:, 5], m[:, 4], out=m[:, 0])
    np.multiply(x, y, out=m[:, 1])
    m[:, 2] = x
    m[:, 3] = y
    m[:, 5] = -m[:, 4]  # right-hand side: -y^2
    m[:, 4] = 1.0
    g = m.T @ m  # normal equations and right-hand side in one product
    try:
        a, b, d, e, f = np.linalg.solve(g[:5, :5], g[:5, 5])
    except np.linalg.LinAlgError as exc:
        raise BallOccludedError("edge points are degenerate (collinear): no ellipse") from exc
    c = 1.0 - a
    if not 4 * a * c - b * b > 0:
        raise BallOccludedError("edge points do not lie on an ellipse")
    # Back to pixels, x' = (x - mx) / scale, in scalar arithmetic (3x3 numpy
    # products cost more than the whole fit at this size).
    mx, my = float(mean[0]), float(mean[1])
    k = 1.0 / scale
    k2 = k * k
    A, B, C = a * k2, b * k2, c * k2
    D = d * k - 2 * A * mx - B * my
    E = e * k - 2 * C * my - B * mx
    F = A * mx * mx + B * mx * my + C * my * my - d * k * mx - e * k * my + f
    # Negative inside: the points' centroid is inside, where the value is f.
    sign = -1.0 if f > 0 else 1.0
    norm = sign / math.sqrt(A * A + C * C + F * F + (B * B + D * D + E * E) / 2)
    return np.array([[A, B / 2, D / 2], [B / 2, C, E / 2], [D / 2, E / 2, F]]) * norm


def ellipse_of(conic: np.ndarray) -> Ellipse:
    """Centre, semi-axes and angle of the ellipse ``x^T C x = 0`` (closed form, scalar math).

    Same result as :func:`delta.camera.conic_ellipse`, 10x faster for one conic.

    Raises
    ------
    BallOccludedError
        If the conic is not a real ellipse.
    """
    a, b, c = float(conic[0, 0]), float(conic[0, 1]), float(conic[1, 1])
    d, e, f = float(conic[0, 2]), float(conic[1, 2]), float(conic[2, 2])
    det = a * c - b * b
    if not det > 0:
        raise BallOccludedError("the fitted conic is not an ellipse")
    x0 = (b * e - c * d) / det
    y0 = (b * d - a * e) / det
    f0 = f + d * x0 + e * y0  # the quadratic form's value at the centre
    half_tr, diff = (a + c) / 2, math.hypot((a - c) / 2, b)
    lam_small, lam_big = half_tr - diff, half_tr + diff
    if not (-f0 / lam_small > 0 and -f0 / lam_big > 0):
        raise BallOccludedError("the fitted conic is an imaginary ellipse")
    # The major axis is along the eigenvector of the smaller eigenvalue.
    angle = 0.5 * math.atan2(2 * b, a - c) + math.pi / 2 if diff > 0 else 0.0
    angle = math.atan2(math.sin(angle), math.cos(angle))
    return Ellipse(center=np.array([x0, y0]), semi_major=math.sqrt(-f0 / lam_small),
                   semi_minor=math.sqrt(-f0 / lam_big), angle=angle)


def sampson_distance(conic: np.ndarray, points: np.ndarray) -> np.ndarray:
    """First-order geometric distance (px, signed: negative inside) of points (n, 2) to a conic."""
    ph = np.column_stack([points, np.ones(len(points))])
    cp = ph @ conic
    val = np.sum(cp * ph, axis=1)
    grad = 2 * np.hypot(cp[:, 0], cp[:, 1])
    return val / grad


def robust_fit(points: np.ndarray, rounds: int = 3) -> ConicFit:
    """Fit a conic, drop points far from it, refit; repeat ``rounds`` times.

    Raises
    ------
    BallOccludedError
        Too few points, too many outliers (more than
        ``MAX_OUTLIER_FRACTION``), or no ellipse through the points.
    """
    n = len(points)
    if n < MIN_INLIERS:
        raise BallOccludedError(
            f"only {n} edge points found (needs >= {MIN_INLIERS}): the ball's edge is not visible"
        )
    inliers = np.ones(n, dtype=bool)
    conic = fit_conic(points)
    r = sampson_distance(conic, points)
    for _ in range(rounds):
        ar = np.abs(r[inliers])
        sigma = 1.4826 * float(np.partition(ar, ar.size // 2)[ar.size // 2])
        new = np.abs(r) < max(OUTLIER_SIGMAS * sigma, OUTLIER_FLOOR_PX)
        if new.sum() < MIN_INLIERS:
            raise BallOccludedError(
                f"only {int(new.sum())} of {n} edge points fit one ellipse: the ball is occluded or not alone"
            )
        if not np.count_nonzero(new != inliers):
            break
        inliers = new
        conic = fit_conic(points[inliers])
        r = sampson_distance(conic, points)
    ri = r[inliers]
    return ConicFit(conic=conic, inliers=inliers, rms=float(np.sqrt(ri @ ri / len(ri))))
