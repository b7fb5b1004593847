"""Gauss-Newton / LM / TRF recovery, uncertainty, degenerate sets, divergence."""

import numpy as np
import pytest
from calib_fakes import pose_set

from calibration import model
from calibration.data import CalibrationData
from calibration.errors import CalibrationDataError, CalibrationDivergedError, DegeneratePoseSetError
from calibration.poses import DEFAULT_BALL
from calibration.solver import solve
from calibration.synthetic import perturbed_robot, synthetic_data
from delta import DeltaParams
from delta.kinematics import fk, ik

NOMINAL = DeltaParams.nominal()
#: Per-frame vision noise (m): lateral 0.02 mm, depth 0.1 mm (depth from size is worse).
SIGMA = (2e-5, 2e-5, 1e-4)


def _truth_U(truth, data):
    return model.pack(truth, fk(truth, data.q[data.reference]))


@pytest.mark.parametrize(("solver", "weights"),
                         [("gn", "none"), ("lm", "none"), ("trf", "none"), ("gn", "spread")])
def test_noise_free_data_recover_table1_to_1e9(solver, weights):
    truth = DeltaParams.table1()
    data = synthetic_data(truth, pose_set(300, 1).q, DEFAULT_BALL)
    res = solve(data, NOMINAL, solver=solver, weights=weights)
    # Zero-residual problem: GN converges quadratically to rounding (~1e-15 m);
    # 1e-9 (m, rad) is the bar.
    assert res.converged
    np.testing.assert_allclose(res.U, _truth_U(truth, data), atol=1e-9, rtol=0)
    assert res.params.H.tolist() == NOMINAL.H.tolist() and res.params.phi.tolist() == NOMINAL.phi.tolist()
    assert np.sqrt(np.mean(res.misfit_final**2)) < 1e-12
    assert res.misfit_initial.std() > 1e-4  # nominal misfits by ~0.1 mm and more


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_random_as_built_robots_noise_free(seed):
    truth = perturbed_robot(NOMINAL, np.random.default_rng(seed))
    data = synthetic_data(truth, pose_set(60, 2).q, DEFAULT_BALL)
    res = solve(data, NOMINAL)
    np.testing.assert_allclose(res.U, _truth_U(truth, data), atol=1e-9, rtol=0)


@pytest.mark.parametrize("seed", [21, 22])
def test_noisy_recovery_within_reported_uncertainty(seed):
    rng = np.random.default_rng(seed)
    truth = perturbed_robot(NOMINAL, rng)
    data = synthetic_data(truth, pose_set(120, 4).q, DEFAULT_BALL, rng, sigma_c=SIGMA, n_images=1)
    res = solve(data, NOMINAL)
    z = (res.U - _truth_U(truth, data)) / res.std_errors
    # 15 roughly normal z-scores: all within 4 sigma (P(fail) ~ 1e-3); the largest
    # of 15 is rarely below 0.3 (errors not absurdly smaller than claimed).
    assert np.max(np.abs(z)) < 4.0, z
    assert np.max(np.abs(z)) > 0.3, z
    # The residual-variance estimate agrees within a factor 2 when the model is right.
    ratio = res.std_errors_residual / res.std_errors
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio
    # ... and the spread-weighted residuals are O(1) per degree of freedom. Not exactly
    # 1: the fit is unweighted (eq. 8) while the noise is not isotropic (depth 5x
    # worse), so OLS residuals weighted by W^-1 exceed the dof; seeds 21-24 give 1.0-2.8.
    assert 0.7 < res.extra["chi2_per_dof"] < 4


@pytest.mark.parametrize("seed", [31, 32])
def test_weighted_fit_recovery_and_its_uncertainty(seed):
    rng = np.random.default_rng(seed)
    truth = perturbed_robot(NOMINAL, rng)
    data = synthetic_data(truth, pose_set(120, 4).q, DEFAULT_BALL, rng, sigma_c=SIGMA, n_images=1)
    plain = solve(data, NOMINAL)
    res = solve(data, NOMINAL, weights="spread")
    err = res.U - _truth_U(truth, data)
    z = err / res.std_errors
    # GLS with the true noise model: z ~ N(0, 1) (15 of them: all within 4) and the
    # whitened residuals are 1 per degree of freedom (+-0.08 for ~350 dof; 0.75-1.3).
    assert np.max(np.abs(z)) < 4.0, z
    assert 0.75 < res.extra["chi2_per_dof"] < 1.3
    # Weighting by the anisotropic noise (depth 5x lateral) beats the plain fit.
    assert np.linalg.norm(err / res.std_errors) < np.linalg.norm((plain.U - _truth_U(truth, data))
                                                                 / res.std_errors)
    assert np.all(res.std_errors <= plain.std_errors * 1.0001)


def test_weighted_fit_needs_a_spread():
    good = synthetic_data(DeltaParams.table1(), pose_set(60, 2).q, DEFAULT_BALL)
    blank = CalibrationData(good.q, good.q_std, good.c, np.zeros_like(good.c_cov), good.n_images,
                            good.R_robot_cam)
    with pytest.raises(CalibrationDataError, match="needs a measured spread at every pose"):
        solve(blank, NOMINAL, weights="spread")
    with pytest.raises(ValueError, match="weights must be one of"):
        solve(good, NOMINAL, weights="ols")


def test_same_data_same_numbers():
    rng = np.random.default_rng(5)
    data = synthetic_data(DeltaParams.table1(), pose_set(60, 2).q, DEFAULT_BALL, rng, sigma_c=SIGMA)
    a, b = solve(data, NOMINAL), solve(data, NOMINAL)
    assert np.array_equal(a.U, b.U) and np.array_equal(a.covariance, b.covariance)


def test_phi_and_H_off_converges_and_reports_larger_residuals():
    rng = np.random.default_rng(7)
    truth = perturbed_robot(NOMINAL, rng, H_sigma=2e-3, phi_sigma=np.deg2rad(0.3))
    q = pose_set(120, 4).q
    # 100 frames a pose, as a capture would average: noise 10x below one frame's.
    clean = solve(synthetic_data(DeltaParams.table1(), q, DEFAULT_BALL, np.random.default_rng(1),
                                 sigma_c=SIGMA, n_images=100), NOMINAL)
    res = solve(synthetic_data(truth, q, DEFAULT_BALL, np.random.default_rng(1), sigma_c=SIGMA,
                               n_images=100), NOMINAL)
    assert res.converged
    rms = np.sqrt(np.mean(res.misfit_final**2))
    rms_clean = np.sqrt(np.mean(clean.misfit_final**2))
    # phi off by ~0.3 deg cannot be expressed by (a, b, h, theta0): the residuals grow
    # well above the noise-only fit's, and the residual-based std errors say so.
    assert rms > 2 * rms_clean, (rms, rms_clean)
    assert np.median(res.std_errors_residual / res.std_errors) > 2
    assert res.extra["chi2_per_dof"] > 10 > clean.extra["chi2_per_dof"]


def test_too_few_poses_are_refused():
    data = synthetic_data(DeltaParams.table1(), pose_set(60, 2).q[:5], DEFAULT_BALL)
    with pytest.raises(DegeneratePoseSetError, match="5 calibration poses are too few"):
        solve(data, NOMINAL)


def _line_data(direction):
    P = np.array([0.0, 0.0, 1.3]) + np.linspace(-0.1, 0.1, 30)[:, None] * np.asarray(direction)
    return synthetic_data(DeltaParams.table1(), ik(NOMINAL, P), DEFAULT_BALL)


def test_collinear_poses_are_refused():
    with pytest.raises(DegeneratePoseSetError, match="on a line"):
        solve(_line_data([1.0, 0.5, 0.2]), NOMINAL)


def test_coplanar_poses_are_refused():
    g = np.linspace(-0.1, 0.1, 6)
    P = np.array([[x, y, 1.3] for x in g for y in g])
    with pytest.raises(DegeneratePoseSetError, match="in a plane"):
        solve(synthetic_data(DeltaParams.table1(), ik(NOMINAL, P), DEFAULT_BALL), NOMINAL)


def test_wrong_units_diverge_with_a_clear_message():
    good = synthetic_data(DeltaParams.table1(), pose_set(60, 2).q, DEFAULT_BALL)
    # Ball positions in mm instead of m: increments 1000x too large.
    bad = CalibrationData(good.q, good.q_std, good.c * 1e3, good.c_cov, good.n_images, good.R_robot_cam)
    with pytest.raises(CalibrationDivergedError, match=r"diverged|valid robots|did not converge"):
        solve(bad, NOMINAL)


def test_unknown_solver_is_refused():
    data = synthetic_data(DeltaParams.table1(), pose_set(60, 2).q, DEFAULT_BALL)
    with pytest.raises(ValueError, match="solver must be one of"):
        solve(data, NOMINAL, solver="newton")


def test_solve_is_fast():
    import time
    data = synthetic_data(DeltaParams.table1(), pose_set(300, 1).q, DEFAULT_BALL,
                          np.random.default_rng(0), sigma_c=SIGMA)
    times = []
    for _ in range(5):
        t = time.process_time()
        solve(data, NOMINAL)
        times.append(time.process_time() - t)
    # Issue target 50 ms; ~10 ms CPU measured (benchmarks/bench_calibration.py). CPU
    # time, median of 5, so other processes on the shared cores do not make it flaky.
    assert np.median(times) < 0.05, times
