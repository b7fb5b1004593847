"""Ball measurement from camera images: :func:`measure_ball` and N-image averaging.

``measure_ball(image, camera, radius, method="exact"|"paper"|"naive", roi=None)``
returns a :class:`BallMeasurement` (``.position``: ball centre in the camera
frame, m) or raises a :class:`VisionError` — never a silently wrong number.
``measure_still`` measures many frames of a still ball together (faster per
frame); ``measure_many`` averages them into one position with its spread.
"""

from controller.vision.average import AveragedMeasurement, average_measurements, measure_many
from controller.vision.errors import (
    BallNotVisibleError,
    BallOccludedError,
    BallTouchesBorderError,
    InvalidImageError,
    MultipleBlobsError,
    UnknownMethodError,
    VisionError,
)
from controller.vision.measure import METHODS, BallMeasurement, measure_ball, undistort_points
from controller.vision.still import measure_still

__all__ = [
    "METHODS",
    "AveragedMeasurement",
    "BallMeasurement",
    "BallNotVisibleError",
    "BallOccludedError",
    "BallTouchesBorderError",
    "InvalidImageError",
    "MultipleBlobsError",
    "UnknownMethodError",
    "VisionError",
    "average_measurements",
    "measure_ball",
    "measure_many",
    "measure_still",
    "undistort_points",
]
