"""The image-based law, the interaction matrix, saturation and the joint mapping."""

import numpy as np
import pytest

from controller.errors import ControllerSettingsError
from controller.servo import (
    MAX_ACCEL,
    MAX_SPEED,
    CartesianLimits,
    ServoLaw,
    features,
    interaction_matrix,
    joint_reference,
)
from delta import DeltaParams
from delta.kinematics import fk, jacobian


def test_interaction_matrix_matches_finite_differences():
    """ds/dt = L (v_cam - v_ball): move the camera by v dt (ball still), h = 1e-7 s."""
    c = np.array([0.05, -0.03, 0.45])
    v_cam = np.array([0.3, -0.2, 0.5])
    h = 1e-7
    # the ball seen from a camera that moved by v h sits at c - v h
    fd = (features(c - v_cam * h) - features(c + v_cam * h)) / (2 * h)
    # central differences of a smooth rational function: error O(h^2) ~ 1e-12,
    # rounding ~ eps / h ~ 1e-9
    assert np.allclose(interaction_matrix(features(c)) @ v_cam, fd, atol=1e-7)


def test_law_decays_the_feature_error_exponentially():
    """Integrating the law on a still ball: e(t) = e0 exp(-lambda t) to first order."""
    law = ServoLaw(gain=10.0, distance=0.5)
    c = np.array([0.04, 0.02, 0.55])  # ball relative to camera
    dt = 1e-4
    for _ in range(1000):  # 0.1 s
        c = c - law.camera_velocity(c, np.zeros(3)) * dt
    e0 = law.feature_error(np.array([0.04, 0.02, 0.55]))
    # Euler with lambda dt = 1e-3: relative error ~ lambda^2 t dt / 2 = 5e-4
    assert np.allclose(law.feature_error(c), e0 * np.exp(-1.0), rtol=2e-3, atol=1e-9)


def test_feedforward_alone_keeps_a_centred_ball_centred():
    law = ServoLaw(gain=30.0, distance=0.5)
    v_ball = np.array([0.3, -0.1, 0.2])
    assert np.allclose(law.camera_velocity(np.array([0, 0, 0.5]), v_ball), v_ball)


def test_saturation_limits_speed_and_acceleration():
    lim = CartesianLimits()
    dt = 1 / 120
    v, sat = lim.saturate(np.array([10.0, 0, 0]), np.zeros(3), dt)
    assert sat
    assert np.linalg.norm(v) == pytest.approx(MAX_ACCEL * dt)
    v_prev = np.array([5.9, 0.0, 0.0])
    v, sat = lim.saturate(np.array([7.0, 0.3, 0]), v_prev, dt)
    assert sat and np.linalg.norm(v) <= MAX_SPEED + 1e-12
    assert np.linalg.norm(v - v_prev) <= MAX_ACCEL * dt + 1e-12
    v, sat = lim.saturate(np.array([0.1, 0, 0]), np.zeros(3), dt)
    assert not sat and np.allclose(v, [0.1, 0, 0])


def test_joint_reference_uses_the_given_model():
    """q = ik(params, P) and J(params, q) qd = v, for whichever set is passed."""
    P, v = np.array([0.05, -0.02, 0.85]), np.array([0.2, 0.1, -0.3])
    for params in (DeltaParams.nominal(), DeltaParams.table1()):
        q, qd = joint_reference(params, P, v)
        assert np.allclose(fk(params, q), P, atol=1e-12)
        assert np.allclose(jacobian(params, q) @ qd, v, atol=1e-12)
    qn, _ = joint_reference(DeltaParams.nominal(), P, v)
    qt, _ = joint_reference(DeltaParams.table1(), P, v)
    assert np.max(np.abs(qn - qt)) > 1e-3  # rad: the sets differ by ~1 degree in theta0


def test_workspace_margin():
    lim = CartesianLimits(singularity_margin=0.03)
    params = DeltaParams.nominal()
    assert lim.allowed(params, np.array([0.0, 0.0, 0.85]))
    assert not lim.allowed(params, np.array([0.0, 0.0, 3.0]))  # far below reach
    assert lim.margin(params, np.array([0.0, 0.0, 3.0])) == -np.inf


def test_bad_settings():
    with pytest.raises(ControllerSettingsError, match="gain"):
        ServoLaw(gain=-1.0)
    with pytest.raises(ControllerSettingsError, match="distance"):
        ServoLaw(distance=0.0)
    with pytest.raises(ControllerSettingsError, match="max_speed"):
        CartesianLimits(max_speed=0.0)
