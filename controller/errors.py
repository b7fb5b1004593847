"""Errors of the onboard controller (estimator, servo law, tracking loop)."""

from __future__ import annotations

from delta.errors import RobotenisError


class ControllerError(RobotenisError):
    """Base class of the controller's errors."""


class ControllerSettingsError(ControllerError, ValueError):
    """A gain, limit or filter setting outside its valid range."""


class EstimatorError(ControllerError):
    """The Kalman filter was used before it was initialised, or given bad data."""
