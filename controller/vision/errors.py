"""Errors of the ball measurement, rooted in :class:`controller.errors.ControllerError`.

Each one means "this frame gives no trustworthy ball position": callers that
average many frames count them as rejected frames.
"""

from __future__ import annotations

from controller.errors import ControllerError


class VisionError(ControllerError):
    """Base class of the ball-measurement errors."""


class InvalidImageError(VisionError, ValueError):
    """The image is not a uint8 grey (H, W) or RGB (H, W, 3) array matching the camera/window."""


class BallNotVisibleError(VisionError):
    """No blob stands out from the background (empty, uniform, all-black or all-white frame)."""


class MultipleBlobsError(VisionError):
    """More than one ball-sized blob in view: which one is the ball is ambiguous."""


class BallTouchesBorderError(VisionError):
    """The ball's silhouette reaches the edge of the image (or window): it is cut off."""


class BallOccludedError(VisionError):
    """Too much of the silhouette is not an ellipse (occluded, merged or not a sphere)."""


class UnknownMethodError(VisionError, ValueError):
    """A measurement method name that is not one of the implemented ones."""
