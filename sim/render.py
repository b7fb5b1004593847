"""The in-hand camera: PyBullet tiny-renderer images with distortion and sensor noise.

How a frame is made
-------------------
1. **Ideal (pinhole) render** of the region of *ideal* pixel space that the
   requested sensor window needs (bounding box of the 3x3 resampling
   footprints of its pixels), with PyBullet's ``ER_TINY_RENDERER`` and an
   off-centre projection matrix whose frustum edges sit on that region's pixel
   edges. The tiny renderer is translation invariant under such off-centre
   frusta, so a window equals the same crop of a full frame (to one grey
   level at a handful of rim pixels: the rasteriser rounds texture
   coordinates differently under different frusta).
   When the render client holds nothing visible but the tracked balls (the
   world's client: the mechanism has no visual shapes), only the balls' boxes
   are rendered — the tiny renderer pays ~30 ns per pixel plus ~0.4 us per
   textured fragment, and most of a frame is backdrop.
2. **Ball**: each ball is a camera-facing textured ring whose coverage ramp
   anti-aliases the silhouette (:mod:`sim.ball`); its undrawn inside is filled
   with coverage 1 over the image of the ring's hole (analytic conic, tested
   at global ideal pixel coordinates, so both modes fill the same pixels).
   One render pass, no supersampling: every covered pixel costs the tiny
   renderer ~0.2 us, so drawing only the rim keeps a close ball cheap.
3. **Distortion**: each sensor pixel is the mean of 3 x 3 bilinear samples of
   the ideal coverage image at its sub-pixel points mapped to ideal pixels
   (Brown model of :class:`delta.camera.Camera`; the map and the resulting
   3x3-tap weights are precomputed once per camera model,
   :func:`resampling_kernel`). Plain bilinear point sampling beats the
   distorted grid against the ideal one and biases a blob's area by up to
   6e-4 near the corners; the box cancels it (1.0e-4). Only the bounding box
   of sensor pixels that can see a drawn ideal pixel is resampled.
4. **Sensor**: grey level ``background + (ball - background) * coverage``,
   plus Gaussian read noise (``noise_sigma`` grey levels, from the
   ``numpy.random.Generator`` passed in: one 16-bit draw per pixel looked up in
   a 65536-level table of Gaussian quantiles, tails cut at 4.3 sigma), rounded
   half up and clipped to uint8.

Appearance and lighting
-----------------------
Flat lighting (ambient 1, diffuse 0, specular 0, no shadows): the ball has one
uniform colour, no shading at the limb (a shaded limb would bias any
threshold or edge detector inwards). The renderer draws the ball's rim black
to white on its white clear colour; step 4 maps white -> ``background``
(dark, default 60) and black -> ``ball_level`` (bright, default 200): a bright
ball on a plain dark backdrop, like a white ball against black cloth.
The edge is blurred by the rim ramp, a smootherstep 2–5 px wide at any depth
from ~0.13 to ~2 m (sigma = w / sqrt(28): 0.4–0.95 px), like a slightly
defocused lens; it conserves the silhouette's area, and its mid-grey contour
lies <= 4e-4 R inside the true edge (the curvature shift of a blurred edge).
There is no floor (a floor filling the view costs 50–100 ms a frame). Any
other body in the render client would appear with inverted brightness; keep
the render client for what the camera should see (by default the camera owns
its own DIRECT client: the tiny renderer pays ~0.3 us per triangle in the
client *whether in view or not*, so a robot's meshes would slow every frame).

Output: ``uint8`` grey, shape ``(window.height, window.width)``.

Limits: accuracy is specified for depths 0.3–0.8 m (measured <= 1.1e-4
radius, <= 0.005 px centre); at 0.15–0.3 m it is better, at 1–2 m (a ball
6–14 px in radius) up to 5e-4. A ball not entirely in front of the camera (centre less
than R in front) is drawn as its rim only (no fill; no elliptic image).

Pixel convention: ``(0, 0)`` is the centre of the top-left pixel. The tiny
renderer puts pixel centres at ``(i + TINY_PIXEL_OFFSET)`` in its viewport
(measured, see :data:`TINY_PIXEL_OFFSET`); the projection matrix compensates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtri

from delta.camera import BALL_RADIUS, Camera, sphere_silhouette_pixels
from delta.interfaces import Window
from sim._pybullet import pb
from sim.ball import Ball, RingGeometry, create_ball, face_camera, polygon_factor
from sim.errors import SimError

#: Sub-samples per axis of the distortion resampling box (see resampling_kernel).
RESAMPLE_SUBSAMPLES = 3
#: Default grey levels (the same as :mod:`sim.exact_render`).
BACKGROUND_LEVEL = 60.0
BALL_LEVEL = 200.0
#: Levels of the read-noise quantile table (16-bit draws).
_NOISE_LEVELS = 65536
#: Default read noise (grey levels, 1 sigma).
NOISE_SIGMA = 2.5
#: Where the tiny renderer samples pixel i along each axis, in viewport pixels
#: from the frustum's left/top edge: i + TINY_PIXEL_OFFSET (textbook: 0.5).
#: Measured: with (0.5, 0.5) a ball's centroid came out (+0.5, -0.5) px off.
TINY_PIXEL_OFFSET = (0.0, 1.0)
NEAR = 0.01
FAR = 20.0
#: Backdrop (px) around a rendered ball box (see InHandCamera._coverage_of_boxes).
BOX_PAD = 3


class RenderError(SimError, ValueError):
    """A camera render that cannot be done (bad window, bad pose, camera inside the ball)."""


class WindowError(RenderError):
    """A read-out window that is not inside the sensor."""


class BallBehindCameraError(RenderError):
    """A ball that is not entirely in front of the camera (no elliptic silhouette)."""


@dataclass(frozen=True)
class CameraPose:
    """The camera's pose in the world: ``R_world_cam`` (3x3), ``t_world_cam`` (m, (3,)).

    Camera frame: OpenCV convention (x right, y down, z along the optical axis).
    """

    R_world_cam: np.ndarray
    t_world_cam: np.ndarray

    def __post_init__(self) -> None:
        R = np.array(self.R_world_cam, dtype=float)
        t = np.array(self.t_world_cam, dtype=float)
        # Scalar checks (this runs every frame): orthonormal to 1e-6, right-handed.
        rows, eye = R.tolist(), t.tolist()
        if R.shape != (3, 3) or not _is_rotation(rows):
            raise RenderError(f"R_world_cam must be a 3x3 rotation matrix, got {rows}")
        if t.shape != (3,) or not all(map(math.isfinite, eye)):
            raise RenderError(f"t_world_cam must be 3 finite numbers (m), got {eye}")
        object.__setattr__(self, "R_world_cam", R)
        object.__setattr__(self, "t_world_cam", t)
        # The same numbers as Python floats, for the per-frame scalar geometry.
        object.__setattr__(self, "_rows", rows)
        object.__setattr__(self, "_eye", eye)

    def _camera_from_world_point(self, point: list[float]) -> tuple[float, float, float]:
        """One world point (3 floats) in the camera frame: :meth:`camera_from_world` in scalars.

        ``(p - t) @ R`` summed in numpy's order for a vector-matrix product
        (the same numbers; tested).
        """
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._rows
        tx, ty, tz = self._eye
        dx, dy, dz = point[0] - tx, point[1] - ty, point[2] - tz
        return (dx * r00 + dy * r10 + dz * r20, dx * r01 + dy * r11 + dz * r21,
                dx * r02 + dy * r12 + dz * r22)

    def camera_from_world(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> camera frame (..., 3)."""
        return (np.asarray(points, dtype=float) - self.t_world_cam) @ self.R_world_cam


def _is_rotation(rows: list[list[float]], tol: float = 1e-6) -> bool:
    """Orthonormal rows (to ``tol``) and determinant +1, in scalar arithmetic (unrolled)."""
    (a, b, c), (d, e, f), (g, h, i) = rows
    if not all(map(math.isfinite, (a, b, c, d, e, f, g, h, i))):
        return False
    if (abs(a * a + b * b + c * c - 1.0) > tol or abs(d * d + e * e + f * f - 1.0) > tol
            or abs(g * g + h * h + i * i - 1.0) > tol or abs(a * d + b * e + c * f) > tol
            or abs(a * g + b * h + c * i) > tol or abs(d * g + e * h + f * i) > tol):
        return False
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0


def view_matrix(pose: CameraPose) -> list[float]:
    """PyBullet view matrix (16 floats, column-major) for an OpenCV-convention pose.

    The OpenGL camera's axes are the OpenCV ones with y and z flipped; the
    view matrix is ``[R_gl^T, -R_gl^T t; 0 0 0 1]`` (scalar arithmetic: it runs
    every frame).
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = pose._rows
    tx, ty, tz = pose._eye
    # Row k of R_gl^T is column k of R_world_cam, times (1, -1, -1)[k].
    a0, a1, a2 = 1.0 * r00, 1.0 * r10, 1.0 * r20
    b0, b1, b2 = -1.0 * r01, -1.0 * r11, -1.0 * r21
    c0, c1, c2 = -1.0 * r02, -1.0 * r12, -1.0 * r22
    # -sum(row * t) as the built-in sum adds: ((0 + x0) + x1) + x2.
    ta = -(0 + a0 * tx + a1 * ty + a2 * tz)
    tb = -(0 + b0 * tx + b1 * ty + b2 * tz)
    tc = -(0 + c0 * tx + c1 * ty + c2 * tz)
    # Column-major: column j holds element (i, j) for i = 0..3.
    return [a0, b0, c0, 0.0, a1, b1, c1, 0.0, a2, b2, c2, 0.0, ta, tb, tc, 1.0]


def projection_matrix(
    camera: Camera, u0: int, v0: int, width: int, height: int, supersample: int = 1
) -> list[float]:
    """Off-centre projection (16 floats, column-major) for an ideal-pixel region.

    The region is ideal pixels ``u0 .. u0 + width - 1``, ``v0 .. v0 + height - 1``
    rendered at ``supersample`` x resolution; sub-pixel ``j`` along u is centred
    at ideal ``u0 - 0.5 + (j + 0.5) / supersample``, so box-averaging each
    ``s x s`` block gives ideal pixels centred on integer coordinates.
    """
    s = supersample
    W, H = width * s, height * s
    ou, ov = TINY_PIXEL_OFFSET
    # Ideal pixel coordinate of the viewport's left / top edge such that the
    # renderer's sample of sub-pixel j lands at u0 - 0.5 + (j + 0.5) / s.
    left = u0 - 0.5 + (0.5 - ou) / s
    top = v0 - 0.5 + (0.5 - ov) / s
    # x_ndc = 2 (u - left) / (W / s) - 1 with u = fx X/Z + cx (OpenCV X, Z; Z = -Z_gl).
    a = 2 * camera.fx * s / W
    b = 2 * (camera.cx - left) * s / W - 1
    # y_ndc = 1 - 2 (v - top) / (H / s) (row 0 at the top), v = fy Y/Z + cy.
    c = 2 * camera.fy * s / H
    d = 1 - 2 * (camera.cy - top) * s / H
    n, f = NEAR, FAR
    # Rows (a, 0, -b, 0), (0, c, -d, 0), (0, 0, -(f+n)/(f-n), -2fn/(f-n)), (0, 0, -1, 0),
    # written column-major (scalars: this runs every frame).
    return [a, 0.0, 0.0, 0.0,
            0.0, c, 0.0, 0.0,
            -b, -d, -(f + n) / (f - n), -1.0,
            0.0, 0.0, -2 * f * n / (f - n), 0.0]


def undistortion_map(camera: Camera) -> np.ndarray:
    """Ideal pixel coordinates of every sensor pixel centre, shape (height, width, 2)."""
    v, u = np.mgrid[0:camera.height, 0:camera.width].astype(float)
    return camera.undistort_pixels(np.stack([u, v], axis=-1))


def resampling_kernel(camera: Camera, subsamples: int = RESAMPLE_SUBSAMPLES):
    """Per sensor pixel: a 3x3 footprint in the ideal image and its weights.

    Each sensor pixel is the mean of ``subsamples^2`` bilinear samples of the
    ideal image, taken at its sub-pixel grid points mapped to ideal pixels —
    i.e. a box filter over the pixel's preimage convolved with the bilinear
    tent. Plain bilinear point sampling would beat the distorted grid against
    the ideal one (a moiré of the total weight each ideal pixel receives,
    biasing a blob's area by up to ~5e-4 near the corners); the box, matched to
    the local pixel spacing, cancels those aliases. The sub-sample positions
    use the map's local Jacobian (central differences): their error is second
    order, < 1e-4 px. All taps of one pixel fit in a 3x3 block because the
    sub-samples span < 0.6 ideal px.

    Returns
    -------
    iu, iv : ndarray of intp, shape (height, width)
        Top-left ideal pixel of each 3x3 footprint.
    weights : ndarray of float32, shape (9, height, width)
        Weights of the footprint's pixels, row-major (dv, du); they sum to 1.
    """
    m = undistortion_map(camera)
    # Jacobian d(ideal)/d(sensor) by central differences (one-sided at the border).
    ju = np.gradient(m, axis=1)  # d m / d u, shape (H, W, 2)
    jv = np.gradient(m, axis=0)
    offsets = (np.arange(subsamples) + 0.5) / subsamples - 0.5
    pts = [m + du * ju + dv * jv for dv in offsets for du in offsets]
    lo = np.floor(np.min(pts, axis=0))  # (H, W, 2): footprint's top-left
    n = m.shape[0] * m.shape[1]
    weights = np.zeros((9, n))
    pixel = np.arange(n)
    for p in pts:
        rel = (p - lo).reshape(n, 2)
        i0 = np.floor(rel).astype(np.intp)  # 0 or 1 in each axis
        f = rel - i0
        for dv, wv in ((0, 1 - f[:, 1]), (1, f[:, 1])):
            for du, wu in ((0, 1 - f[:, 0]), (1, f[:, 0])):
                # One entry per pixel per call: fancy-index += is safe here.
                weights[(i0[:, 1] + dv) * 3 + i0[:, 0] + du, pixel] += wv * wu
    weights /= len(pts)
    return (lo[..., 0].astype(np.intp), lo[..., 1].astype(np.intp),
            weights.reshape(9, *m.shape[:2]).astype(np.float32))


#: resampling_kernel results per (camera model, subsamples); Camera is frozen, hence hashable.
_KERNELS: dict[tuple[Camera, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
#: Coverage of each rendered red level k: 1 - k / 255 (float32, as computed per pixel).
_DARKNESS = 1.0 - np.arange(256, dtype=np.uint8).astype(np.float32) / 255.0
#: FootprintIndex per (camera model, subsamples).
_INDEXES: dict[tuple[Camera, int], FootprintIndex] = {}


@dataclass(frozen=True)
class FootprintIndex:
    """The resampling footprints in one fixed *global* ideal grid, for cheap window renders.

    The global grid holds every footprint of the sensor: ideal pixel
    ``(U0 + i, V0 + j)`` is flat index ``j * width + i``. A window render
    writes its ideal coverage into a zeroed buffer of that grid and gathers
    all taps with one ``take`` of :attr:`taps` — no per-frame index
    arithmetic, no clamping (what lies outside the rendered box is zero).

    Attributes
    ----------
    U0, V0, width, height : int
        Global grid origin (ideal px) and size: every footprint, plus
        :data:`BOX_PAD` px of margin all round.
    taps : ndarray of int32, shape (9, H, W)
        Flat global index of each footprint tap, in the order of the weights
        (32-bit: half the memory traffic of intp when a window's taps are
        gathered; take converts the slice it copies anyway).
    extremes : ndarray of int16, shape (4, height, width)
        Per footprint origin (top-left tap, global grid): ``(rmin, cmin,
        -rmax, -cmax)``, the extreme sensor rows / columns of the pixels with
        that origin, negated maxima so that one minimum reduces all four
        (32767 if none). Planes first: the reduction runs along contiguous rows.
    monotone : bool
        Footprint origins never decrease along a sensor row (u) nor down a
        column (v): the extremes over a sensor rectangle then lie on its edges.
    iu_t : ndarray of intp, shape (W, H)
        The footprint origins' u, transposed (contiguous columns).
    """

    U0: int
    V0: int
    width: int
    height: int
    taps: np.ndarray
    extremes: np.ndarray
    monotone: bool
    iu_t: np.ndarray

    @classmethod
    def build(cls, iu: np.ndarray, iv: np.ndarray) -> FootprintIndex:
        """From the footprint origins of :func:`resampling_kernel` (shape (H, W) each)."""
        # BOX_PAD px of margin all round: a rendered box's padding always fits.
        U0, V0 = int(iu.min()) - BOX_PAD, int(iv.min()) - BOX_PAD
        width = int(iu.max()) + 3 + BOX_PAD - U0
        height = int(iv.max()) + 3 + BOX_PAD - V0
        origin = (iv - V0) * width + (iu - U0)
        offsets = np.array([dv * width + du for dv in range(3) for du in range(3)])
        taps = (origin[None] + offsets[:, None, None]).astype(np.int32)
        rows, cols = np.indices(iu.shape, dtype=np.int32)
        if max(iu.shape) >= np.iinfo(np.int16).max:
            raise RenderError(f"sensor {iu.shape} too large for the int16 footprint index")
        extremes = np.full((4, width * height), np.iinfo(np.int16).max, np.int16)
        flat = origin.ravel()
        for k, values in enumerate((rows, cols, -rows, -cols)):
            np.minimum.at(extremes[k], flat, values.ravel().astype(np.int16))
        monotone = bool(np.all(np.diff(iu, axis=1) >= 0) and np.all(np.diff(iv, axis=0) >= 0))
        return cls(U0, V0, width, height, taps, extremes.reshape(4, height, width), monotone,
                   np.ascontiguousarray(iu.T))


class InHandCamera:
    """Renders what the in-hand camera sees.

    Parameters
    ----------
    camera : Camera
        Intrinsics (px) and Brown distortion; the image size is the sensor's.
    client : int or None
        PyBullet client to render. None (recommended): the camera opens and owns
        its own DIRECT client, holding only what the camera should see (balls
        made with :meth:`add_ball`); call :meth:`close` when done.
    noise_sigma : float
        Gaussian read noise (grey levels, 1 sigma) when an ``rng`` is given.
    background, ball_level : float
        Grey levels of the backdrop and of the ball (0–255).
    resample_subsamples : int
        Sub-samples per axis of the distortion resampling box (1 = plain
        bilinear point sampling; see :func:`resampling_kernel`).
    """

    def __init__(
        self,
        camera: Camera,
        client: int | None = None,
        noise_sigma: float = NOISE_SIGMA,
        background: float = BACKGROUND_LEVEL,
        ball_level: float = BALL_LEVEL,
        resample_subsamples: int = RESAMPLE_SUBSAMPLES,
    ) -> None:
        if not (np.isfinite(noise_sigma) and noise_sigma >= 0):
            raise RenderError(f"noise_sigma must be >= 0 grey levels, got {noise_sigma}")
        self.camera = camera
        self._owns_client = client is None
        self.client = pb.connect(pb.DIRECT) if client is None else int(client)
        self.noise_sigma = float(noise_sigma)
        self.background = float(background)
        self.ball_level = float(ball_level)
        self.balls: list[Ball] = []
        # Resampling footprints and weights for every sensor pixel, once per
        # camera model and process (~2 s for 640x480).
        key = (camera, int(resample_subsamples))
        if key not in _KERNELS:
            _KERNELS[key] = resampling_kernel(camera, int(resample_subsamples))
        self._iu, self._iv, self._weights = _KERNELS[key]
        if key not in _INDEXES:
            _INDEXES[key] = FootprintIndex.build(self._iu, self._iv)
        self._index = _INDEXES[key]
        # The global ideal grid of the window renders; all zero between renders.
        self._grid = np.zeros((self._index.height, self._index.width), dtype=np.float32)
        self._xs = (np.arange(self._index.U0, self._index.U0 + self._index.width, dtype=float)
                    - camera.cx) / camera.fx
        self._ys = (np.arange(self._index.V0, self._index.V0 + self._index.height, dtype=float)
                    - camera.cy) / camera.fy
        # Noise tables (see _sensor) and the body census behind _only_balls.
        self._bg32 = np.float32(self.background)
        p = (np.arange(_NOISE_LEVELS) + 0.5) / _NOISE_LEVELS
        self._noise = (self.noise_sigma * ndtri(p)).astype(np.float32)
        self._levels = np.clip(np.array([self.background]) + 0.5, 0, 255).astype(np.uint8)
        self._noisy_backdrop = np.clip((self._bg32 + self._noise) + np.float32(0.5), 0, 255).astype(np.uint8)
        self._gain32 = np.float32(self.ball_level - self.background)
        # Resampled coverage lies in [0, 1] (to float32 rounding): if every
        # grey level it can give, noise included, is well inside 0..255,
        # clipping is the identity and is skipped for rendered frames.
        extreme = float(np.abs(self._noise).max()) + 1.0
        self._no_clip = (min(self.background, self.ball_level) - extreme > 0
                         and max(self.background, self.ball_level) + extreme < 255)
        self._bodies_seen = -1
        self._others_visible = True
        self._rect_key: tuple[int, int, int, int] | None = None
        self._box_key: tuple | None = None
        self._box_plan = None
        self._rect: tuple[np.ndarray, np.ndarray] = ()

    # ------------------------------------------------------------ scene
    def add_ball(self, radius: float = BALL_RADIUS, position=(0.0, 0.0, 0.0)) -> Ball:
        """Create a ball in the render client and track it (anti-aliasing, impostor)."""
        ball = create_ball(self.client, radius=radius, position=position)
        self.balls.append(ball)
        self._bodies_seen = -1
        return ball

    def track_ball(self, ball: Ball) -> None:
        """Track a ball made elsewhere with :func:`sim.ball.create_ball` in this client."""
        if ball.client != self.client:
            raise RenderError(f"ball lives in client {ball.client}, the camera renders client {self.client}")
        self.balls.append(ball)
        self._bodies_seen = -1

    def close(self) -> None:
        """Disconnect the render client if the camera owns it."""
        if self._owns_client and self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1

    # ------------------------------------------------------------ truth
    def expected_silhouette(
        self, R_world_cam: np.ndarray, t_world_cam: np.ndarray, ball: Ball | None = None,
        n: int = 720,
    ) -> np.ndarray:
        """The analytic silhouette of ``ball`` (default: the first) in distorted pixels, (n, 2).

        Ground truth for scoring (what the rendered blob should match).

        Raises
        ------
        BallBehindCameraError
            If the ball is not entirely in front of the camera (its image is
            then not a closed curve; the render shows only what is in front).
        """
        if ball is None:
            if not self.balls:
                raise RenderError("no ball to project: add one with add_ball()")
            ball = self.balls[0]
        c_cam = CameraPose(R_world_cam, t_world_cam).camera_from_world(ball.position())
        if c_cam[2] <= ball.radius:
            raise BallBehindCameraError(
                f"the ball centre is at z = {c_cam[2]:.4g} m in the camera frame; it must be more "
                f"than its radius {ball.radius} m in front of the camera to have a silhouette"
            )
        return sphere_silhouette_pixels(self.camera, c_cam, ball.radius, n)

    # ------------------------------------------------------------ rendering
    def check_window(self, window: Window) -> None:
        """Raise :class:`WindowError` unless ``window`` lies inside the sensor."""
        cam = self.camera
        if (window.u0 < 0 or window.v0 < 0 or window.u0 + window.width > cam.width
                or window.v0 + window.height > cam.height):
            raise WindowError(
                f"window {window} is not inside the {cam.width}x{cam.height} sensor "
                "(use Window.around(camera, u, v, size), which keeps it on the sensor)"
            )

    def render(
        self,
        R_world_cam: np.ndarray,
        t_world_cam: np.ndarray,
        window: Window | None = None,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The sensor image of ``window`` (default: full frame).

        Parameters
        ----------
        R_world_cam : array-like, shape (3, 3)
            Camera orientation (OpenCV camera axes in world coordinates).
        t_world_cam : array-like, shape (3,)
            Camera optical centre (m, world frame).
        window : Window or None
            Read-out region; must lie inside the sensor.
        rng : numpy.random.Generator or None
            Source of the read noise; None gives the noiseless image.

        Returns
        -------
        ndarray, uint8, shape (window.height, window.width)

        Raises
        ------
        WindowError
            Window not inside the sensor.
        RenderError
            Bad pose, or the camera inside a ball.
        """
        window = Window.full(self.camera) if window is None else window
        sub, coverage = self._coverage(CameraPose(R_world_cam, t_world_cam), window)
        return self._sensor((window.height, window.width), sub, coverage, rng, rendered=True)

    def render_coverage(self, pose: CameraPose, window: Window | None = None) -> np.ndarray:
        """Noiseless distorted coverage: 1 where the ball covers a pixel, 0 on the backdrop.

        Float32, shape (window.height, window.width). See the module docstring.
        """
        window = Window.full(self.camera) if window is None else window
        sub, coverage = self._coverage(pose, window)
        out = np.zeros((window.height, window.width), dtype=np.float32)
        if sub is not None:
            out[sub] = coverage
        return out

    def sensor(self, coverage: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """Coverage (0 backdrop .. 1 ball), any shape -> uint8 grey levels with read noise."""
        coverage = np.asarray(coverage, dtype=np.float32)
        full = tuple(slice(0, n) for n in coverage.shape)
        return self._sensor(coverage.shape, full, coverage, rng)

    def _sensor(self, shape, sub, coverage, rng: np.random.Generator | None,
                rendered: bool = False) -> np.ndarray:
        """Grey levels: backdrop everywhere, ``coverage`` mapped into ``sub``; noise; uint8.

        ``rendered``: ``coverage`` is this renderer's own resampled array (in
        [0, 1], reused in place; no clipping needed if ``_no_clip``).

        Read noise comes from one uniform 16-bit draw per pixel
        (:func:`_uniform_u16`) looked up in a table of Gaussian quantiles
        (65536 levels, tails cut at 4.3 sigma): 5x cheaper than normal
        variates, and the backdrop's noisy grey levels are themselves a table
        lookup. Rounding is half up, as an ADC's.
        """
        gain = self._gain32
        if rng is None or self.noise_sigma == 0:
            out = np.full(shape, self._levels[0], dtype=np.uint8)
            if sub is not None:
                out[sub] = np.clip((gain * coverage + self._bg32) + np.float32(0.5), 0, 255)
            return out
        draw = _uniform_u16(rng, shape)
        # mode="wrap" skips take's per-index bounds check (~30 % of its cost): the
        # 16-bit draws index the 65536-entry tables exactly, nothing wraps.
        out = self._noisy_backdrop.take(draw, mode="wrap")
        if sub is not None:
            # In place, in the order ((gain c + bg) + noise) + 1/2 of the backdrop table.
            grey = self._noise.take(draw[sub], mode="wrap")
            if rendered:
                level = np.multiply(coverage, gain, out=coverage)
                level += self._bg32
            else:
                level = np.multiply(coverage, gain, dtype=np.float32) + self._bg32
            grey += level
            grey += np.float32(0.5)
            if not (rendered and self._no_clip):
                np.minimum(grey, np.float32(255), out=grey)
                np.maximum(grey, np.float32(0), out=grey)
            out[sub] = grey
        return out

    def _only_balls(self) -> bool:
        """True if the render client shows nothing but the tracked balls (cached)."""
        n = pb.getNumBodies(physicsClientId=self.client)
        if n != self._bodies_seen:
            mine = {body for ball in self.balls for body, _ in ball.variants} | {
                ball.body for ball in self.balls}
            others = [pb.getBodyUniqueId(i, physicsClientId=self.client) for i in range(n)]
            self._others_visible = any(
                pb.getVisualShapeData(b, physicsClientId=self.client)
                for b in others if b not in mine
            )
            self._bodies_seen = n
        return not self._others_visible

    def _coverage(self, pose: CameraPose, window: Window):
        """(sub-window slices, coverage there) of ``window``; (None, None) if all backdrop."""
        self.check_window(window)
        rows = slice(window.v0, window.v0 + window.height)
        cols = slice(window.u0, window.u0 + window.width)
        view = view_matrix(pose)
        centres = [ball.centre() for ball in self.balls]
        for ball, c in zip(self.balls, centres, strict=True):
            # The rims stay posed for this camera after the frame (each frame
            # poses them afresh): Ball.position must not read them back.
            ball.state.setdefault("centre", c)
        eye = pose._eye
        try:
            drawn = [face_camera(ball, c, eye, self.camera.fx)
                     for ball, c in zip(self.balls, centres, strict=True)]
            c_cams = [pose._camera_from_world_point(c) for c in centres]
            # Balls entirely behind the camera are invisible: no box needed.
            boxes = [self._ball_box(cc, ball.radius, g)
                     for ball, cc, g in zip(self.balls, c_cams, drawn, strict=True)
                     if cc[2] > -ball.radius]
            if self._only_balls() and all(b is not None for b in boxes):
                if not boxes:
                    return None, None
                return self._coverage_of_boxes(view, window, boxes, c_cams, drawn)
            U0, V0, Wr, Hr = self._ideal_region(window)
            ideal = self._render_ideal(view, U0, V0, Wr, Hr)
            for ball, cc, geometry in zip(self.balls, c_cams, drawn, strict=True):
                self._fill_hole(ideal, U0, V0, cc, ball.radius, geometry)
        except ValueError as exc:  # camera inside a ball
            raise RenderError(str(exc)) from None
        # Only sensor pixels whose footprint touches a drawn ideal pixel can be
        # non-zero: resample just their bounding box.
        iu, iv = self._iu[rows, cols], self._iv[rows, cols]
        drawn_rows = np.flatnonzero(ideal.any(axis=1))
        if drawn_rows.size == 0:
            return None, None
        drawn_cols = np.flatnonzero(ideal.any(axis=0))
        hit = ((iu <= U0 + drawn_cols[-1]) & (iu + 2 >= U0 + drawn_cols[0])
               & (iv <= V0 + drawn_rows[-1]) & (iv + 2 >= V0 + drawn_rows[0]))
        hr, hc = np.flatnonzero(hit.any(axis=1)), np.flatnonzero(hit.any(axis=0))
        if hr.size == 0:
            return None, None
        sub = (slice(hr[0], hr[-1] + 1), slice(hc[0], hc[-1] + 1))
        taps = (iv[sub] - V0) * Wr + (iu[sub] - U0)
        weights = self._weights[:, rows, cols][:, sub[0], sub[1]]
        return sub, _resample(ideal.ravel(), Wr, taps, weights)

    def _inside_ideal_region(self, window: Window, u0: int, u1: int, v0: int, v1: int) -> bool:
        """Sure that ideal box [u0, u1] x [v0, v1] lies inside :meth:`_ideal_region` (cheap test).

        Any footprint of the window bounds the region: the region starts at
        or before it and ends at or after it (+2); the corner footprints are
        the usual extremes. False only means "not sure".
        """
        r0, r1 = window.v0, window.v0 + window.height - 1
        c0, c1 = window.u0, window.u0 + window.width - 1
        iu, iv = self._iu, self._iv
        return bool(u0 >= min(iu[r0, c0], iu[r1, c0]) and u1 <= max(iu[r0, c1], iu[r1, c1]) + 2
                    and v0 >= min(iv[r0, c0], iv[r0, c1]) and v1 <= max(iv[r1, c0], iv[r1, c1]) + 2)

    def _ideal_region(self, window: Window) -> tuple[int, int, int, int]:
        """``(U0, V0, width, height)``: the ideal pixels the footprints of ``window`` cover."""
        r0, r1 = window.v0, window.v0 + window.height
        c0, c1 = window.u0, window.u0 + window.width
        iu, iv = self._iu, self._iv
        if self._index.monotone:
            # Origins grow along rows and columns: the extremes lie on the edges
            # (columns of iu read from its contiguous transpose).
            lo, hi, iu_t = np.minimum.reduce, np.maximum.reduce, self._index.iu_t
            U0, U1 = int(lo(iu_t[c0, r0:r1])), int(hi(iu_t[c1 - 1, r0:r1]))
            V0, V1 = int(lo(iv[r0, c0:c1])), int(hi(iv[r1 - 1, c0:c1]))
        else:
            U0, U1 = int(iu[r0:r1, c0:c1].min()), int(iu[r0:r1, c0:c1].max())
            V0, V1 = int(iv[r0:r1, c0:c1].min()), int(iv[r0:r1, c0:c1].max())
        return U0, V0, U1 - U0 + 3, V1 - V0 + 3

    def _coverage_of_boxes(self, view, window: Window, boxes, c_cams, drawn):
        """:meth:`_coverage` when the client holds only the balls: render their boxes alone.

        The tiny renderer pays per pixel and most of a frame is backdrop, so
        only the union box of the balls' rims (clipped to the window's ideal
        region) is rendered, with :data:`BOX_PAD` px of backdrop around it, into
        the zeroed global ideal grid (:class:`FootprintIndex`); one ``take`` of
        the precomputed taps resamples the sensor rectangle that can see it.
        Sensor pixels whose footprint misses the box are exactly backdrop.
        """
        u0, u1 = min(b[0] for b in boxes), max(b[1] for b in boxes)
        v0, v1 = min(b[2] for b in boxes), max(b[3] for b in boxes)
        key = (window, u0, u1, v0, v1)
        if key != self._box_key:
            # Pure geometry of (window, box), kept for the next frame (a
            # tracked ball's box rarely changes from one frame to the next).
            self._box_key, self._box_plan = key, self._box_plan_of(window, u0, u1, v0, v1)
        if self._box_plan is None:
            return None, None
        (u0, u1, v0, v1), sub = self._box_plan
        index, grid, pad = self._index, self._grid, BOX_PAD
        # Grid rows / columns of the padded box (the grid's margin holds the padding).
        gr, gc = v0 - index.V0, u0 - index.U0
        h, w = v1 - v0 + 1, u1 - u0 + 1
        padded = grid[gr - pad:gr + h + pad, gc - pad:gc + w + pad]
        try:
            grid[gr:gr + h, gc:gc + w] = self._render_ideal(view, u0, v0, w, h)
            for ball, cc, geometry in zip(self.balls, c_cams, drawn, strict=True):
                self._fill_hole(padded, u0 - pad, v0 - pad, cc, ball.radius, geometry)
            taps, weights = self._rect_tables(window.v0 + sub[0].start, window.v0 + sub[0].stop,
                                              window.u0 + sub[1].start, window.u0 + sub[1].stop)
            # Every tap lies inside the grid by construction: mode="wrap" (no
            # bounds check) gives the same values ~25 % faster.
            return sub, np.einsum("k...,k...->...", grid.ravel().take(taps, mode="wrap"), weights)
        finally:
            padded[...] = 0.0

    def _box_plan_of(self, window: Window, u0: int, u1: int, v0: int, v1: int):
        """The rendered box (ideal px, clipped to the window's ideal region) and the sensor slices.

        ``((u0, u1, v0, v1), sub)``, or None when nothing of the box can reach
        the window (the frame is then all backdrop).
        """
        if not self._inside_ideal_region(window, u0, u1, v0, v1):
            U0, V0, Wr, Hr = self._ideal_region(window)
            u0, u1 = max(U0, u0), min(U0 + Wr - 1, u1)
            v0, v1 = max(V0, v0), min(V0 + Hr - 1, v1)
        if u0 > u1 or v0 > v1:
            return None
        sub = self._sensor_rect(window, u0, u1, v0, v1)
        return None if sub is None else ((u0, u1, v0, v1), sub)

    def _rect_tables(self, r0: int, r1: int, c0: int, c1: int) -> tuple[np.ndarray, np.ndarray]:
        """Contiguous copies of the taps (intp) and weights of sensor rows r0:r1, columns c0:c1.

        The last rectangle's copies are kept: a tracked ball (or a still
        scene) stays on the same sensor rectangle frame after frame, and
        gathering through contiguous tables costs about half of slicing the
        sensor-wide ones afresh (fewer, longer memory runs). They are a
        cache of constant lookup tables only; every frame is rendered and
        resampled anew. The same numbers either way (einsum sums the nine
        taps in the same order for both layouts; tested).
        """
        key = (r0, r1, c0, c1)
        if self._rect_key != key:
            self._rect = (self._index.taps[:, r0:r1, c0:c1].astype(np.intp),
                          np.ascontiguousarray(self._weights[:, r0:r1, c0:c1]))
            self._rect_key = key
        return self._rect

    def _sensor_rect(self, window: Window, u0: int, u1: int, v0: int, v1: int):
        """Window slices of a sensor rectangle holding every pixel whose footprint meets [u0, u1] x [v0, v1].

        The bounding rectangle, over the whole sensor, of the pixels whose
        footprint origin lies in ``[u0 - 2, u1] x [v0 - 2, v1]`` (a 3x3
        footprint meets the box exactly then; table lookups of
        :class:`FootprintIndex`), clipped to the window: it may hold a few
        pixels that miss the box, which resample to exactly 0. None if empty.
        """
        index = self._index
        a0, a1 = max(0, u0 - 2 - index.U0), min(index.width - 1, u1 - index.U0)
        b0, b1 = max(0, v0 - 2 - index.V0), min(index.height - 1, v1 - index.V0)
        if a0 > a1 or b0 > b1:
            return None
        r0, c0, r1, c1 = np.minimum.reduce(index.extremes[:, b0:b1 + 1, a0:a1 + 1],
                                           axis=(1, 2)).tolist()
        if r0 > -r1:
            return None
        r1, c1 = -r1, -c1
        r0, r1 = max(r0, window.v0), min(r1, window.v0 + window.height - 1)
        c0, c1 = max(c0, window.u0), min(c1, window.u0 + window.width - 1)
        if r0 > r1 or c0 > c1:
            return None
        return (slice(r0 - window.v0, r1 - window.v0 + 1), slice(c0 - window.u0, c1 - window.u0 + 1))

    def _render_ideal(self, view: list[float], u0: int, v0: int, w: int, h: int, s: int = 1) -> np.ndarray:
        """Coverage (float32, (h, w)) of ideal pixels u0.., v0.. rendered at s x and box-averaged."""
        proj = projection_matrix(self.camera, u0, v0, w, h, s)
        out = pb.getCameraImage(
            w * s, h * s, view, proj, renderer=pb.ER_TINY_RENDERER, shadow=0,
            lightAmbientCoeff=1.0, lightDiffuseCoeff=0.0, lightSpecularCoeff=0.0,
            flags=pb.ER_NO_SEGMENTATION_MASK, physicsClientId=self.client,
        )
        rgb = np.asarray(out[2], dtype=np.uint8).reshape(h * s, w * s, 4)
        dark = _DARKNESS.take(rgb[..., 0], mode="wrap")  # uint8 levels: all in the table
        if s > 1:
            dark = dark.reshape(h, s, w, s).mean(axis=(1, 3))
        return dark

    def _cone_image(self, c_cam: np.ndarray, R: float, rho: float):
        """The image of a circle of radius ``rho`` on the ball's impostor plane.

        The ring sits D = sqrt(d^2 - R^2) from the eye; a circle of radius rho
        on it subtends a cone of half-angle atan(rho / D): inside,
        (x.c)^2 > |x|^2 |c|^2 cos^2. In normalised image coordinates
        x = (X, Y, 1) that is q(X, Y) < 0 for the conic Q = k I - c c^T,
        k = |c|^2 cos^2, cos^2 = D^2 / (D^2 + rho^2). Scalar arithmetic:
        numpy's per-call overhead dominates at 3x3.

        Returns
        -------
        tuple or None
            Conic coefficients (a00, a01, a11, b0, b1, f) and the ideal-pixel
            bounding box (u_min, u_max, v_min, v_max) as floats; None if the
            ball is not entirely in front of the camera.
        """
        cx, cy, cz = c_cam
        if cz <= R * 1.001:
            return None
        d2 = cx * cx + cy * cy + cz * cz
        D2 = d2 - R * R
        k = d2 * D2 / (D2 + rho * rho)
        a00, a01, a11 = k - cx * cx, -cx * cy, k - cy * cy
        b0, b1, f = -cx * cz, -cy * cz, k - cz * cz
        det = a00 * a11 - a01 * a01
        if det <= 0:
            return None
        # Ellipse centre, value of q there, and half-extents along X and Y.
        X0 = -(a11 * b0 - a01 * b1) / det
        Y0 = -(a00 * b1 - a01 * b0) / det
        f0 = f + b0 * X0 + b1 * Y0
        if f0 >= 0:
            return None
        hx, hy = math.sqrt(-f0 * a11 / det), math.sqrt(-f0 * a00 / det)
        cam = self.camera
        box = (cam.fx * (X0 - hx) + cam.cx, cam.fx * (X0 + hx) + cam.cx,
               cam.fy * (Y0 - hy) + cam.cy, cam.fy * (Y0 + hy) + cam.cy)
        return (a00, a01, a11, b0, b1, f), box

    def _ball_box(self, c_cam: np.ndarray, R: float, geometry: RingGeometry):
        """Integer ideal-pixel box (u0, u1, v0, v1, inclusive) holding the drawn rim; or None."""
        image = self._cone_image(c_cam, R, polygon_factor() * geometry.outer)
        if image is None:
            return None
        u_lo, u_hi, v_lo, v_hi = image[1]
        # One pixel of margin for the rasteriser's sampling of the polygon edge.
        return (math.floor(u_lo) - 1, math.ceil(u_hi) + 1,
                math.floor(v_lo) - 1, math.ceil(v_hi) + 1)

    def _fill_hole(
        self, ideal: np.ndarray, U0: int, V0: int, c_cam: np.ndarray, R: float,
        geometry: RingGeometry,
    ) -> None:
        """Set coverage 1 inside the image of the ball's undrawn centre (see :mod:`sim.ball`).

        Only pixels the renderer left at the clear colour are filled, so
        anything drawn in front of the ball stays. Pixels are tested at their
        global ideal coordinates, so window and full frame agree exactly.
        """
        image = self._cone_image(c_cam, R, geometry.hole_radius)
        if image is None:
            return  # not entirely in front: no elliptic image (documented limitation)
        (a00, a01, a11, b0, b1, f), (u_lo, u_hi, v_lo, v_hi) = image
        h, w = ideal.shape
        iu0, iu1 = max(U0, math.ceil(u_lo)), min(U0 + w - 1, math.floor(u_hi))
        iv0, iv1 = max(V0, math.ceil(v_lo)), min(V0 + h - 1, math.floor(v_hi))
        if iu0 > iu1 or iv0 > iv1:
            return
        x = self._normalised(iu0, iu1, 0)
        y = self._normalised(iv0, iv1, 1)
        # Broadcast column + row (cheaper than ufunc.outer; the same sums).
        q = ((a11 * y + 2 * b1) * y + f)[:, None] + (a00 * x + 2 * b0) * x
        q += (2 * a01 * y)[:, None] * x
        block = ideal[iv0 - V0:iv1 - V0 + 1, iu0 - U0:iu1 - U0 + 1]
        inside = np.less(q, 0.0)
        inside &= block == 0
        np.copyto(block, np.float32(1.0), where=inside)

    def _normalised(self, i0: int, i1: int, axis: int) -> np.ndarray:
        """Normalised image coordinates ``(i - c) / f`` of ideal pixels i0..i1 along u (0) or v (1).

        Slices of per-camera tables over the global ideal grid (the same
        numbers as computing them afresh).
        """
        origin, table = ((self._index.U0, self._xs) if axis == 0 else (self._index.V0, self._ys))
        if origin <= i0 and i1 - origin < table.size:
            return table[i0 - origin:i1 - origin + 1]
        cam = self.camera
        c, f = (cam.cx, cam.fx) if axis == 0 else (cam.cy, cam.fy)
        return (np.arange(i0, i1 + 1, dtype=float) - c) / f


def _uniform_u16(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Independent uniform 16-bit integers (0..65535), ``shape``, from ``rng``'s bit generator.

    Each raw 64-bit output of the bit generator holds four uniform 16-bit
    words: 2.5x cheaper than ``rng.integers(0, 65536, dtype=np.uint16)``
    (which draws and masks 32 bits per value), the same distribution (words
    split in the machine's byte order: reproducible on one platform).
    """
    n = math.prod(shape)
    words = rng.bit_generator.random_raw((n + 3) // 4)
    return words.view(np.uint16)[:n].reshape(shape)


def _resample(flat: np.ndarray, width: int, taps: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Apply the 3x3 resampling footprints (see :func:`resampling_kernel`).

    ``flat`` is the raveled ideal image, ``width`` columns wide; ``taps`` the
    flat index of each footprint's top-left pixel; ``weights`` (9, ...).
    One gather of all nine taps: few, large numpy calls.
    """
    offsets = np.array([0, 1, 2, width, width + 1, width + 2, 2 * width, 2 * width + 1,
                        2 * width + 2]).reshape((9,) + (1,) * taps.ndim)
    return np.einsum("k...,k...->...", flat[taps + offsets], weights)
