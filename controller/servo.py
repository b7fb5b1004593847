"""The image-based control law, Cartesian saturation and the joint mapping.

Image features of the ball (camera frame, OpenCV convention):
``s = (x, y, Z)`` with ``x = X/Z``, ``y = Y/Z`` the ball centre in normalised
image coordinates and ``Z`` its depth (from the apparent size). The desired
features put the ball on the optical axis at distance ``Z*``:
``s* = (0, 0, Z*)``.

The Delta's platform only translates, so the camera twist is a translation
``v_c`` (camera frame). For a ball moving at ``v_b`` the features change as
``ds/dt = L(s) (v_c - v_b)`` with the point-feature interaction matrix

``L = [[-1/Z, 0, x/Z], [0, -1/Z, y/Z], [0, 0, -1]]``.

Asking the error ``e = s - s*`` to decay as ``de/dt = -lambda e`` gives the
law used here (feedforward of the estimated ball velocity plus a feedback of
the feature error through ``L^-1``):

``v_c = v_b_hat - lambda L^-1 (s - s*)``.

The platform velocity is ``R_robot_cam v_c``; it is saturated in acceleration
then speed (:class:`CartesianLimits`) and mapped to joints through the
inverse kinematics and Jacobian *of the parameter set in use*
(:func:`joint_reference`) — the path by which kinematic errors reach the
tracking error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.errors import ControllerSettingsError
from delta.errors import UnreachablePoseError
from delta.kinematics import elbow_tangents, ik, leg_vectors
from delta.params import DeltaParams
from delta.workspace import boundary_margin, within_joint_limits

#: The RoboTenis end effector's limits (section I of the paper).
MAX_SPEED = 6.0  # m/s
MAX_ACCEL = 58.0  # m/s^2


def features(c_cam: np.ndarray) -> np.ndarray:
    """Image features ``(x, y, Z)`` of a ball centre ``c_cam`` (m, camera frame), shape (3,)."""
    c = np.asarray(c_cam, dtype=float)
    return np.array([c[0] / c[2], c[1] / c[2], c[2]])


def interaction_matrix(s: np.ndarray) -> np.ndarray:
    """``L(s)`` (3x3): ``ds/dt = L (v_camera - v_ball)``, translations in the camera frame."""
    x, y, Z = s
    return np.array([[-1.0 / Z, 0.0, x / Z], [0.0, -1.0 / Z, y / Z], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class ServoLaw:
    """``v_c = v_b_hat - gain L^-1 (s - s*)`` with ``s* = (0, 0, distance)``.

    Attributes
    ----------
    gain : float
        lambda (1/s): the rate at which the feature error decays.
    distance : float
        Desired ball depth Z* (m).
    """

    gain: float = 20.0
    distance: float = 0.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gain) and self.gain >= 0):
            raise ControllerSettingsError(f"gain must be >= 0 (1/s), got {self.gain!r}")
        if not (math.isfinite(self.distance) and self.distance > 0):
            raise ControllerSettingsError(f"distance must be > 0 (m), got {self.distance!r}")

    @property
    def desired(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.distance])

    def feature_error(self, c_cam: np.ndarray) -> np.ndarray:
        """``s - s*`` for the ball at ``c_cam`` (normalised, normalised, m)."""
        return features(c_cam) - self.desired

    def camera_velocity(self, c_cam: np.ndarray, v_ball_cam: np.ndarray) -> np.ndarray:
        """Camera velocity (m/s, camera frame) for the ball at ``c_cam`` moving at ``v_ball_cam``."""
        s = features(c_cam)
        e = s - self.desired
        return np.asarray(v_ball_cam, dtype=float) - self.gain * np.linalg.solve(interaction_matrix(s), e)


@dataclass(frozen=True)
class CartesianLimits:
    """Platform speed (m/s) and acceleration (m/s^2) limits, and a workspace margin (m)."""

    max_speed: float = MAX_SPEED
    max_accel: float = MAX_ACCEL
    singularity_margin: float = 0.03

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_accel"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ControllerSettingsError(f"{name} must be positive and finite, got {v!r}")
        if not (math.isfinite(self.singularity_margin) and self.singularity_margin >= 0):
            raise ControllerSettingsError(
                f"singularity_margin must be >= 0 (m), got {self.singularity_margin!r}")

    def saturate(self, v_new: np.ndarray, v_prev: np.ndarray, dt: float) -> tuple[np.ndarray, bool]:
        """Limit the change of velocity over ``dt`` then the speed; returns (v, saturated).

        Both limits act on the vector norm, so the direction of the change
        (resp. the velocity) is kept.
        """
        v_new = np.asarray(v_new, dtype=float)
        v_prev = np.asarray(v_prev, dtype=float)
        saturated = False
        dv = v_new - v_prev
        max_dv = self.max_accel * dt
        n = float(np.linalg.norm(dv))
        if n > max_dv:
            dv *= max_dv / n
            saturated = True
        v = v_prev + dv
        speed = float(np.linalg.norm(v))
        if speed > self.max_speed:
            v *= self.max_speed / speed
            saturated = True
        return v, saturated

    def margin(self, params: DeltaParams, P: np.ndarray) -> float:
        """Distance (m) of P to the workspace boundary; -inf if unreachable or past a joint limit.

        Only the boundary (serial) singularity is checked each cycle: it is
        cheap (closed form) and is what a tracking motion runs into; the
        parallel singularity of a Delta lies far outside the tracking volume
        and costs seven inverse kinematics per check.
        """
        try:
            q = ik(params, P)
        except UnreachablePoseError:
            return -math.inf
        if not within_joint_limits(params, q):
            return -math.inf
        return float(np.min(boundary_margin(params, P)))

    def allowed(self, params: DeltaParams, P: np.ndarray) -> bool:
        """Whether the platform may go to P (m): reachable, joint limits, boundary margin."""
        return self.margin(params, P) >= self.singularity_margin


def joint_reference(params: DeltaParams, P: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint reference (rad) and rate (rad/s) for the platform at P (m) moving at v (m/s).

    ``q = ik(params, P)``, ``qd = J(params, q)^-1 v``: the model in use. The
    inverse Jacobian is applied leg by leg from the implicit form of eq. (1)
    (``L_i . v = (L_i . dB_i/dtheta_i) qd_i``, see
    :func:`delta.kinematics.jacobian`) at the known P — no forward kinematics
    and no 3x3 solve per cycle.

    Raises
    ------
    UnreachablePoseError
        Outside the workspace, or at a serial singularity (a forearm
        perpendicular to its elbow's motion).
    """
    q = ik(params, P)
    L = leg_vectors(params, q, P)
    d = np.sum(L * elbow_tangents(params, q), axis=-1)
    if np.any(np.abs(d) < 1e-9):
        raise UnreachablePoseError(f"P = {np.asarray(P).tolist()} m is at a serial singularity: "
                                   "a joint rate would be unbounded; keep away from the workspace edge")
    qd = (L @ np.asarray(v, dtype=float)) / d
    return q, qd
