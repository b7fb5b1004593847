"""The robust ellipse fit of :mod:`controller.vision.conic`, for many point sets at once.

The still-ball path (:mod:`controller.vision.still`) fits one ellipse per
frame, hundreds of frames at a time; ``cv2.fitEllipseDirect`` takes one set
per call, and the Python around it (Sampson distances, median, rejection
rounds) would cost more than the rest of a frame's measurement. Here every
step runs on all sets together: Fitzgibbon's direct (ellipse-specific)
least-squares fit in Halíř and Flusser's numerically stable form, on
centred and scaled points — the fit OpenCV computes (the same minimiser; it
agrees with ``cv2.fitEllipseDirect`` to that function's float32 output) —
then the same rejection rounds as :func:`controller.vision.conic.robust_fit`.
"""

from __future__ import annotations

import numpy as np

from controller.vision.conic import MIN_INLIERS, OUTLIER_FLOOR_PX, OUTLIER_SIGMAS, ConicFit
from controller.vision.errors import BallOccludedError
from controller.vision.rowstats import upper_medians

#: Inverse of the constraint matrix of 4 a c - b^2 = 1 on (a, b, c).
_C1_INV = np.array([[0.0, 0.0, 0.5], [0.0, -1.0, 0.0], [0.5, 0.0, 0.0]])


def direct_fits(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Direct least-squares ellipse of each row's points ``(x, y)`` with 0/1 weights ``w`` (N, R; px).

    Returns the conics (N, 3, 3; pixels, unit Frobenius norm, negative
    inside) and which rows gave a real ellipse (N,; bool). Rows need >= 5
    finite points; a row with a non-finite weighted point gets ``ok = False``
    and leaves the others alone.
    """
    finite = np.isfinite(x) & np.isfinite(y)
    bad = ((w != 0) & ~finite).any(axis=1)
    if bad.any() or not finite.all():
        w = np.where(bad[:, None], 0.0, w)
        x, y = np.where(finite, x, 0.0), np.where(finite, y, 0.0)
    n_w = np.maximum(w.sum(axis=1), 1.0)
    mx, my = (w * x).sum(axis=1) / n_w, (w * y).sum(axis=1) / n_w
    dx, dy = x - mx[:, None], y - my[:, None]
    scale = np.sqrt((w * (dx * dx + dy * dy)).sum(axis=1) / n_w)
    scale = np.where(scale > 0, scale, 1.0)
    xn, yn = dx / scale[:, None], dy / scale[:, None]
    d1 = np.stack([xn * xn, xn * yn, yn * yn], axis=2)  # quadratic part of the design matrix
    d2 = np.stack([xn, yn, np.ones_like(xn)], axis=2)  # linear part
    d1w, d2w = d1 * w[..., None], d2 * w[..., None]
    s1 = d1w.transpose(0, 2, 1) @ d1
    s2 = d1w.transpose(0, 2, 1) @ d2
    s3 = d2w.transpose(0, 2, 1) @ d2
    ok = (np.abs(np.linalg.det(s3)) > 1e-300) & ~bad
    s3[~ok] = np.eye(3)
    t = -np.linalg.solve(s3, s2.transpose(0, 2, 1))  # linear coefficients = t @ quadratic ones
    reduced = _C1_INV @ (s1 + s2 @ t)
    _, vecs = np.linalg.eig(reduced)
    vecs = vecs.real
    # The ellipse is the one eigenvector with 4 a c - b^2 > 0.
    cond = 4 * vecs[:, 0, :] * vecs[:, 2, :] - vecs[:, 1, :] ** 2
    k = np.argmax(cond, axis=1)
    ok &= np.take_along_axis(cond, k[:, None], axis=1)[:, 0] > 0
    a1 = np.take_along_axis(vecs, k[:, None, None], axis=2)[:, :, 0]
    a2 = (t @ a1[..., None])[..., 0]
    a, b, c = a1[:, 0], a1[:, 1], a1[:, 2]
    d, e, f = a2[:, 0], a2[:, 1], a2[:, 2]
    conic_n = np.stack([np.stack([a, b / 2, d / 2], -1), np.stack([b / 2, c, e / 2], -1),
                        np.stack([d / 2, e / 2, f], -1)], axis=1)
    # Back to pixels: x_n = (x - m) / scale, i.e. x_n = T x with T below; C = T^T C_n T.
    to_norm = np.zeros((len(x), 3, 3))
    to_norm[:, 0, 0] = to_norm[:, 1, 1] = 1.0 / scale
    to_norm[:, 0, 2], to_norm[:, 1, 2], to_norm[:, 2, 2] = -mx / scale, -my / scale, 1.0
    conic = to_norm.transpose(0, 2, 1) @ conic_n @ to_norm
    norm = np.sqrt((conic * conic).sum(axis=(1, 2)))
    # Negative inside: the quadratic part positive definite.
    sign = np.where(conic[:, 0, 0] + conic[:, 1, 1] > 0, 1.0, -1.0)
    conic *= (sign / np.where(norm > 0, norm, 1.0))[:, None, None]
    ok &= np.isfinite(conic).all(axis=(1, 2))
    return conic, ok


def _sampson(conic: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Signed Sampson distances (N, R; px) of each row's points to its row's conic."""
    ph = np.stack([x, y, np.ones_like(x)], axis=2)
    cp = ph @ conic  # (C x)^T per point (C symmetric)
    with np.errstate(invalid="ignore", divide="ignore"):  # empty slots and failed rows: masked later
        return (cp * ph).sum(axis=2) / (2 * np.hypot(cp[..., 0], cp[..., 1]))


def robust_fits(x: np.ndarray, y: np.ndarray, valid: np.ndarray,
                rounds: int = 3) -> list[ConicFit | BallOccludedError]:
    """:func:`controller.vision.conic.robust_fit` of each row's ``valid`` points (x, y: (N, R), px).

    Returns, per row, its :class:`ConicFit` (``inliers`` over the row's
    valid points, in order) or the :class:`BallOccludedError` the
    single-set fit would raise.
    """
    finite = np.isfinite(x) & np.isfinite(y)
    broken = (valid & ~finite).any(axis=1)  # as the one-set fit: no ellipse through such a set
    if broken.any():
        x, y = np.where(finite, x, 0.0), np.where(finite, y, 0.0)
    n_pts = valid.sum(axis=1)
    errors: dict[int, BallOccludedError] = {
        int(j): BallOccludedError("non-finite edge points: no ellipse through them")
        for j in np.flatnonzero(broken)}
    for j in np.flatnonzero(n_pts < MIN_INLIERS):
        errors[int(j)] = BallOccludedError(
            f"only {n_pts[j]} edge points found (needs >= {MIN_INLIERS}): the ball's edge is not visible")
    alive = (n_pts >= MIN_INLIERS) & ~broken
    inliers = valid & alive[:, None]
    conic, ok = direct_fits(x, y, inliers.astype(float))
    ar = np.abs(_sampson(conic, x, y))
    for _ in range(rounds):
        sigma = 1.4826 * upper_medians(ar, inliers)
        new = valid & (ar < np.maximum(OUTLIER_SIGMAS * sigma, OUTLIER_FLOOR_PX)[:, None]) & alive[:, None]
        n_new = new.sum(axis=1)
        for j in np.flatnonzero(alive & (n_new < MIN_INLIERS)):
            errors[int(j)] = BallOccludedError(f"only {n_new[j]} of {n_pts[j]} edge points fit one "
                                               "ellipse: the ball is occluded or not alone")
        alive &= n_new >= MIN_INLIERS
        new &= alive[:, None]
        changed = (new != inliers).any(axis=1)
        if not changed.any():
            break
        inliers = new
        refit, refit_ok = direct_fits(x[changed], y[changed], inliers[changed].astype(float))
        conic[changed], ok[changed] = refit, refit_ok
        ar[changed] = np.abs(_sampson(refit, x[changed], y[changed]))
    r2 = np.where(inliers, _sampson(conic, x, y), 0.0) ** 2
    rms = np.sqrt(r2.sum(axis=1) / np.maximum(inliers.sum(axis=1), 1))
    ok &= np.isfinite(rms)
    out: list[ConicFit | BallOccludedError] = []
    for j in range(len(x)):
        if j in errors:
            out.append(errors[j])
        elif not ok[j]:
            out.append(BallOccludedError("edge points do not lie on an ellipse"))
        else:
            out.append(ConicFit(conic=conic[j], inliers=inliers[j][valid[j]], rms=float(rms[j])))
    return out
