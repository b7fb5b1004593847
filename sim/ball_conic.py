"""The analytic image of the impostor ball: which ideal pixels to render and the hole fill.

The ball is a camera-facing textured ring (:mod:`sim.ball`) whose coverage
ramp anti-aliases the silhouette; its undrawn inside is filled with coverage 1
over the image of the ring's hole — a conic, tested at *global* ideal pixel
coordinates, so a window render and a full frame fill the same pixels. One
render pass, no supersampling: every covered pixel costs the tiny renderer
~0.2 us, so drawing only the rim keeps a close ball cheap.

A ball not entirely in front of the camera (centre less than R in front) has
no elliptic image: it is drawn as its rim only (no fill).
"""

from __future__ import annotations

import math

import numpy as np

from delta.camera import Camera
from sim.ball import RingGeometry, polygon_factor


class BallConics:
    """Conic images of circles on a ball's impostor plane, in ideal pixels of one camera.

    Parameters
    ----------
    camera : Camera
        The pinhole part (fx, fy, cx, cy) is used: these are *ideal* pixels.
    U0, V0, width, height : int
        A global ideal pixel grid (the resampler's) over which normalised
        image coordinates are tabulated once; pixels outside it are computed
        afresh (the same numbers).
    """

    def __init__(self, camera: Camera, U0: int, V0: int, width: int, height: int) -> None:
        self.camera = camera
        self._U0, self._V0 = U0, V0
        self._xs = (np.arange(U0, U0 + width, dtype=float) - camera.cx) / camera.fx
        self._ys = (np.arange(V0, V0 + height, dtype=float) - camera.cy) / camera.fy

    def cone_image(self, c_cam: np.ndarray, R: float, rho: float):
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

    def ball_box(self, c_cam: np.ndarray, R: float, geometry: RingGeometry):
        """Integer ideal-pixel box (u0, u1, v0, v1, inclusive) holding the drawn rim; or None."""
        image = self.cone_image(c_cam, R, polygon_factor() * geometry.outer)
        if image is None:
            return None
        u_lo, u_hi, v_lo, v_hi = image[1]
        # One pixel of margin for the rasteriser's sampling of the polygon edge.
        return (math.floor(u_lo) - 1, math.ceil(u_hi) + 1,
                math.floor(v_lo) - 1, math.ceil(v_hi) + 1)

    def fill_hole(
        self, ideal: np.ndarray, U0: int, V0: int, c_cam: np.ndarray, R: float,
        geometry: RingGeometry,
    ) -> None:
        """Set coverage 1 inside the image of the ball's undrawn centre (see :mod:`sim.ball`).

        Only pixels the renderer left at the clear colour are filled, so
        anything drawn in front of the ball stays. Pixels are tested at their
        global ideal coordinates, so window and full frame agree exactly.
        """
        image = self.cone_image(c_cam, R, geometry.hole_radius)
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

        Slices of the tables over the global ideal grid (the same numbers as
        computing them afresh).
        """
        origin, table = ((self._U0, self._xs) if axis == 0 else (self._V0, self._ys))
        if origin <= i0 and i1 - origin < table.size:
            return table[i0 - origin:i1 - origin + 1]
        cam = self.camera
        c, f = (cam.cx, cam.fx) if axis == 0 else (cam.cy, cam.fy)
        return (np.arange(i0, i1 + 1, dtype=float) - c) / f
