"""Baseline ball measurement (``method="naive"``): depth from apparent size, centre from centroid.

``Z = f R / r`` with ``r = sqrt(a b)`` the equivalent radius (px) of the
ellipse fitted to the undistorted edge points, and the centre's direction
through that ellipse's centre. It ignores that a sphere's image is neither
centred on the projection of its centre nor of size ``f R / Z`` off the
optical axis: the benefit of the paper's and the exact method over it shows
what those effects cost.
"""

from __future__ import annotations

import numpy as np

from delta.camera import Camera, Ellipse


def measure_naive(ellipse_px: Ellipse, camera: Camera, radius: float) -> np.ndarray:
    """Ball centre (m, camera frame, shape (3,)) from the ideal-pixel ellipse."""
    f = np.sqrt(camera.fx * camera.fy)
    z = f * radius / ellipse_px.equivalent_radius
    x = (ellipse_px.center[0] - camera.cx) / camera.fx * z
    y = (ellipse_px.center[1] - camera.cy) / camera.fy * z
    return np.array([x, y, z])
