"""An exact (numpy-only) renderer of the ball, for ground truth in vision tests.

Each pixel's value is ``background + (ball - background) * coverage`` where
``coverage`` is the fraction of the pixel's square (side 1 px, centred on the
integer pixel coordinate) whose *distorted* image of the viewing ray meets the
true sphere. Coverage is estimated by supersampling only the pixels the
silhouette crosses; pixels far inside or outside are exactly 1 or 0. There is
no tessellation, no lighting and no blur: the only approximation is the
``supersample**2`` sampling of edge pixels (area error per edge pixel
<= 1 / supersample, averaging out along the ~2 pi r edge pixels).

Noise is additive Gaussian (grey levels) followed by rounding and clipping to
uint8, like a real sensor's read-out.
"""

from __future__ import annotations

import numpy as np

from delta.camera import BALL_RADIUS, Camera, sphere_silhouette_pixels
from delta.interfaces import Window
from sim.sensor import BACKGROUND_LEVEL, BALL_LEVEL


def _angle_margin(rays: np.ndarray, axis: np.ndarray, cos_half: float) -> np.ndarray:
    """Signed angular distance (rad) of each unit ray outside the cone (negative inside)."""
    cosang = np.clip(rays @ axis, -1.0, 1.0)
    return np.arccos(cosang) - np.arccos(cos_half)


def _unit_rays(camera: Camera, uv: np.ndarray) -> np.ndarray:
    """Unit rays (..., 3) for distorted pixel coordinates (..., 2)."""
    xy = camera.undistort_normalized(camera.normalized_from_pixels(uv), iterations=30)
    d = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def ball_coverage(
    camera: Camera,
    center_cam: np.ndarray,
    radius: float = BALL_RADIUS,
    window: Window | None = None,
    supersample: int = 16,
) -> np.ndarray:
    """Fraction of each pixel covered by the sphere's distorted silhouette.

    Parameters
    ----------
    camera : Camera
        The camera model (intrinsics and distortion) that forms the image.
    center_cam : array-like, shape (3,)
        Sphere centre in the camera frame (m); must be in front of the camera.
    radius : float
        Sphere radius (m).
    window : Window or None
        The sensor region to render (None: the full frame).
    supersample : int
        Samples per pixel side for pixels the silhouette crosses.

    Returns
    -------
    ndarray, float64, shape (window.height, window.width)
        Coverage in [0, 1].

    Raises
    ------
    ValueError
        If the sphere is not entirely in front of the camera, the camera is
        inside it, or ``supersample`` < 1.
    """
    c = np.asarray(center_cam, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"center_cam must be 3 finite numbers (m), got {c!r}")
    dist = float(np.linalg.norm(c))
    if dist <= radius or c[2] <= radius:
        raise ValueError(f"sphere at {c.tolist()} (R = {radius} m) is not entirely in front of the camera")
    if supersample < 1:
        raise ValueError(f"supersample must be >= 1, got {supersample}")
    win = window if window is not None else Window.full(camera)
    axis = c / dist
    cos_half = float(np.sqrt(1.0 - (radius / dist) ** 2))

    coverage = np.zeros((win.height, win.width))
    # Only the silhouette's bounding box (+3 px) can be covered: the exact
    # tangent circle, projected with distortion, bounds it.
    sil = sphere_silhouette_pixels(camera, c, radius, n=720)
    u_lo = max(int(np.floor(sil[:, 0].min())) - 3, win.u0)
    u_hi = min(int(np.ceil(sil[:, 0].max())) + 3, win.u0 + win.width - 1)
    v_lo = max(int(np.floor(sil[:, 1].min())) - 3, win.v0)
    v_hi = min(int(np.ceil(sil[:, 1].max())) + 3, win.v0 + win.height - 1)
    if u_lo > u_hi or v_lo > v_hi:
        return coverage
    us = np.arange(u_lo, u_hi + 1, dtype=float)
    vs = np.arange(v_lo, v_hi + 1, dtype=float)
    uv = np.stack(np.meshgrid(us, vs), axis=-1)
    margin = _angle_margin(_unit_rays(camera, uv), axis, cos_half)
    box = (margin < 0).astype(float)
    # A pixel's corners lie within sqrt(2)/2 px of its centre; the local scale of
    # the distortion is within a factor 0.8-1.2 of fx in the image for any real
    # lens, so 1.5 px of angle (at the smaller focal length) bounds every pixel
    # the silhouette can cross.
    band = 1.5 / min(camera.fx, camera.fy)
    edge = np.abs(margin) < band
    if np.any(edge):
        n = supersample
        offs = (np.arange(n) + 0.5) / n - 0.5
        du, dv = np.meshgrid(offs, offs)
        sub = uv[edge][:, None, :] + np.stack([du.ravel(), dv.ravel()], axis=-1)[None, :, :]
        inside = _angle_margin(_unit_rays(camera, sub), axis, cos_half) < 0
        box[edge] = inside.mean(axis=1)
    coverage[v_lo - win.v0 : v_hi - win.v0 + 1, u_lo - win.u0 : u_hi - win.u0 + 1] = box
    return coverage


def render_ball(
    camera: Camera,
    center_cam: np.ndarray,
    radius: float = BALL_RADIUS,
    window: Window | None = None,
    *,
    rng: np.random.Generator | None = None,
    noise_sigma: float = 0.0,
    background: float = BACKGROUND_LEVEL,
    ball: float = BALL_LEVEL,
    supersample: int = 16,
) -> np.ndarray:
    """An 8-bit grey image of a uniform ball on a uniform background.

    Parameters
    ----------
    camera, center_cam, radius, window, supersample
        As in :func:`ball_coverage`.
    rng : numpy.random.Generator or None
        Source of the sensor noise; required when ``noise_sigma`` > 0.
    noise_sigma : float
        Standard deviation of additive Gaussian noise (grey levels).
    background, ball : float
        Grey levels of the background and of the ball (0-255).

    Returns
    -------
    ndarray, uint8, shape (window.height, window.width)
    """
    cov = ball_coverage(camera, center_cam, radius, window, supersample)
    return image_from_coverage(cov, rng=rng, noise_sigma=noise_sigma, background=background, ball=ball)


def image_from_coverage(
    coverage: np.ndarray,
    *,
    rng: np.random.Generator | None = None,
    noise_sigma: float = 0.0,
    background: float = BACKGROUND_LEVEL,
    ball: float = BALL_LEVEL,
) -> np.ndarray:
    """Grey levels from a coverage map, with optional noise; uint8, same shape.

    Splitting this from :func:`ball_coverage` lets a benchmark render the
    (slow) exact coverage once and draw many noise realisations from it.

    Raises
    ------
    ValueError
        If ``noise_sigma`` > 0 and no ``rng`` is given, or it is negative.
    """
    if noise_sigma < 0:
        raise ValueError(f"noise_sigma must be >= 0 grey levels, got {noise_sigma}")
    img = background + (ball - background) * np.asarray(coverage, dtype=float)
    if noise_sigma > 0:
        if rng is None:
            raise ValueError("noise_sigma > 0 needs a numpy.random.Generator (rng=...)")
        img = img + rng.normal(0.0, noise_sigma, size=img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
