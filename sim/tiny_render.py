"""The ideal (pinhole) image of the PyBullet scene, drawn by the tiny renderer.

:class:`CameraPose` (OpenCV-convention camera pose), the PyBullet view and
off-centre projection matrices for a region of *ideal* pixel space, and
:func:`render_ideal`: one ``ER_TINY_RENDERER`` pass that returns the ball's
coverage of those pixels (0 backdrop .. 1 ball). The tiny renderer is
translation invariant under such off-centre frusta, so a region equals the
same crop of a full frame (to one grey level at a handful of rim pixels).

Flat lighting (ambient 1, diffuse 0, specular 0, no shadows): the ball has one
uniform colour, no shading at the limb. The renderer draws the ball's rim
black to white on its white clear colour: coverage is ``1 - red / 255``.

Pixel convention: ``(0, 0)`` is the centre of the top-left pixel. The tiny
renderer puts pixel centres at ``(i + TINY_PIXEL_OFFSET)`` in its viewport
(measured, see :data:`TINY_PIXEL_OFFSET`); the projection matrix compensates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from delta.camera import Camera
from sim._pybullet import pb
from sim.errors import RenderError

#: Where the tiny renderer samples pixel i along each axis, in viewport pixels
#: from the frustum's left/top edge: i + TINY_PIXEL_OFFSET (textbook: 0.5).
#: Measured: with (0.5, 0.5) a ball's centroid came out (+0.5, -0.5) px off.
TINY_PIXEL_OFFSET = (0.0, 1.0)
NEAR = 0.01
FAR = 20.0
#: Coverage of each rendered red level k: 1 - k / 255 (float32, as computed per pixel).
_DARKNESS = 1.0 - np.arange(256, dtype=np.uint8).astype(np.float32) / 255.0


@dataclass(frozen=True)
class CameraPose:
    """The camera's pose in the world: ``R_world_cam`` (3x3), ``t_world_cam`` (m, (3,)).

    Camera frame: OpenCV convention (x right, y down, z along the optical axis).
    ``eye`` holds ``t_world_cam`` as three Python floats, for the per-frame
    scalar geometry.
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
        object.__setattr__(self, "eye", eye)

    def camera_from_world_point(self, point: list[float]) -> tuple[float, float, float]:
        """One world point (3 floats) in the camera frame: :meth:`camera_from_world` in scalars.

        ``(p - t) @ R`` summed in numpy's order for a vector-matrix product
        (the same numbers; tested).
        """
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._rows
        tx, ty, tz = self.eye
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
    tx, ty, tz = pose.eye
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



def render_ideal(
    client: int, camera: Camera, view: list[float], u0: int, v0: int, w: int, h: int, s: int = 1
) -> np.ndarray:
    """Coverage (float32, (h, w)) of ideal pixels u0.., v0.. rendered at s x and box-averaged.

    ``client`` is the PyBullet client to draw, ``view`` its :func:`view_matrix`.
    """
    proj = projection_matrix(camera, u0, v0, w, h, s)
    out = pb.getCameraImage(
        w * s, h * s, view, proj, renderer=pb.ER_TINY_RENDERER, shadow=0,
        lightAmbientCoeff=1.0, lightDiffuseCoeff=0.0, lightSpecularCoeff=0.0,
        flags=pb.ER_NO_SEGMENTATION_MASK, physicsClientId=client,
    )
    rgb = np.asarray(out[2], dtype=np.uint8).reshape(h * s, w * s, 4)
    dark = _DARKNESS.take(rgb[..., 0], mode="wrap")  # uint8 levels: all in the table
    if s > 1:
        dark = dark.reshape(h, s, w, s).mean(axis=(1, 3))
    return dark
