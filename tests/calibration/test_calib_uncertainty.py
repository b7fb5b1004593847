"""Issue 14 item 5: the camera calibration's and the ball radius's uncertainty in the parameters' errors."""

import dataclasses
import json

import numpy as np
import pytest
from calib_fakes import pose_set

from calibration import model
from calibration.poses import DEFAULT_BALL
from calibration.solver import solve
from calibration.synthetic import synthetic_data
from calibration.uncertainty import (
    InputUncertainty,
    UncertaintyInputError,
    propagate,
    remeasure,
)
from controller.vision.exact import cone_from_conic, sphere_from_cone
from delta import DeltaParams
from delta.camera import BALL_RADIUS, Camera, sphere_conic
from delta.kinematics import fk
from evaluation.cli import main


@pytest.fixture(scope="module")
def clean_data():
    return synthetic_data(DeltaParams.table1(), pose_set(60, 2).q, DEFAULT_BALL)


def test_remeasure_round_trip_and_radius_scale(clean_data):
    cam = Camera.default()  # with distortion: the silhouette goes through it and back
    c = clean_data.c
    # Identity: the same camera and radius give the stored centres back (rounding only).
    np.testing.assert_allclose(remeasure(c, cam, BALL_RADIUS, cam, BALL_RADIUS), c, rtol=0, atol=1e-11)
    # The cone back-projection is linear in the radius: every centre scales by R'/R.
    scaled = remeasure(c, cam, BALL_RADIUS, cam, BALL_RADIUS * 1.001)
    np.testing.assert_allclose(scaled, c * 1.001, rtol=1e-10)
    # Without distortion the silhouette is the exact conic sphere_conic(c, R, K): interpreting that
    # conic with another K (cone_from_conic, sphere_from_cone) is an independent route to the answer.
    cam = cam.without_distortion()
    for change in ({"cx": cam.cx + 1.0}, {"fx": cam.fx * 1.001, "fy": cam.fy * 0.999}):
        new = dataclasses.replace(cam, **change)
        direct = np.array([sphere_from_cone(cone_from_conic(sphere_conic(ck, BALL_RADIUS, cam.K), new),
                                            BALL_RADIUS)[0] for ck in c])
        again = remeasure(c, cam, BALL_RADIUS, new, BALL_RADIUS)
        np.testing.assert_allclose(again, direct, rtol=0, atol=1e-11)


def test_radius_sigma_maps_to_a_known_length_sigma(clean_data):
    """A pure depth scale: radius sigma_R scales every increment by s = sigma_R / R. The robot
    scaled by (1 + s) — a, b, H - h, P0 — fits such data exactly (angles unchanged), and with H
    fixed that is h' = h - s (H - h); so J_R sigma_R is known in closed form."""
    truth = DeltaParams.table1()
    nominal = DeltaParams.nominal()
    res = solve(clean_data, nominal)
    sigma_r = 5e-6
    inputs = InputUncertainty(camera=Camera.default(), radius=BALL_RADIUS, camera_std={}, radius_std=sigma_r)
    budget = propagate(clean_data, res, inputs, lambda d: solve(d, nominal).U)
    s = sigma_r / BALL_RADIUS
    P0 = fk(truth, clean_data.q[clean_data.reference])
    scaled = dataclasses.replace(truth, a=truth.a * (1 + s), b=truth.b * (1 + s),
                                 h=truth.h - s * (truth.H - truth.h))
    expected = model.pack(scaled, (1 + s) * P0) - model.pack(truth, P0)
    # Noise-free data and a converged solve (xtol 1e-11 m): agreement to ~1e-9 m
    # of shifts of ~1e-4 m.
    np.testing.assert_allclose(budget.shifts["radius"], expected, rtol=0, atol=1e-9)
    assert set(budget.shifts) == {"radius"} and not budget.cov_camera.any()
    np.testing.assert_allclose(budget.std_radius, np.abs(expected), atol=1e-9)
    np.testing.assert_allclose(budget.std_total**2, budget.std_fit**2 + expected**2, atol=1e-15)


def test_camera_sigma_propagates_through_the_same_chain(clean_data):
    nominal = DeltaParams.nominal()
    res = solve(clean_data, nominal)
    std = {"fx": 0.08, "fy": 0.08, "cx": 0.1, "cy": 0.08, "k1": 3e-4, "k2": 1e-3, "p1": 3e-5, "p2": 4e-5}
    budget = propagate(clean_data, res, InputUncertainty(Camera.default(), BALL_RADIUS, std, radius_std=0.0),
                       lambda d: solve(d, nominal).U)
    assert set(budget.shifts) == set(std) and not budget.cov_radius.any()
    b = [res.names.index(f"b{i}") for i in (1, 2, 3)]
    # A focal error of 0.08 px in 600 (1.3e-4) scales depths, hence lengths, by ~0.1 mm per metre.
    assert 1e-5 < np.max(np.abs(budget.shifts["fx"][b])) < 1e-3
    # Linear: half the sigma, half the shift.
    half = propagate(clean_data, res, InputUncertainty(Camera.default(), BALL_RADIUS, {"fx": 0.04}, 0.0),
                     lambda d: solve(d, nominal).U)
    np.testing.assert_allclose(half.shifts["fx"], budget.shifts["fx"] / 2, rtol=1e-3, atol=1e-10)


def test_bad_uncertainty_inputs_raise():
    cam = Camera.default()
    with pytest.raises(UncertaintyInputError, match="unknown camera parameter"):
        InputUncertainty(cam, BALL_RADIUS, {"k9": 1.0})
    with pytest.raises(UncertaintyInputError, match="finite number >= 0"):
        InputUncertainty(cam, BALL_RADIUS, {"fx": -1.0})
    with pytest.raises(UncertaintyInputError, match="exceeds 5%"):
        InputUncertainty(cam, BALL_RADIUS, {"fx": 100.0})
    with pytest.raises(UncertaintyInputError, match="give it in metres"):
        InputUncertainty(cam, BALL_RADIUS, {}, radius_std=0.005)


def _data_file(tmp_path):
    d = synthetic_data(DeltaParams.table1(), pose_set(60, 2).q, DEFAULT_BALL, np.random.default_rng(0),
                       sigma_c=(2e-5, 2e-5, 1e-4), n_images=100)
    path = tmp_path / "data.json"
    d.save(path)
    return path


def _report_file(tmp_path, **changes):
    params = {n: {"estimate": getattr(Camera.default(), n), "std": s} for n, s in
              {"fx": 0.08, "fy": 0.08, "cx": 0.1, "cy": 0.08, "k1": 3e-4, "k2": 1e-3, "p1": 3e-5,
               "p2": 4e-5, "k3": 0.0}.items()}
    params.update(changes)
    path = tmp_path / "camera_report.json"
    path.write_text(json.dumps({"parameters": params}))
    return path


def test_cli_budget_leaves_the_default_numbers_unchanged(tmp_path, capsys):
    data = _data_file(tmp_path)
    base = ["calibrate", "--data", str(data), "--robot", "table1", "--heldout", "20"]
    assert main([*base, "--out", str(tmp_path / "plain")]) == 0
    assert main([*base, "--out", str(tmp_path / "budget"), "--camera-report",
                 str(_report_file(tmp_path))]) == 0
    plain = json.loads((tmp_path / "plain" / "calibration.json").read_text())
    budget = json.loads((tmp_path / "budget" / "calibration.json").read_text())
    assert "uncertainty" not in plain and "std_error_total" not in plain["parameters"][0]
    assert (tmp_path / "plain" / "calibrated.json").read_text() == \
        (tmp_path / "budget" / "calibrated.json").read_text()
    for key in plain:
        if key not in ("timings", "solve_time_s", "parameters"):
            assert plain[key] == budget[key], key
    for p, b in zip(plain["parameters"], budget["parameters"], strict=True):
        assert {k: b[k] for k in p} == p
        # The fit part: the spread-based error times sqrt(c), c = max(1, chi^2) of the weighted fit.
        c = budget["uncertainty"]["fit_covariance_inflation"]
        assert c >= 1.0
        assert b["std_error_fit"] == pytest.approx(b["std_error"] * c**0.5, rel=1e-12)
        assert b["std_error_total"] ** 2 == pytest.approx(
            b["std_error_fit"] ** 2 + b["std_error_camera"] ** 2 + b["std_error_radius"] ** 2)
        assert "error_over_std_total" in b
    u = budget["uncertainty"]
    assert u["ball_radius_std_m"] == 5e-6 and set(u["shift_per_sigma"]) >= {"fx", "k2", "radius"}
    assert "Uncertainty budget" in (tmp_path / "budget" / "calibration.md").read_text()
    capsys.readouterr()


@pytest.mark.parametrize("report, why", [
    (None, "cannot|no such|not found"),
    ({"fx": {"estimate": 600.0}}, "parameters.fx.std"),
    ("not json", "JSON|json"),
])
def test_cli_bad_camera_report_is_one_line_and_exit_2(tmp_path, capsys, report, why):
    path = tmp_path / "r.json"
    if isinstance(report, dict):
        path.write_text(json.dumps({"parameters": report}))
    elif isinstance(report, str):
        path.write_text(report)
    assert main(["calibrate", "--data", str(_data_file(tmp_path)), "--out", str(tmp_path / "o"),
                 "--camera-report", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robotenis calibrate: error:" in err[0]
    import re

    assert re.search(why, err[0]), err[0]
    assert not (tmp_path / "o").exists()


def test_cli_bad_radius_std_is_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "--data", str(_data_file(tmp_path)), "--out", str(tmp_path / "o"),
              "--ball-radius-std", "-1"])
    assert exc.value.code == 2
    assert "--ball-radius-std" in capsys.readouterr().err


def test_camera_correlation_enters_as_s_rho_s(clean_data):
    from calibration.uncertainty import CAMERA_PARAMS

    nominal = DeltaParams.nominal()
    res = solve(clean_data, nominal)
    std = {"fx": 0.08, "fy": 0.08, "k1": 3e-4, "k2": 1e-3}
    rho = np.eye(len(CAMERA_PARAMS))
    rho[0, 1] = rho[1, 0] = 0.98  # fx, fy
    rho[4, 5] = rho[5, 4] = -0.89  # k1, k2

    def budget(correlation):
        inputs = InputUncertainty(Camera.default(), BALL_RADIUS, std, radius_std=0.0,
                                  camera_correlation=correlation)
        return propagate(clean_data, res, inputs, lambda d: solve(d, nominal).U)

    diag, full = budget(None), budget(rho)
    S = {n: full.shifts[n] for n in std}
    expected = sum(np.outer(S[n], S[n]) for n in std)
    np.testing.assert_allclose(diag.cov_camera, expected, rtol=1e-12, atol=1e-20)
    expected += 0.98 * (np.outer(S["fx"], S["fy"]) + np.outer(S["fy"], S["fx"]))
    expected -= 0.89 * (np.outer(S["k1"], S["k2"]) + np.outer(S["k2"], S["k1"]))
    np.testing.assert_allclose(full.cov_camera, expected, rtol=1e-12, atol=1e-20)
    # An identity correlation is the diagonal form exactly.
    np.testing.assert_allclose(budget(np.eye(len(CAMERA_PARAMS))).cov_camera, diag.cov_camera, rtol=1e-12,
                               atol=1e-20)


@pytest.mark.parametrize("matrix, why", [
    (np.eye(3), "8x8"),
    (np.full((8, 8), np.nan), "finite"),
    (np.eye(8) + np.triu(np.full((8, 8), 0.1), 1), "symmetric"),
    (2 * np.eye(8), "unit diagonal"),
    (np.eye(8) - 0.9 * (np.ones((8, 8)) - np.eye(8)), "negative eigenvalue"),
    ("abc", "matrix of numbers|8x8"),
])
def test_bad_camera_correlation_raises(matrix, why):
    with pytest.raises(UncertaintyInputError, match=why):
        InputUncertainty(Camera.default(), BALL_RADIUS, {"fx": 0.1}, camera_correlation=matrix)


def test_camera_report_correlation_is_read_and_checked(tmp_path):
    from calibration.uncertainty import CAMERA_PARAMS, camera_correlation_from_report

    path = _report_file(tmp_path)
    assert camera_correlation_from_report(path) is None  # an older report: diagonal
    names = [*CAMERA_PARAMS, "k3"]
    full = np.eye(9)
    full[0, 1] = full[1, 0] = 0.9
    report = json.loads(path.read_text())
    report["correlation"] = {"names": names, "matrix": full.tolist()}
    path.write_text(json.dumps(report))
    np.testing.assert_array_equal(camera_correlation_from_report(path), full[:8, :8])
    report["correlation"] = {"names": names[:4], "matrix": np.eye(4).tolist()}
    path.write_text(json.dumps(report))
    with pytest.raises(UncertaintyInputError, match="correlation must hold"):
        camera_correlation_from_report(path)


@pytest.mark.parametrize("chi2, weights, factor", [(0.4, "spread", 1.0), (1.0, "spread", 1.0),
                                                   (7.4, "spread", 7.4), (None, "spread", 1.0),
                                                   (float("nan"), "spread", 1.0), (7.4, "none", 1.0)])
def test_fit_inflation_never_shrinks_and_needs_the_weighted_fit(chi2, weights, factor):
    from types import SimpleNamespace

    from calibration.uncertainty import fit_inflation

    assert fit_inflation(SimpleNamespace(extra={"chi2_per_dof": chi2, "weights": weights})) == factor


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_inflation_measures_a_pose_to_pose_error_the_spread_misses(seed):
    """Pure image noise: chi^2 per dof ~1, no inflation. A further per-pose error of 2x the
    mean's noise (what the spread of a pose's images cannot see): chi^2 ~ 1 + 2^2 = 5."""
    from calibration.uncertainty import fit_inflation

    sigma = np.array([2e-5, 2e-5, 1e-4])  # per frame (m): depth 5x noisier, as the vision's
    m = 100
    data = synthetic_data(DeltaParams.table1(), pose_set(60, 2).q, DEFAULT_BALL, np.random.default_rng(seed),
                          sigma_c=sigma, n_images=m)
    nominal = DeltaParams.nominal()
    # chi^2 per dof over 3 x 60 - 15 = 165 dof: sd sqrt(2 / 165) = 0.11 relative, so 1.35 and
    # [3.5, 6.5] are ~3 sd and ~3 sd (of the inflated value's own scatter, measured 3.8-5.5).
    assert fit_inflation(solve(data, nominal, weights="spread")) <= 1.35
    extra = np.random.default_rng(100 + seed).normal(size=data.c.shape) * 2 * sigma / np.sqrt(m)
    biased = dataclasses.replace(data, c=data.c + extra)
    assert 3.5 <= fit_inflation(solve(biased, nominal, weights="spread")) <= 6.5
