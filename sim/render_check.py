"""Self-check of the in-hand camera: the rendered ball against the analytic sphere.

Method (independent of the controller's vision)
-----------------------------------------------
For each test pose the ball is rendered without noise, in full-frame and in
window mode, and the image's **coverage moments** are compared with the true
distorted silhouette's:

* image: coverage ``w = (I - background) / (ball - background)`` per pixel (no
  threshold), area ``A = sum w`` (px^2) and centroid ``sum w (u, v) / A`` (px);
* truth: the silhouette curve of :func:`delta.camera.sphere_silhouette_pixels`
  (the exact tangent circle projected with the lens distortion, 2000 points)
  as a polygon: shoelace area and centroid. The inscribed polygon's area
  deficit is ``(2 pi / n)^2 / 6`` = 1.6e-6, negligible.

Why the comparison is unbiased: the rendered coverage integrates to the
silhouette's area by construction (the rim ramp is area-matched, the bilinear
resampling weights sum to 1 and are symmetric), so the zeroth and first
moments are those of the true silhouette up to (a) the sampling error of a
smooth ramp on the pixel grid (what we want to measure), (b) the variation
of the distortion's Jacobian over the ~2 px blur (second order, ~1e-6) and
(c) uint8 rounding (<= 0.5 / 140 coverage per pixel, averaging out). No
ellipse fit or edge detector is involved, so no bias of one leaks in.

Reported: ``ball_centre_error_max_px`` (max distance between the centroids),
``ball_radius_error_max_rel`` (max ``|sqrt(A / A_true) - 1|``), per mode, plus
the largest difference between a window and the same crop of the full frame.
"""

from __future__ import annotations

import numpy as np

from delta.camera import BALL_RADIUS, Camera, sphere_silhouette_pixels
from delta.interfaces import Window
from sim.render import InHandCamera

#: Depths (m, along the optical axis) of the test grid.
CHECK_DEPTHS = (0.3, 0.45, 0.6, 0.8)
#: Fractions of the way from the image centre to its edges for the test grid
#: (0 = centre, 1 = the ball touching the edge): centre, edge midpoints, corners.
CHECK_OFFSETS = ((0, 0), (0.9, 0), (-0.9, 0), (0, 0.9), (0, -0.9),
                 (0.9, 0.9), (-0.9, 0.9), (0.9, -0.9), (-0.9, -0.9))


def polygon_moments(points: np.ndarray) -> tuple[float, np.ndarray]:
    """Area (>= 0) and centroid (2,) of a closed polygon (n, 2), by the shoelace formula."""
    x, y = points[:, 0], points[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = cross.sum() / 2
    centroid = np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6 * area)
    return float(abs(area)), centroid


def image_moments(image: np.ndarray, window: Window, background: float, ball: float):
    """Coverage area (px^2) and centroid (2,) in full-sensor pixels of a noiseless image."""
    w = (image.astype(float) - background) / (ball - background)
    v, u = np.mgrid[0:image.shape[0], 0:image.shape[1]]
    area = float(w.sum())
    centroid = np.array([(w * (u + window.u0)).sum(), (w * (v + window.v0)).sum()]) / area
    return area, centroid


def check_poses(camera: Camera, rng: np.random.Generator, n_random: int = 8,
                depths=CHECK_DEPTHS, radius: float = BALL_RADIUS) -> np.ndarray:
    """Ball centres (m, camera frame), shape (n, 3): a grid over FOV x depth plus random ones.

    Each centre is placed so the whole ball (and its blur) is on the sensor.
    """
    def place(frac_u, frac_v, z):
        r_px = camera.fx * radius / z + 6  # ball radius + margin (px)
        u = camera.cx + frac_u * (camera.width / 2 - r_px)
        v = camera.cy + frac_v * (camera.height / 2 - r_px)
        xy = camera.undistort_normalized(camera.normalized_from_pixels(np.array([u, v])))
        return np.array([xy[0] * z, xy[1] * z, z])

    grid = [place(fu, fv, z) for z in depths for fu, fv in CHECK_OFFSETS]
    lo, hi = min(depths), max(depths)
    extra = [place(*rng.uniform(-1, 1, 2), rng.uniform(lo, hi)) for _ in range(n_random)]
    return np.array(grid + extra)


def check_rendering(camera: Camera, rng: np.random.Generator, n_random: int = 8,
                    depths=CHECK_DEPTHS, radius: float = BALL_RADIUS, **renderer_options) -> dict:
    """Rendered ball vs analytic silhouette over the field of view and depth.

    Parameters
    ----------
    camera : Camera
        The camera model to render with.
    rng : numpy.random.Generator
        Draws the ``n_random`` extra poses (the renders themselves are noiseless).
    n_random : int
        Random poses added to the 9 x len(depths) grid.
    depths : sequence of float
        Grid depths (m); random poses are drawn within their range.
    radius : float
        Ball radius (m).
    **renderer_options
        Passed to :class:`sim.render.InHandCamera` (e.g. ``resample_subsamples``).

    Returns
    -------
    dict
        ``ball_centre_error_max_px``, ``ball_radius_error_max_rel`` (both modes),
        ``full`` / ``window`` breakdowns (max, mean radius error = bias, RMS
        centre error), ``window_vs_full_crop_max_grey``, ``n_poses`` and the
        ``method``.
    """
    renderer = InHandCamera(camera, **renderer_options)
    try:
        ball = renderer.add_ball(radius)
        R, t = np.eye(3), np.zeros(3)  # world = camera frame
        errors = {"full": ([], []), "window": ([], [])}
        crop_diff = 0
        poses = check_poses(camera, rng, n_random, depths, radius)
        for c in poses:
            ball.move(c)
            area_true, centre_true = polygon_moments(sphere_silhouette_pixels(camera, c, radius, n=2000))
            r_px = np.sqrt(area_true / np.pi)
            size = max(96, int(np.ceil(2 * r_px + 16)))
            full = renderer.render(R, t)
            window = Window.around(camera, centre_true[0], centre_true[1], size)
            win = renderer.render(R, t, window=window)
            crop = full[window.v0:window.v0 + window.height, window.u0:window.u0 + window.width]
            crop_diff = max(crop_diff, int(np.abs(win.astype(int) - crop).max()))
            for mode, img, w in (("full", full, Window.full(camera)), ("window", win, window)):
                area, centre = image_moments(img, w, renderer.background, renderer.ball_level)
                errors[mode][0].append(float(np.linalg.norm(centre - centre_true)))
                errors[mode][1].append(float(np.sqrt(area / area_true) - 1))
    finally:
        renderer.close()
    out: dict = {}
    for mode, (ce, re) in errors.items():
        ce, re = np.array(ce), np.array(re)
        out[mode] = {
            "ball_centre_error_max_px": float(ce.max()),
            "ball_centre_error_rms_px": float(np.sqrt(np.mean(ce**2))),
            "ball_radius_error_max_rel": float(np.abs(re).max()),
            "ball_radius_error_mean_rel": float(re.mean()),
        }
    out["ball_centre_error_max_px"] = max(out[m]["ball_centre_error_max_px"] for m in errors)
    out["ball_radius_error_max_rel"] = max(out[m]["ball_radius_error_max_rel"] for m in errors)
    out["window_vs_full_crop_max_grey"] = crop_diff
    out["n_poses"] = len(poses)
    out["depth_range_m"] = [float(min(depths)), float(max(depths))]
    out["method"] = ("noiseless renders; coverage-weighted area and centroid of the image vs "
                     "shoelace area and centroid of the analytic distorted silhouette")
    return out
