"""The RoboTenis Delta robot's model: parameters, kinematics, camera. Pure numpy/scipy."""

from delta.errors import (
    CameraModelError,
    DeltaError,
    InvalidParamsError,
    RobotenisError,
    UnreachablePoseError,
)
from delta.params import DeltaParams

__all__ = [
    "CameraModelError",
    "DeltaError",
    "DeltaParams",
    "InvalidParamsError",
    "RobotenisError",
    "UnreachablePoseError",
]
