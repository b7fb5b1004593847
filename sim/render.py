"""The in-hand camera: PyBullet tiny-renderer images with distortion and sensor noise.

How a frame is made
-------------------
1. **Ideal (pinhole) render** of the region of *ideal* pixel space that the
   requested sensor window needs (the window's distorted pixels undistorted,
   bounding box + 1 px), with PyBullet's ``ER_TINY_RENDERER`` and an
   off-centre projection matrix whose frustum edges sit on that region's pixel
   edges. The tiny renderer is translation invariant under such off-centre
   frusta, so a window is pixel-identical to the same crop of a full frame.
2. **Ball anti-aliasing**: the tiny renderer samples one point per pixel, and a
   binary edge biases the ball's apparent size by up to ~0.3 %. Each ball's
   bounding box (from its analytic ellipse, in ideal pixels) is rendered again
   at ``s`` x resolution, ``s = ceil(SUPERSAMPLE_RADIUS / r_px)`` (so the ball
   is always ~SUPERSAMPLE_RADIUS sub-pixels in radius and the cost per ball is
   about constant), box-averaged and pasted over. The box is chosen from the
   ball alone (not the window), so both render modes paste the same pixels.
3. **Distortion**: each sensor pixel centre is mapped to ideal pixels
   (Brown model of :class:`delta.camera.Camera`, undistortion precomputed once
   for the whole sensor) and the ideal coverage image is sampled bilinearly.
4. **Sensor**: grey level ``background + (ball - background) * coverage``,
   plus Gaussian read noise (``noise_sigma`` grey levels, from the
   ``numpy.random.Generator`` passed in), rounded and clipped to uint8.

Appearance and lighting
-----------------------
Flat lighting (ambient 1, diffuse 0, specular 0, no shadows): the ball has one
uniform colour, no shading at the limb, so a threshold at the mid grey level
finds its true edge. The renderer draws the (black) ball on its white clear
colour; step 4 maps white -> ``background`` (dark, default 60) and black ->
``ball_level`` (bright, default 200): a bright ball on a plain dark backdrop,
like a white ball against black cloth. There is no floor (a floor filling the
view costs 50–100 ms a frame). Any other body in the render client would
appear with inverted brightness; keep the render client for what the camera
should see (by default the camera owns its own DIRECT client: the tiny
renderer pays ~0.3 us per triangle in the client *whether in view or not*, so
a robot's meshes would slow every frame).

Output: ``uint8`` grey, shape ``(window.height, window.width)``.

Pixel convention: ``(0, 0)`` is the centre of the top-left pixel. The tiny
renderer puts pixel centres at ``(i + TINY_PIXEL_OFFSET)`` in its viewport
(measured, see :data:`TINY_PIXEL_OFFSET`); the projection matrix compensates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from delta.camera import BALL_RADIUS, Camera, sphere_ellipse
from delta.interfaces import Window
from sim.ball import Ball, create_ball, face_camera, move_ball
from sim.errors import SimError

#: Sub-pixel radius the ball's supersampled pass aims at: s = ceil(this / r_px).
SUPERSAMPLE_RADIUS = 48.0
#: Upper bound on the supersampling factor.
MAX_SUPERSAMPLE = 8
#: Default grey levels (the same as :mod:`sim.exact_render`).
BACKGROUND_LEVEL = 60.0
BALL_LEVEL = 200.0
#: Default read noise (grey levels, 1 sigma).
NOISE_SIGMA = 2.5
#: Where the tiny renderer samples pixel i along each axis, in viewport pixels
#: from the frustum's left/top edge: i + TINY_PIXEL_OFFSET (textbook: 0.5).
TINY_PIXEL_OFFSET = (0.0, 1.0)
NEAR = 0.01
FAR = 20.0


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
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise RenderError(f"R_world_cam must be a 3x3 rotation matrix, got {R.tolist()}")
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise RenderError(f"t_world_cam must be 3 finite numbers (m), got {t.tolist()}")
        object.__setattr__(self, "R_world_cam", R)
        object.__setattr__(self, "t_world_cam", t)

    def camera_from_world(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> camera frame (..., 3)."""
        return (np.asarray(points, dtype=float) - self.t_world_cam) @ self.R_world_cam


def view_matrix(pose: CameraPose) -> list[float]:
    """PyBullet view matrix (16 floats, column-major) for an OpenCV-convention pose."""
    # OpenGL camera axes: x right, y up, z backwards = OpenCV axes with y, z flipped.
    R_world_gl = pose.R_world_cam * np.array([1.0, -1.0, -1.0])
    V = np.eye(4)
    V[:3, :3] = R_world_gl.T
    V[:3, 3] = -R_world_gl.T @ pose.t_world_cam
    return V.T.ravel().tolist()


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
    P = np.array([
        [a, 0.0, -b, 0.0],
        [0.0, c, -d, 0.0],
        [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
        [0.0, 0.0, -1.0, 0.0],
    ])
    return P.T.ravel().tolist()


def undistortion_map(camera: Camera) -> np.ndarray:
    """Ideal pixel coordinates of every sensor pixel centre, shape (height, width, 2)."""
    v, u = np.mgrid[0:camera.height, 0:camera.width].astype(float)
    return camera.undistort_pixels(np.stack([u, v], axis=-1))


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
    """

    def __init__(
        self,
        camera: Camera,
        client: int | None = None,
        noise_sigma: float = NOISE_SIGMA,
        background: float = BACKGROUND_LEVEL,
        ball_level: float = BALL_LEVEL,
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
        self._map = undistortion_map(camera)
        # Ideal-pixel extent of the whole sensor: supersampled ball boxes are
        # clipped to it (mode independent, so window == crop of full frame).
        self._ideal_extent = (
            int(np.floor(self._map[..., 0].min())) - 1, int(np.ceil(self._map[..., 0].max())) + 1,
            int(np.floor(self._map[..., 1].min())) - 1, int(np.ceil(self._map[..., 1].max())) + 1,
        )

    # ------------------------------------------------------------ scene
    def add_ball(self, radius: float = BALL_RADIUS, position=(0.0, 0.0, 0.0)) -> Ball:
        """Create a ball in the render client and track it (anti-aliasing, impostor)."""
        ball = create_ball(self.client, radius=radius, position=position)
        self.balls.append(ball)
        return ball

    def track_ball(self, ball: Ball) -> None:
        """Track a ball made elsewhere with :func:`sim.ball.create_ball` in this client."""
        if ball.client != self.client:
            raise RenderError(f"ball lives in client {ball.client}, the camera renders client {self.client}")
        self.balls.append(ball)

    def close(self) -> None:
        """Disconnect the render client if the camera owns it."""
        if self._owns_client and self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1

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
        coverage = self.render_coverage(CameraPose(R_world_cam, t_world_cam), window)
        return self.sensor(coverage, rng)

    def sensor(self, coverage: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """Coverage (0 background .. 1 ball) -> uint8 grey levels with read noise."""
        img = self.background + (self.ball_level - self.background) * coverage
        if rng is not None and self.noise_sigma > 0:
            img = img + self.noise_sigma * rng.standard_normal(img.shape, dtype=np.float32)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def render_coverage(self, pose: CameraPose, window: Window | None = None) -> np.ndarray:
        """Noiseless distorted "darkness" image: 1 where the ball covers a pixel, 0 on the backdrop.

        Float32, shape (window.height, window.width). See the module docstring.
        """
        cam = self.camera
        window = Window.full(cam) if window is None else window
        self.check_window(window)
        pix = self._map[window.v0:window.v0 + window.height, window.u0:window.u0 + window.width]
        U0 = int(np.floor(pix[..., 0].min()))
        V0 = int(np.floor(pix[..., 1].min()))
        Wr = int(np.floor(pix[..., 0].max())) - U0 + 2
        Hr = int(np.floor(pix[..., 1].max())) - V0 + 2
        view = view_matrix(pose)
        centres = [ball.position() for ball in self.balls]
        try:
            for ball, c in zip(self.balls, centres, strict=True):
                face_camera(ball, c, pose.t_world_cam)
            ideal = self._render_ideal(view, U0, V0, Wr, Hr, 1)
            for ball, c in zip(self.balls, centres, strict=True):
                self._paste_supersampled(ideal, U0, V0, view, pose, c, ball.radius)
        except ValueError as exc:  # camera inside a ball
            raise RenderError(str(exc)) from None
        finally:
            for ball, c in zip(self.balls, centres, strict=True):
                move_ball(ball.client, ball.body, c)
        return _bilinear(ideal, pix[..., 0] - U0, pix[..., 1] - V0)

    def _render_ideal(self, view: list[float], u0: int, v0: int, w: int, h: int, s: int) -> np.ndarray:
        """Coverage (float32, (h, w)) of ideal pixels u0.., v0.. rendered at s x and box-averaged."""
        proj = projection_matrix(self.camera, u0, v0, w, h, s)
        out = pb.getCameraImage(
            w * s, h * s, view, proj, renderer=pb.ER_TINY_RENDERER, shadow=0,
            lightAmbientCoeff=1.0, lightDiffuseCoeff=0.0, lightSpecularCoeff=0.0,
            flags=pb.ER_NO_SEGMENTATION_MASK, physicsClientId=self.client,
        )
        rgb = np.asarray(out[2], dtype=np.uint8).reshape(h * s, w * s, 4)
        dark = 1.0 - rgb[..., 0].astype(np.float32) / 255.0
        if s > 1:
            dark = dark.reshape(h, s, w, s).mean(axis=(1, 3))
        return dark

    def _paste_supersampled(
        self, ideal: np.ndarray, U0: int, V0: int, view: list[float], pose: CameraPose,
        center_world: np.ndarray, radius: float,
    ) -> None:
        c_cam = pose.camera_from_world(center_world)
        if c_cam[2] <= radius * 1.001:
            return  # not entirely in front: the tiny renderer's own clipping is all we do
        e = sphere_ellipse(self.camera, c_cam, radius)
        s = int(min(MAX_SUPERSAMPLE, max(1, np.ceil(SUPERSAMPLE_RADIUS / e.equivalent_radius))))
        if s == 1:
            return
        lo_u, hi_u, lo_v, hi_v = self._ideal_extent
        bu0 = max(lo_u, int(np.floor(e.center[0] - e.semi_major)) - 1)
        bu1 = min(hi_u, int(np.ceil(e.center[0] + e.semi_major)) + 1)
        bv0 = max(lo_v, int(np.floor(e.center[1] - e.semi_major)) - 1)
        bv1 = min(hi_v, int(np.ceil(e.center[1] + e.semi_major)) + 1)
        # Intersect with the region actually needed; render the whole box so the
        # pasted pixels do not depend on the region (window vs full frame).
        iu0, iu1 = max(bu0, U0), min(bu1, U0 + ideal.shape[1] - 1)
        iv0, iv1 = max(bv0, V0), min(bv1, V0 + ideal.shape[0] - 1)
        if iu0 > iu1 or iv0 > iv1:
            return
        box = self._render_ideal(view, bu0, bv0, bu1 - bu0 + 1, bv1 - bv0 + 1, s)
        ideal[iv0 - V0:iv1 - V0 + 1, iu0 - U0:iu1 - U0 + 1] = box[iv0 - bv0:iv1 - bv0 + 1,
                                                                 iu0 - bu0:iu1 - bu0 + 1]


def _bilinear(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``img`` at (x, y) (column, row; inside [0, w-1) x [0, h-1))."""
    h, w = img.shape
    x0 = np.floor(x).astype(np.intp)
    y0 = np.floor(y).astype(np.intp)
    fx = (x - x0).astype(np.float32)
    fy = (y - y0).astype(np.float32)
    flat = img.ravel()
    i = y0 * w + x0
    top = flat[i] * (1 - fx) + flat[i + 1] * fx
    bottom = flat[i + w] * (1 - fx) + flat[i + w + 1] * fx
    return top * (1 - fy) + bottom * fy
