"""The Kalman ball estimator: models, noise, consistency, bad use."""

import numpy as np
import pytest

from controller.errors import ControllerSettingsError, EstimatorError
from controller.estimator import BallEstimator, MeasurementNoise, make_estimator

T = 1.0 / 120.0
NOISE = MeasurementNoise()
CAM = np.array([0.0, 0.0, 0.5])  # ball 0.5 m in front of the camera


def _cov():
    return NOISE.covariance_cam(CAM, 600.0, 0.019)


def _run(est, pos, vel, n, rng):
    """Feed n noisy measurements of a ball at pos(t); return estimated and true velocities, NIS."""
    R = _cov()
    out_v, true_v, nis = [], [], []
    for k in range(n):
        t = k * T
        z = rng.multivariate_normal(pos(t), R)
        if not est.initialized:
            est.initialize(t, z, R)
        else:
            est.predict(t)
            nis.append(est.update(z, R).nis)
        out_v.append(est.velocity)
        true_v.append(vel(t))
    return np.array(out_v), np.array(true_v), np.array(nis)


def test_noise_is_anisotropic_along_the_ray():
    S = NOISE.covariance_cam(np.array([0.1, 0.0, 0.5]), 600.0, 0.019)
    ray = np.array([0.1, 0.0, 0.5]) / np.linalg.norm([0.1, 0.0, 0.5])
    w, V = np.linalg.eigh(S)
    # the largest eigenvector is the viewing ray; depth std = d^2 s_r / (f R)
    assert abs(abs(V[:, 2] @ ray) - 1) < 1e-12
    d = np.linalg.norm([0.1, 0.0, 0.5])
    assert np.sqrt(w[2]) == pytest.approx(d * d * NOISE.sigma_radius_px / (600 * 0.019), rel=1e-9)
    assert np.sqrt(w[0]) == pytest.approx(d * NOISE.sigma_center_px / 600, rel=1e-9)


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_velocity_error_on_a_straight_line(model):
    """1 m/s straight line: after 0.5 s the velocity error is small and unbiased."""
    rng = np.random.default_rng(1)
    v0 = np.array([0.6, -0.8, 0.0])
    est = BallEstimator(model)
    v_hat, v_true, nis = _run(est, lambda t: np.array([0, 0, 1.4]) + v0 * t, lambda t: v0, 240, rng)
    err = np.linalg.norm(v_hat[60:] - v_true[60:], axis=1)
    # Measurement noise ~12 um across / ~50 um along the ray at 120 Hz; the
    # filters' steady-state velocity std is then a few mm/s (CA: ~2x CV).
    # 30 mm/s is a loose, seed-robust bound that still fails for a lagging
    # or mis-wired filter (a lag of one sample alone would not show on a
    # line, but a wrong F/H gives errors ~ the speed itself).
    assert np.sqrt(np.mean(err**2)) < 0.03
    # no process noise is realised on a line, so the NIS sits below 3
    assert np.mean(nis[30:]) < 3.0


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_nis_is_consistent_on_a_model_matched_path(model):
    """A path drawn from the filter's own process model gives NIS with mean 3 (3 dof)."""
    rng = np.random.default_rng(3)
    est = BallEstimator(model)
    F, Q = est.transition(T), est.process_noise(T)
    x = np.zeros(est.dim)
    x[2] = 1.4
    R = _cov()
    nis = []
    for k in range(1200):
        x = F @ x + rng.multivariate_normal(np.zeros(est.dim), Q)
        z = rng.multivariate_normal(x[:3], R)
        if not est.initialized:
            est.initialize(k * T, z, R)
        else:
            est.predict(k * T)
            nis.append(est.update(z, R).nis)
    # mean of ~1100 chi-square(3) values: standard error sqrt(6/1100) = 0.07
    # (samples are independent for a consistent filter); +-0.35 is 5 sigma.
    assert 2.65 < np.mean(nis[100:]) < 3.35


def test_ca_model_follows_a_circle_better_than_cv():
    """A 0.6 m/s circle (2.4 m/s^2): the CA model's velocity lags less."""
    rng_cv, rng_ca = np.random.default_rng(2), np.random.default_rng(2)
    w, r = 4.0, 0.15

    def pos(t):
        return np.array([r * np.cos(w * t), r * np.sin(w * t), 1.4])

    def vel(t):
        return r * w * np.array([-np.sin(w * t), np.cos(w * t), 0.0])

    errs = {}
    for model, rng in (("cv", rng_cv), ("ca", rng_ca)):
        v_hat, v_true, _ = _run(BallEstimator(model), pos, vel, 360, rng)
        errs[model] = np.sqrt(np.mean(np.sum((v_hat[120:] - v_true[120:]) ** 2, axis=1)))
    assert errs["ca"] < errs["cv"]
    assert errs["ca"] < 0.03  # m/s: ~5 % of the speed, see the straight-line bound


def test_state_stays_a_column():
    """filterpy 2.0.0 broadcasts the state to (6, 3) if z is 1-D; we always pass a column."""
    est = BallEstimator("cv")
    est.initialize(0.0, np.zeros(3), _cov())
    est.predict(T)
    est.update(np.array([1e-4, 0.0, 0.0]), _cov())
    assert est.kf.x.shape == (6, 1)
    assert est.position.shape == (3,)


def test_extrapolate_does_not_change_the_state():
    est = BallEstimator("cv")
    est.initialize(0.0, np.zeros(3), _cov())
    before = est.kf.x.copy()
    p, _ = est.extrapolate(0.1)
    assert np.array_equal(est.kf.x, before)
    assert p.shape == (3,)


def test_bad_use_and_settings():
    est = BallEstimator()
    with pytest.raises(EstimatorError, match="initialize"):
        est.predict(1.0)
    est.initialize(1.0, np.zeros(3), _cov())
    with pytest.raises(EstimatorError, match="backwards"):
        est.predict(0.5)
    with pytest.raises(ControllerSettingsError, match="unknown Kalman model"):
        BallEstimator("xyz")
    with pytest.raises(ControllerSettingsError, match="accel_psd"):
        BallEstimator(accel_psd=-1.0)
    with pytest.raises(ControllerSettingsError, match="sigma_center_px"):
        MeasurementNoise(sigma_center_px=0.0)


def test_finite_difference_estimator_follows_a_constant_velocity_exactly():
    # Noise-free samples of a straight line: the difference of two is the velocity
    # itself, so the estimate agrees to float rounding (1e-12 m/s is far below
    # anything the tracker could notice).
    est = make_estimator("fd")
    v = np.array([0.3, -0.2, 0.1])
    R = 1e-8 * np.eye(3)
    for k in range(5):
        t = k / 120
        z = np.array([0.1, 0.0, 1.4]) + v * t
        if not est.initialized:
            est.initialize(t, z, R)
        else:
            est.predict(t)
            est.update(z, R)
    np.testing.assert_allclose(est.velocity, v, atol=1e-12)
    p, vel = est.extrapolate(5 / 120)
    np.testing.assert_allclose(p, np.array([0.1, 0.0, 1.4]) + v * 5 / 120, atol=1e-12)
    np.testing.assert_allclose(vel, v, atol=1e-12)


def test_finite_difference_estimator_refuses_what_the_kalman_filter_refuses():
    est = make_estimator("fd")
    with pytest.raises(EstimatorError, match="no state yet"):
        _ = est.position
    est.initialize(1.0, np.zeros(3), np.eye(3))
    with pytest.raises(EstimatorError, match="backwards"):
        est.predict(0.5)
    with pytest.raises(ControllerSettingsError, match="choose one of"):
        make_estimator("kalman-ish")
