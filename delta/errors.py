"""The project's exception hierarchy.

Every package roots its errors in :class:`RobotenisError`, so the command line
can turn any of them into one clear line and exit code 2. Messages name the
value, the limit and what to do next.
"""


class RobotenisError(Exception):
    """Base of every error the robotenis packages raise on purpose."""


class DeltaError(RobotenisError):
    """An error of the robot model (``delta``)."""


class InvalidParamsError(DeltaError, ValueError):
    """A parameter set or parameter file that fails validation."""


class UnreachablePoseError(DeltaError, ValueError):
    """A Cartesian point or joint triple outside the robot's workspace."""


class CameraModelError(DeltaError, ValueError):
    """Invalid camera intrinsics or a point the camera cannot image."""
