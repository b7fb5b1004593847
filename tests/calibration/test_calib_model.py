"""Constraint equations (4)-(5) and the analytic observation matrix (7)."""

import numpy as np
import pytest
from calib_fakes import pose_set

from calibration import model
from calibration.poses import DEFAULT_BALL
from calibration.synthetic import perturbed_robot, synthetic_data
from delta import DeltaParams
from delta.kinematics import constraint_residuals, fk


def _case(seed=0, n=20):
    truth = perturbed_robot(DeltaParams.nominal(), np.random.default_rng(seed), H_sigma=2e-3,
                            phi_sigma=np.deg2rad(0.3))
    q = pose_set(40, 3).q[:n]
    data = synthetic_data(truth, q, DEFAULT_BALL)
    return truth, fk(truth, q[data.reference]), data


def test_residuals_vanish_at_the_truth_and_match_delta():
    truth, P0, data = _case()
    Pi = data.increments()
    phi = model.residuals(truth, P0, data.q, Pi)
    # Gamma ~ b^2 = 1 m^2; fk is exact to ~1e-15 m, so 1e-12 m^2 is generous.
    assert np.max(np.abs(phi)) < 1e-12
    # Leg-major stacking of eq. (5) against delta's per-pose Gamma at a perturbed point.
    other = DeltaParams.nominal()
    g = constraint_residuals(other, data.q, P0 + Pi)  # (k, 3)
    np.testing.assert_allclose(model.residuals(other, P0, data.q, Pi), g.T.ravel(), atol=1e-14)


@pytest.mark.parametrize("free", [model.ALL_FIELDS, ("a", "b", "h", "theta0")])
def test_jacobian_matches_central_differences(free):
    _, P0, data = _case(seed=1)
    Pi = data.increments()
    params = DeltaParams.nominal()  # away from the truth: non-zero residuals
    U = model.pack(params, P0, free)
    J = model.jacobian(params, P0, data.q, Pi, free)
    # Central differences with h = 1e-6 (m or rad): truncation ~h^2 |Gamma'''| ~ 1e-12,
    # rounding ~ eps |Gamma| / h ~ 2e-10 (Gamma ~ 1 m^2); tolerance 1e-8 on entries of O(1).
    h = 1e-6
    fd = np.empty_like(J)
    for j in range(len(U)):
        e = np.zeros(len(U))
        e[j] = h
        up, dn = (model.unpack(U + e, params, free), model.unpack(U - e, params, free))
        fd[:, j] = (model.residuals(*up, data.q, Pi) - model.residuals(*dn, data.q, Pi)) / (2 * h)
    np.testing.assert_allclose(J, fd, atol=1e-8, rtol=0)


def test_block_structure_and_H_minus_h():
    _, P0, data = _case()
    k = data.n_poses
    J = model.jacobian(DeltaParams.nominal(), P0, data.q, data.increments(), model.ALL_FIELDS)
    names = model.unknown_names(model.ALL_FIELDS)
    assert J.shape == (3 * k, 21) and names[-3:] == ["Px0", "Py0", "Pz0"]
    # Leg 1's rows do not depend on leg 2's or 3's parameters (eq. 7 zeros).
    assert np.all(J[:k, 6:18] == 0)
    for i in (1, 2, 3):
        # Exact: the model writes dGamma/dh as the negation of dGamma/dH (one expression).
        np.testing.assert_array_equal(J[:, names.index(f"H{i}")], -J[:, names.index(f"h{i}")])


def test_pack_unpack_round_trip_and_names():
    p = DeltaParams.table1()
    U = model.pack(p, [0.1, 0.2, 1.3])
    back, P0 = model.unpack(U, DeltaParams.nominal())
    assert back.allclose(p) and np.allclose(P0, [0.1, 0.2, 1.3])
    assert model.unknown_names()[:4] == ["a1", "b1", "h1", "theta01"] and len(U) == 15


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match=r"shape \(k, 3\)"):
        model.residuals(DeltaParams.nominal(), np.zeros(3), np.zeros((4, 3)), np.zeros((5, 3)))
