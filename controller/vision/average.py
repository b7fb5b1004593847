"""One ball position from N images (the paper averages 500), with its spread.

Frames whose measurement raised a :class:`VisionError`, was flagged, or lies
far from the others (more than ``OUTLIER_SIGMAS`` robust sigmas from the
median on any axis) are rejected and counted; the rest are averaged.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from controller.vision.errors import BallNotVisibleError, VisionError
from controller.vision.measure import BallMeasurement
from controller.vision.still import measure_still
from delta.camera import Camera
from delta.interfaces import Window

#: Measurements farther than this many robust sigmas from the median are rejected.
OUTLIER_SIGMAS = 5.0


@dataclass(frozen=True)
class AveragedMeasurement:
    """The mean of many measurements of a still ball.

    Attributes
    ----------
    position : ndarray, shape (3,)
        Mean ball centre (m, camera frame).
    std : ndarray, shape (3,)
        Sample standard deviation of one measurement, per axis (m, ddof=1;
        0 for a single measurement).
    sem : ndarray, shape (3,)
        Standard error of the mean, ``std / sqrt(n_used)`` (m).
    n_used : int
        Measurements averaged.
    n_rejected : int
        Frames rejected (errors, flags, outliers).
    """

    position: np.ndarray
    std: np.ndarray
    sem: np.ndarray
    n_used: int
    n_rejected: int


def robust_inliers(positions: np.ndarray, sigmas: float, floor: float) -> np.ndarray:
    """Which rows of ``positions`` (n, 3; m) lie within ``sigmas`` robust sigmas of the median on every axis.

    The robust sigma is 1.4826 times the median absolute deviation per axis,
    but at least ``floor`` (m), so that identical measurements all pass.
    """
    med = np.median(positions, axis=0)
    mad = 1.4826 * np.median(np.abs(positions - med), axis=0)
    return np.all(np.abs(positions - med) <= sigmas * np.maximum(mad, floor), axis=1)


def average_measurements(
    measurements: Sequence[BallMeasurement | np.ndarray | None], *, accept_flagged: bool = False
) -> AveragedMeasurement:
    """Average measurements (or raw positions, shape (3,)); ``None`` entries count as rejected.

    Raises
    ------
    BallNotVisibleError
        If no measurement survives the rejection.
    """
    positions, rejected = [], 0
    for m in measurements:
        if m is None:
            rejected += 1
        elif isinstance(m, BallMeasurement):
            if m.ok or accept_flagged:
                positions.append(m.position)
            else:
                rejected += 1
        else:
            positions.append(np.asarray(m, dtype=float).reshape(3))
    if not positions:
        raise BallNotVisibleError(f"none of {len(measurements)} frames gave a usable ball measurement")
    p = np.array(positions)
    # A floor (1 um) so identical noiseless measurements are not all "outliers".
    keep = robust_inliers(p, OUTLIER_SIGMAS, floor=1e-6)
    p = p[keep]
    rejected += int((~keep).sum())
    n = len(p)
    std = p.std(axis=0, ddof=1) if n > 1 else np.zeros(3)
    return AveragedMeasurement(position=p.mean(axis=0), std=std, sem=std / np.sqrt(n), n_used=n,
                               n_rejected=rejected)


def measure_many(
    images: Iterable[np.ndarray],
    camera: Camera,
    radius: float,
    method: str = "exact",
    roi: Window | None = None,
) -> AveragedMeasurement:
    """Measure each image (all from one window, of a still ball) and average.

    Frames whose measurement raises or is flagged are rejected. The frames
    are measured together (:func:`controller.vision.still.measure_still`);
    images of a ball that moves by more than about 2 px between frames need
    :func:`measure_ball` per frame and :func:`average_measurements` instead.

    Raises
    ------
    InvalidImageError
        An image of the wrong type, dtype or shape (for the whole call).
    BallNotVisibleError, MultipleBlobsError, BallTouchesBorderError
        When the images' mean shows no single ball fully in view, or no frame
        gives a usable measurement.
    """
    results = measure_still(list(images) if not isinstance(images, np.ndarray) else images,
                            camera, radius, method=method, roi=roi)
    return average_measurements([None if isinstance(r, VisionError) else r for r in results])
