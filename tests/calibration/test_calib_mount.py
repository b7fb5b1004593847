"""Issue 14: the camera's mount rotation identified with the kinematic parameters.

The increments are ``Pi_k = -R (c_k - c_ref)`` with ``R = R_design Rx Ry Rz``,
so the three angles enter the residuals through the increments only.
"""

import dataclasses
import json

import numpy as np
import pytest
from calib_fakes import pose_set
from tolerances import assert_close_ulps

from calibration import model
from calibration.observability import MOUNT_STUDY, analyse
from calibration.poses import DEFAULT_BALL
from calibration.report import build_report, report_markdown
from calibration.solver import solve
from calibration.synthetic import synthetic_data
from delta import DeltaParams
from delta.asbuilt import AsBuilt, rotation_xyz
from delta.camera import CameraMount
from delta.kinematics import fk
from evaluation.calibrate import load_mount_rotation
from evaluation.cli import main

#: The default as-built mount rotation's size (rad): (0.3, -0.2, 0.4) deg.
ANGLES = np.deg2rad([0.3, -0.2, 0.4])


def _data(angles=ANGLES, n=60, rng=None, **noise):
    """Data of table1 seen through a camera rotated by ``angles`` on its mount, stored (as a
    real capture would) with the design rotation the software knows."""
    mount = CameraMount(rotation_xyz(angles), [0.0, 0.0, 0.06])
    d = synthetic_data(DeltaParams.table1(), pose_set(60, 3).q[:n], DEFAULT_BALL, rng, mount=mount, **noise)
    return dataclasses.replace(d, R_robot_cam=np.eye(3))


def test_rotate_increments_is_the_true_mount_and_identity_at_zero():
    d = _data()
    Pi = d.increments()
    # A different path (two 3x3 products through BLAS) to the same numbers: 4 ulps.
    assert_close_ulps(model.rotate_increments(Pi, np.eye(3), np.zeros(3)), Pi, 4)
    # Through the true rotation the increments are the platform's true displacements.
    q = d.q
    P = fk(DeltaParams.table1(), q)
    # fk is exact to ~1e-15 m and the rotation to ~1e-16: 1e-13 m is generous.
    np.testing.assert_allclose(model.rotate_increments(Pi, np.eye(3), ANGLES), P - P[d.reference], atol=1e-13)
    # A non-identity design rotation: R_design Rdev R_design^T applied to the design increments.
    Rd = rotation_xyz([0.4, -1.1, 2.0])
    np.testing.assert_allclose(model.rotate_increments(Pi, Rd, ANGLES),
                               Pi @ (Rd @ rotation_xyz(ANGLES) @ Rd.T).T, atol=1e-15)


@pytest.mark.parametrize("design", [np.eye(3), rotation_xyz([0.4, -1.1, 2.0])])
@pytest.mark.parametrize("angles", [np.zeros(3), ANGLES])
def test_mount_jacobian_matches_central_differences(design, angles):
    d = _data()
    Pi = d.increments()
    params = DeltaParams.nominal()  # away from the truth: non-zero residuals
    P0 = fk(params, d.q[d.reference])
    J = model.mount_jacobian(params, P0, d.q, Pi, design, angles)
    assert J.shape == (3 * d.n_poses, 3)
    # Central differences with h = 1e-6 rad: truncation ~h^2 |Gamma'''| ~ 1e-13 (increments
    # ~0.2 m, |L| ~ 1 m), rounding ~ eps |Gamma| / h ~ 2e-10 (Gamma ~ 1 m^2); entries are
    # O(0.1-1) m^2/rad, so an absolute 1e-8 is tight.
    h = 1e-6
    fd = np.empty_like(J)
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        up = model.residuals(params, P0, d.q, model.rotate_increments(Pi, design, angles + e))
        dn = model.residuals(params, P0, d.q, model.rotate_increments(Pi, design, angles - e))
        fd[:, j] = (up - dn) / (2 * h)
    assert np.max(np.abs(fd)) > 1e-2  # the columns are not trivially zero
    np.testing.assert_allclose(J, fd, atol=1e-8, rtol=0)


def test_noise_free_data_recover_the_mount_and_the_robot_exactly():
    d = _data()
    truth = DeltaParams.table1()
    plain = solve(d, DeltaParams.nominal(), weights="none")
    # Without the mount in U, 0.4 degrees of rotation are absorbed by the lengths (mm).
    assert np.max(np.abs(plain.params.a - truth.a)) > 1e-3
    res = solve(d, DeltaParams.nominal(), weights="none", mount_rotation=True)
    assert res.names[-6:] == ["Px0", "Py0", "Pz0", *model.MOUNT_NAMES]
    # Exact data: the fit reaches the truth to the solver's tolerance (xtol 1e-11 m).
    np.testing.assert_allclose(res.mount_rotation, ANGLES, atol=1e-10)
    for f in ("a", "b", "h", "theta0"):
        np.testing.assert_allclose(getattr(res.params, f), getattr(truth, f), atol=1e-9)
    np.testing.assert_allclose(res.P0, fk(truth, d.q[d.reference]), atol=1e-9)


def test_noisy_fit_is_within_its_standard_errors_and_the_report_scores_it():
    rng = np.random.default_rng(3)
    d = _data(n=60, rng=rng, sigma_c=(2e-5, 2e-5, 1e-4), n_images=50)
    res = solve(d, DeltaParams.nominal(), weights="spread", mount_rotation=True)
    std = res.std_errors[-3:]
    # Unbiased data: each angle within 4 of its own standard errors (a 1-in-10^4 event per angle).
    assert np.all(np.abs(res.mount_rotation - ANGLES) < 4 * std)
    assert np.all(std < np.deg2rad(0.05))
    rep = build_report(res, d, DeltaParams.nominal(), truth=DeltaParams.table1(), truth_mount_rotation=ANGLES)
    m = rep["mount_rotation"]
    np.testing.assert_allclose(m["truth_deg"], [0.3, -0.2, 0.4])
    np.testing.assert_allclose(m["error_deg"], np.rad2deg(res.mount_rotation - ANGLES))
    # P0 is scored at its place in U (before the angles).
    P0_true = fk(DeltaParams.table1(), d.q[d.reference])
    assert rep["max_abs_error"]["P0_mm"] == pytest.approx(np.max(np.abs(res.P0 - P0_true)) * 1e3)
    md = report_markdown(rep, DeltaParams.nominal(), res.params, DeltaParams.table1())
    assert "Camera mount rotation" in md and "mount_rz" in md
    json.dumps(rep)  # JSON-ready


def test_observability_the_mount_is_identifiable_with_the_paper_set():
    d = _data()
    rep = analyse(d, DeltaParams.table1())
    st = rep.studies[MOUNT_STUDY]
    assert st.rank == 18 and np.all(np.isfinite(st.std_errors))
    paper = rep.studies["paper (a,b,h,theta0 + P0)"]
    # Adding three unknowns costs conditioning, but not by orders of magnitude
    # (measured: 351 -> 551 scaled on these poses).
    assert paper.condition_scaled < st.condition_scaled < 10 * paper.condition_scaled
    assert len(st.pivot_order) == 18 and st.weakest
    # phi and the mount yaw together are not identifiable: a common offset of the three
    # phi_i is a rotation of the robot about z, the same as a yaw of the camera.
    names = model.unknown_names(("a", "b", "h", "theta0", "phi"), mount=True)
    J = np.hstack([model.jacobian(DeltaParams.table1(), rep_P0(d), d.q, d.increments(),
                                  ("a", "b", "h", "theta0", "phi")),
                   model.mount_jacobian(DeltaParams.table1(), rep_P0(d), d.q, d.increments(), np.eye(3),
                                        np.zeros(3))])
    s = np.linalg.svd(J / np.linalg.norm(J, axis=0), compute_uv=False)
    assert len(names) == J.shape[1] and s[-1] / s[0] < 1e-6


def rep_P0(d):
    return fk(DeltaParams.table1(), d.q[d.reference])


def test_cli_identifies_the_mount_from_stored_data(tmp_path, capsys):
    d = _data(rng=np.random.default_rng(0), sigma_c=(2e-5, 2e-5, 1e-4), n_images=100)
    path = tmp_path / "data.json"
    d.save(path)
    robot = tmp_path / "robot.json"
    AsBuilt(DeltaParams.table1(), mount_rotation=tuple(ANGLES)).to_json(robot)
    out = tmp_path / "out"
    assert main(["calibrate", "--data", str(path), "--robot", str(robot), "--identify", "mount-rotation",
                 "--heldout", "20", "--out", str(out)]) == 0
    rep = json.loads((out / "calibration.json").read_text())
    assert rep["settings"]["identify"] == ["mount-rotation"]
    assert rep["mount_rotation"]["max_abs_error_deg"] < 0.05
    assert rep["max_abs_error"]["b"] < 0.3
    np.testing.assert_allclose(load_mount_rotation(out / "mount_rotation.json"),
                               rep["mount_rotation"]["estimate_rad"])
    assert "mount rotation (deg)" in capsys.readouterr().out
    # Unknown choices are refused by argparse (exit 2).
    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "--data", str(path), "--identify", "camera", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
