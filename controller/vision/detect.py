"""Find the ball's blob and its sub-pixel edge points in a camera image.

Pipeline (all in the pixels of the given image, offsets added at the end):

1. Validate the image (uint8, grey (H, W) or RGB (H, W, 3), matching the
   window) and convert RGB to grey.
2. Coarse detection on a downsampled copy (full frames only): the background
   level is the median of the image's outer frame of pixels, the polarity
   (bright ball on dark ground or the reverse) is the side of the larger
   excursion, the blob is the largest connected component beyond half that
   excursion. No excursion -> :class:`BallNotVisibleError`; a second
   component of comparable size -> :class:`MultipleBlobsError`.
3. In a small patch around the blob, *local* levels: background from the
   patch's outer frame, foreground from the blob's core; threshold at the
   middle, outer contour (``cv2.findContours``), initial ellipse
   from its moments. A contour touching the image edge ->
   :class:`BallTouchesBorderError`.
4. Sub-pixel edges: rays from the ellipse centre, sampled across the expected
   edge with one vectorised ``cv2.remap`` (bilinear); on each ray the
   outermost crossing of that ray's own (inside + outside) / 2 level locates
   the edge, and the integral of the normalised profile around it places it
   to a small fraction of a pixel; a curvature term undoes the inward shift
   that blur gives a curved edge. Rays whose levels are far from the others'
   (a specular spot, an occluder, a neighbouring object) are dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from controller.vision.errors import (
    BallNotVisibleError,
    BallTouchesBorderError,
    InvalidImageError,
    MultipleBlobsError,
)
from delta.camera import Camera
from delta.interfaces import Window

#: Minimum ball/background contrast (grey levels) for a detection.
MIN_CONTRAST = 20.0
#: Minimum contrast in units of the background noise (robust sigma).
MIN_CONTRAST_SIGMAS = 8.0
#: A second blob at least this fraction of the largest one's area is "another ball".
SECOND_BLOB_FRACTION = 0.05
#: Smallest apparent ball radius (px) the sub-pixel edge finder is built for.
MIN_RADIUS_PX = 4.0
#: Half-length (px) of each edge profile either side of the initial ellipse.
PROFILE_HALF_LENGTH = 5.0
#: Largest half-width (samples) of the window the edge "ink" is integrated
#: over, and the one the spread is measured in: 3 px, enough for spreads up to
#: sigma ~1 px (the PyBullet renderer's far-ball rim ramp measures 1.3 px^2;
#: ink and variance converge from +-3 px on).
EDGE_WINDOW_SAMPLES = 12
#: The window actually used spans +-this many spreads (sigma, measured)...
EDGE_WINDOW_SIGMAS = 3.5
#: ...but at least +-2 px (8 samples), as for a sharp, area-sampled edge.
EDGE_WINDOW_MIN_SAMPLES = 8
#: Variance (px^2) of the blur between the scene and the sampled profiles of
#: an ideal area-sampling sensor: pixel area (box, 1/12) plus bilinear
#: interpolation (tent, 1/6). The default measures it from the image instead.
EDGE_BLUR_VARIANCE = 1.0 / 12.0 + 1.0 / 6.0
#: Spacing (px) of the samples along a profile.
PROFILE_STEP = 0.25
_STEPS = np.arange(-PROFILE_HALF_LENGTH, PROFILE_HALF_LENGTH + 1e-9, PROFILE_STEP)
_WINDOW_OFFSETS = np.arange(2 * EDGE_WINDOW_SAMPLES + 2)
_WINDOW_MIDS = (_WINDOW_OFFSETS[:-1] + 0.5) * PROFILE_STEP
#: Rays whose inside level differs from its neighbours' (or whose outside level
#: differs from the background) by more than this fraction of the contrast are
#: dropped (specular spot, occluder).
LEVEL_OUTLIER_FRACTION = 0.15


@dataclass(frozen=True)
class EdgeScan:
    """The ball's edge as found in one image.

    Attributes
    ----------
    points : ndarray, shape (n, 2)
        Sub-pixel edge points in *distorted* full-sensor pixels.
    n_rays : int
        Rays cast; ``n_rays - len(points)`` were dropped.
    polarity : int
        +1 for a ball brighter than the background, -1 for darker.
    background, foreground : float
        Local grey levels around and inside the blob.
    noise_sigma : float
        Robust estimate of the background noise (grey levels).
    blob_center : ndarray, shape (2,)
        Centroid of the thresholded blob (distorted full-sensor px).
    blob_radius : float
        sqrt(area / pi) of the thresholded blob (px).
    blur_variance : float
        Variance (px^2) of the edge spread used for the curvature correction.
    """

    points: np.ndarray
    n_rays: int
    polarity: int
    background: float
    foreground: float
    noise_sigma: float
    blob_center: np.ndarray
    blob_radius: float
    blur_variance: float


def as_grey(image: np.ndarray, camera: Camera, roi: Window | None) -> np.ndarray:
    """Validate ``image`` and return it as a C-contiguous uint8 (H, W) array.

    Raises
    ------
    InvalidImageError
        Wrong type, dtype or shape, or a shape that does not match ``roi``
        (or the camera's full frame when ``roi`` is None), or a window that
        does not lie on the sensor.
    """
    if not isinstance(image, np.ndarray):
        raise InvalidImageError(f"image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise InvalidImageError(f"image must be uint8 (as the camera delivers it), got dtype {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 3:
        grey = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    elif image.ndim == 2:
        grey = np.ascontiguousarray(image)
    else:
        raise InvalidImageError(f"image must have shape (H, W) or (H, W, 3), got {image.shape}")
    win = roi if roi is not None else Window.full(camera)
    if grey.shape != (win.height, win.width):
        where = (
            "the window" if roi is not None else "the camera's full frame (pass roi=Window(...) for a crop)"
        )
        raise InvalidImageError(
            f"image shape {grey.shape} does not match {where}: expected ({win.height}, {win.width})"
        )
    if win.u0 < 0 or win.v0 < 0 or win.u0 + win.width > camera.width or win.v0 + win.height > camera.height:
        raise InvalidImageError(f"window {win} does not lie on the {camera.width}x{camera.height} sensor")
    if min(grey.shape) < 8:
        raise InvalidImageError(f"image {grey.shape} is too small to hold a ball (needs >= 8x8 px)")
    return grey


@lru_cache(maxsize=32)
def _frame_index(h: int, w: int) -> np.ndarray:
    """Flat indices of the outer one-pixel frame of an (h, w) C-ordered array."""
    inner = np.arange(1, h - 1) * w
    idx = np.concatenate([np.arange(w), (h - 1) * w + np.arange(w), inner, inner + (w - 1)])
    idx.setflags(write=False)
    return idx


def _frame_pixels(img: np.ndarray) -> np.ndarray:
    """The outer one-pixel frame of a 2-D array, as a flat array (one gather)."""
    if not img.flags.c_contiguous:
        return np.concatenate([img[0], img[-1], img[1:-1, 0], img[1:-1, -1]])
    return img.ravel()[_frame_index(*img.shape)]


def _median(values: np.ndarray) -> float:
    """Median (upper middle element for an even count): ``np.median`` costs 6x more here."""
    n = values.size
    return float(np.partition(values, n // 2)[n // 2])


def _levels(img: np.ndarray) -> tuple[float, float, int, float]:
    """Background level, noise sigma, polarity and excursion (grey levels) of ``img``.

    The background is read from the image's outer frame of pixels, which a
    ball that is fully in view does not touch, even when it fills most of a
    small window.
    """
    frame = _frame_pixels(img)  # uint8: its median is a grey level, exact
    bg = _median(frame)
    # 1.4826 MAD: the Gaussian sigma; a floor of 0.5 for noiseless images.
    sigma = max(1.4826 * _median(np.abs(frame - bg)), 0.5)
    lo, hi, _, _ = cv2.minMaxLoc(img)
    if hi - bg >= bg - lo:
        return bg, sigma, 1, hi - bg
    return bg, sigma, -1, bg - lo


def _blobs(img: np.ndarray, level: float, polarity: int) -> list[np.ndarray]:
    """Outer contours of the regions beyond ``level`` (brighter if polarity > 0), largest first."""
    mode = cv2.THRESH_BINARY if polarity > 0 else cv2.THRESH_BINARY_INV
    _, mask = cv2.threshold(img, level, 255, mode)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if len(contours) > 1:
        contours = sorted(contours, key=lambda c: -cv2.contourArea(c) - len(c))
    return list(contours)


def _coarse_blob(grey: np.ndarray) -> tuple[tuple[int, int, int, int], int, float, float, np.ndarray, float]:
    """Bounding box (x, y, w, h) of the ball's blob in ``grey``.

    Also returns the polarity, background level and noise sigma of the
    (possibly downsampled) search image, the blob's contour in it and the
    excursion (grey levels) of the most extreme pixel from the background.
    """
    h, w = grey.shape
    # Subsample big images (every 4th pixel) so the whole-frame search stays
    # cheap: a ball >= 8 px across still covers >= 4 samples, and the noise
    # is far below the detection threshold. The fine work is done at full
    # resolution in a patch around the blob.
    k = 4 if min(h, w) >= 160 else 1
    small = np.ascontiguousarray(grey[::k, ::k]) if k > 1 else grey
    bg, sigma, polarity, excursion = _levels(small)
    need = max(MIN_CONTRAST, MIN_CONTRAST_SIGMAS * sigma)
    if excursion < need:
        lo, hi, _, _ = cv2.minMaxLoc(grey)
        kind = "uniform" if hi - lo < 1 else "low-contrast"
        raise BallNotVisibleError(
            f"no ball in view: {kind} image (grey {lo:.0f}..{hi:.0f}, background {bg:.0f}); "
            f"a ball needs >= {need:.0f} grey levels of contrast"
        )
    # A third of the excursion: a specular spot brighter than the ball must
    # not hide the ball's body.
    contours = _blobs(small, bg + polarity * max(excursion / 3, need / 2), polarity)
    if not contours:
        raise BallNotVisibleError("no ball in view: no blob beyond the background level")
    areas = [max(cv2.contourArea(c), 1.0) for c in contours[:2]]
    if len(areas) > 1 and areas[1] >= max(SECOND_BLOB_FRACTION * areas[0], 2):
        raise MultipleBlobsError(
            f"{len(contours)} blobs in view (areas ~{areas[0] * k * k:.0f} and "
            f"~{areas[1] * k * k:.0f} px^2): which is the ball is ambiguous; "
            "measure in a window around the expected ball"
        )
    x, y, bw, bh = (int(v) * k for v in cv2.boundingRect(contours[0]))
    return (x, y, bw + k, bh + k), polarity, bg, sigma, contours[0], excursion


#: Trapezoid-rule weights of the widest integration window (2 * EDGE_WINDOW_SAMPLES + 2 samples).
_N_WINDOW = 2 * EDGE_WINDOW_SAMPLES + 2


#: Integration half-widths (samples) the edge window can take.
_WDW_RANGE = range(EDGE_WINDOW_MIN_SAMPLES, EDGE_WINDOW_SAMPLES + 1)


def _window_weights() -> np.ndarray:
    """Weights (float64, shape (_N_WINDOW, n_wdw + 3)) turning a ray's widest window into moments.

    The window's samples are taken *outermost first*. Columns: the
    trapezoid-rule "ink" (in samples) over the central ``2 wdw + 2`` samples
    for each ``wdw`` in ``_WDW_RANGE``, then the sums ``sum_i drop_i m_i^p``
    (p = 0, 1, 2) of the profile's drop per sample (``drop_i = seg_i -
    seg_(i+1)``, inner samples first) times the power of the drop's position
    ``m_i`` (px, from the window's innermost sample), rewritten as weights on
    the samples themselves (summation by parts), so one matrix product gives
    all of them. The drop columns sum to zero, so a constant level does not
    change them; the ink columns sum to ``2 wdw + 1``.
    """
    w = np.zeros((_N_WINDOW, len(_WDW_RANGE) + 3))
    for j, wdw in enumerate(_WDW_RANGE):
        lo = EDGE_WINDOW_SAMPLES - wdw
        w[lo : lo + 2 * wdw + 2, j] = 1.0
        w[lo, j] = w[lo + 2 * wdw + 1, j] = 0.5
    for p in range(3):
        mp = _WINDOW_MIDS**p
        w[:-1, len(_WDW_RANGE) + p] += mp
        w[1:, len(_WDW_RANGE) + p] -= mp
    out = np.ascontiguousarray(w[::-1])  # outermost sample first, as the profiles are
    out.setflags(write=False)
    return out


_WEIGHTS = _window_weights()


def _profile_variance(moments: np.ndarray, edge: np.ndarray) -> float:
    """Median over rays of the edge spread's variance (px^2) in the integration window.

    ``moments`` holds each ray's drop sums ``sum drop m^p`` (p = 0, 1, 2,
    columns; see :func:`_window_weights`) and ``edge`` the edge's distance
    from the window's first sample (px). The spread function is the drop of
    the profile per sample; its second moment about the edge is the variance
    of the blur (optics, pixel area, renderer anti-aliasing) plus that of the
    bilinear sampling.
    """
    s0 = moments[:, 0]
    var = (moments[:, 2] - edge * (2 * moments[:, 1] - edge * s0)) / np.maximum(s0, 1e-6)
    # The step itself spreads over one sample: remove its own variance.
    return max(_median(var) - PROFILE_STEP**2 / 12, 0.0)


@lru_cache(maxsize=64)
def _ray_table(n_rays: int) -> tuple[np.ndarray, ...]:
    """Per-ray constants of ``n_rays`` equally spaced rays (all read-only).

    Returns the directions ``(cos t, sin t)`` (2, n), ``cos 2t`` and
    ``sin 2t`` (n,) and the sample offsets along each ray in x and y,
    *outermost first* (``_STEPS[::-1] * cos t``, ``... * sin t``, float32,
    shape (2, n, len(_STEPS))): the remap maps are these plus each ray's
    point on the initial ellipse.
    """
    t = np.linspace(0.0, 2 * np.pi, n_rays, endpoint=False)
    dirs = np.array([np.cos(t), np.sin(t)])
    c2, s2 = np.cos(2 * t), np.sin(2 * t)
    offsets = (_STEPS[::-1][None, None, :] * dirs[:, :, None]).astype(np.float32)
    out = (dirs, c2, s2, offsets)
    for arr in out:
        arr.setflags(write=False)
    return out


_LEVELS = np.zeros((2, len(_STEPS)))
_LEVELS[0, -4:] = 0.25  # inside: the innermost 4 samples (last, outermost first)
_LEVELS[1, :4] = 0.25  # outside: the outermost 4
#: Per polarity: the weights giving (inside, outside) levels, signed so that the ball is brighter.
_SIGNED_LEVELS = {1: _LEVELS, -1: -_LEVELS}
_LOCAL_KERNEL = np.full(9, 1 / 9)


def scan_edges(
    grey: np.ndarray,
    offset: tuple[int, int] = (0, 0),
    n_rays: int | None = None,
    blur_variance: float | None = None,
) -> EdgeScan:
    """Sub-pixel edge points of the single ball in ``grey``.

    Parameters
    ----------
    grey : ndarray, uint8, shape (H, W)
        A validated grey image (see :func:`as_grey`).
    offset : (int, int)
        Full-sensor pixel (u0, v0) of ``grey[0, 0]``.
    n_rays : int or None
        Number of rays; None picks about one per pixel of circumference.
    blur_variance : float or None
        Variance (px^2) of the image blur plus bilinear sampling, for the
        curvature correction of the edge; None measures it from the edge
        profiles themselves (their second moment), so the correction fits
        whatever optics or renderer made the image.

    Raises
    ------
    BallNotVisibleError, MultipleBlobsError, BallTouchesBorderError
        See the module docstring.
    """
    (bx, by, bw, bh), polarity, bg, sigma, contour, excursion = _coarse_blob(grey)
    h, w = grey.shape
    if min(h, w) >= 160:
        # Full frame: local levels and contour in a patch around the blob.
        pad = 6 + max(bw, bh) // 8
        x0, y0 = max(bx - pad, 0), max(by - pad, 0)
        patch = grey[y0 : min(by + bh + pad, h), x0 : min(bx + bw + pad, w)]
        ring = _frame_pixels(patch).astype(np.float32)
        bg = _median(ring)
        sigma = 1.4826 * _median(np.abs(ring - bg))
        lo, hi, _, _ = cv2.minMaxLoc(patch)
        excursion = hi - bg if polarity > 0 else bg - lo
        contours = _blobs(patch, bg + polarity * excursion / 3, polarity)
        if not contours:
            raise BallNotVisibleError("no ball in view: the blob vanished at full resolution")
        contour = contours[0]
    else:
        # A window is already local: its frame is the blob's neighbourhood and
        # the search found the contour at full resolution.
        x0 = y0 = 0
        patch = grey
    cx0, cy0, cw, ch = cv2.boundingRect(contour)
    u_lo, v_lo = cx0 + x0, cy0 + y0
    if u_lo == 0 or v_lo == 0 or u_lo + cw >= w or v_lo + ch >= h:
        raise BallTouchesBorderError(
            f"the ball's blob (pixels {offset[0] + u_lo}..{offset[0] + u_lo + cw - 1} x "
            f"{offset[1] + v_lo}..{offset[1] + v_lo + ch - 1}) touches the image edge: it is cut "
            "off; move the window or wait until the ball is fully in view"
        )
    m = cv2.moments(contour)
    if len(contour) < 5 or m["m00"] < np.pi * MIN_RADIUS_PX**2:
        raise BallNotVisibleError(
            f"the blob is too small for a ball (area {m['m00']:.1f} px^2, "
            f"needs a radius >= {MIN_RADIUS_PX} px)"
        )
    # Initial ellipse from the blob's second moments (a filled ellipse has
    # variance semi_axis^2 / 4 along each axis): 6x cheaper than fitEllipse.
    ecx, ecy = m["m10"] / m["m00"], m["m01"] / m["m00"]
    cxx, cyy, cxy = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    half_tr, diff = (cxx + cyy) / 2, math.hypot((cxx - cyy) / 2, cxy)
    d1, d2 = 4 * math.sqrt(half_tr + diff), 4 * math.sqrt(max(half_tr - diff, 1e-12))  # diameters
    phi = 0.5 * math.atan2(2 * cxy, cxx - cyy)  # direction of the major axis
    # Foreground: the blob core (inner 40 % of the ellipse), robust to a specular spot.
    core = patch[int(ecy - d2 / 5) : int(ecy + d2 / 5) + 1, int(ecx - d1 / 5) : int(ecx + d1 / 5) + 1]
    fg = _median(core.ravel()) if core.size else bg + polarity * excursion

    # Rays from the ellipse centre, sampled across the expected edge.
    semi_a, semi_b = d1 / 2, d2 / 2
    if n_rays is None:
        n_rays = min(max(int(math.pi * (semi_a + semi_b)), 48), 256)
    dirs, c2, s2, offsets = _ray_table(n_rays)
    # The initial ellipse in polar form about its centre: r^-2 = (cos(t - phi) / a)^2 +
    # (sin(t - phi) / b)^2, written with cos 2(t - phi) (one table, fewer array ops).
    ia2, ib2 = 1.0 / (semi_a * semi_a), 1.0 / (semi_b * semi_b)
    cos2 = c2 * math.cos(2 * phi) + s2 * math.sin(2 * phi)  # cos 2(t - phi)
    r_exp = 1.0 / np.sqrt((ia2 + ib2) / 2 + ((ia2 - ib2) / 2) * cos2)
    # One remap over all rays, samples outermost first (so the outermost
    # crossing is the *first* one, a contiguous argmax).
    on_ellipse = r_exp * dirs + np.array([[ecx], [ecy]])  # (2, n)
    maps = offsets + on_ellipse.astype(np.float32)[:, :, None]
    prof = cv2.remap(patch, maps[0], maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    prof = prof.astype(np.float64)
    n = prof.shape[1]
    # Levels with the ball's polarity (+: ball brighter), (2, n); the
    # normalised profile (prof - outside) / (inside - outside) does not depend on it.
    inside, outside = _SIGNED_LEVELS[polarity] @ prof.T
    contrast = polarity * (fg - bg)
    span = inside - outside
    # Drop rays whose levels are off (specular spot, occluder, neighbour).
    # (inside levels against their neighbours' so that smooth shading passes).
    local = np.convolve(np.concatenate([inside[-4:], inside, inside[:4]]), _LOCAL_KERNEL, mode="valid")
    tol = LEVEL_OUTLIER_FRACTION * contrast
    # 0 outside .. 1 inside, with each ray's own levels (robust to shading):
    # the first (outermost) sample above the half level, found on the raw
    # profile against each ray's half level.
    span_c = np.maximum(span, 1e-3)
    half = outside + 0.5 * span_c
    above = prof > half[:, None] if polarity > 0 else prof < (-half)[:, None]
    kr = np.argmax(above, axis=1)  # no crossing: 0, which fails the window check below
    wmax = EDGE_WINDOW_SAMPLES
    good = ((np.abs(inside - local) < tol) & (np.abs(outside - polarity * bg) < tol) & (span > 0.5 * contrast)
            & (kr > wmax) & (kr < n - wmax))
    rows = np.flatnonzero(good)
    kr = kr[rows]
    # The widest window around each crossing (outermost sample first) and
    # its moments (see _window_weights), normalised afterwards (they are
    # linear in the profile): 0 outside .. 1 inside, each ray's own levels.
    # (a strided view of every window position; indexing it copies only the rows' windows)
    windows = np.ndarray((len(prof), n - _N_WINDOW + 1, _N_WINDOW), prof.dtype, prof,
                         strides=(prof.strides[0], prof.strides[1], prof.strides[1]))
    seg = windows[rows, kr - (wmax + 1)]
    mom = seg @ _WEIGHTS
    inv_span = polarity / span_c[rows]  # 1 / (raw inside - raw outside)
    # (Polarity folded in: raw profiles go with raw levels.)
    out_rows = polarity * outside[rows]
    # The edge is where a sharp step would put the same "ink": the integral of
    # the normalised profile over a window around the crossing (trapezoid
    # rule). Unlike the half-level crossing it has no error that depends on
    # the edge's sub-pixel phase (up to 0.09 px for box-sampled pixels).
    # First over the widest window, to measure the edge's spread...
    j_max = len(_WDW_RANGE) - 1
    if blur_variance is None:
        ink = PROFILE_STEP * (mom[:, j_max] - (2 * wmax + 1) * out_rows) * inv_span
        blur_variance = _profile_variance(mom[:, j_max + 1 :] * inv_span[:, None], ink)
    # ...then over +-EDGE_WINDOW_SIGMAS spreads: wide enough to hold all the
    # ink, no wider (every extra sample adds noise).
    wdw = int(min(max(math.ceil(EDGE_WINDOW_SIGMAS * math.sqrt(blur_variance) / PROFILE_STEP),
                      EDGE_WINDOW_MIN_SAMPLES), wmax))
    ink = PROFILE_STEP * (mom[:, wdw - EDGE_WINDOW_MIN_SAMPLES] - (2 * wdw + 1) * out_rows) * inv_span
    # The window starts (n - 1 - kr) - wdw samples (inwards) from the ray's first sample.
    rr = r_exp[rows]
    r_ink = rr + (ink + ((n - 1 - wdw) * PROFILE_STEP - PROFILE_HALF_LENGTH) - PROFILE_STEP * kr)
    # Blur moves a curved edge inwards by var / (2 rho), rho the radius of
    # curvature (of the initial ellipse, at the ray's point): put it back.
    # rho = (r^2 (a^2 sin^2(t - phi) / b^2 + b^2 cos^2(t - phi) / a^2))^1.5 / (a b).
    ab, ba = semi_a / semi_b, semi_b / semi_a
    u = rr * rr * ((ab * ab + ba * ba) / 2 + ((ba * ba - ab * ab) / 2) * cos2[rows])
    r_edge = r_ink + (0.5 * blur_variance * semi_a * semi_b) / (u * np.sqrt(u))
    pts = np.empty((len(rows), 2))
    pts[:, 0] = r_edge * dirs[0][rows] + (ecx + x0 + offset[0])
    pts[:, 1] = r_edge * dirs[1][rows] + (ecy + y0 + offset[1])
    return EdgeScan(
        points=pts,
        blur_variance=float(blur_variance),
        n_rays=n_rays,
        polarity=polarity,
        background=bg,
        foreground=fg,
        noise_sigma=sigma,
        blob_center=np.array([ecx + x0 + offset[0], ecy + y0 + offset[1]]),
        blob_radius=float(np.sqrt(m["m00"] / np.pi)),
    )
