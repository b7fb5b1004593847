"""The per-frame visual tracking loop (placeholder: settings only, loop lands next)."""

from __future__ import annotations

from dataclasses import dataclass

from delta.camera import BALL_RADIUS


@dataclass(frozen=True)
class TrackerSettings:
    """Everything the tracking controller is tuned with — identical for every parameter set.

    Attributes
    ----------
    gain : float
        Visual-loop gain lambda (1/s) on the image-feature error.
    latency_periods : int
        Capture -> processing -> actuation delay in camera periods.
    distance : float
        Desired ball distance along the optical axis (m).
    """

    gain: float = 20.0
    latency_periods: int = 2
    distance: float = 0.5
    ball_radius: float = BALL_RADIUS
    vision_method: str = "exact"
