"""First-order theory of the TIP penalty: the mismatch D and the predictions."""

from __future__ import annotations

import numpy as np
import pytest

from delta.kinematics import fk, ik
from delta.params import FIELDS, DeltaParams
from delta.workspace import sample_workspace
from evaluation.study.theory import (
    effective_mismatch,
    mismatch,
    mismatch_norm,
    predict_consistent_delta_tip,
    predict_split_delta_tip,
    predicted_improvement_pct,
)

NOMINAL = DeltaParams.nominal()
TABLE1 = DeltaParams.table1()


def scaled(k: float) -> DeltaParams:
    """``nominal + k (table1 - nominal)`` field by field: Table 1's error times k."""
    return NOMINAL.replace(**{f: getattr(NOMINAL, f) + k * (getattr(TABLE1, f) - getattr(NOMINAL, f))
                              for f in FIELDS})


@pytest.fixture(scope="module")
def poses() -> np.ndarray:
    """200 reachable platform positions (m), shape (200, 3)."""
    return sample_workspace(NOMINAL, np.random.default_rng(0), 200)


@pytest.fixture(scope="module")
def velocities() -> np.ndarray:
    """Isotropic velocity samples (m/s), shape (200, 3)."""
    return np.random.default_rng(1).standard_normal((200, 3))


def test_identical_sets_have_no_mismatch(poses):
    q = ik(TABLE1, poses)
    D = mismatch(TABLE1, TABLE1, q)
    assert D.shape == (200, 3, 3)
    # J J^-1 - I through one LU solve: a few ulp of the identity.
    np.testing.assert_allclose(D, 0.0, atol=1e-12)
    assert effective_mismatch(TABLE1, TABLE1, q, np.ones((200, 3))) == pytest.approx(0.0, abs=1e-12)


def test_mismatch_matches_finite_differences_of_the_real_motion(poses):
    # A joint step dq commanded by the model moves the model's platform by
    # dP_m = fk_m(q + dq) - fk_m(q - dq) and the real one by dP_t (same q);
    # D predicts dP_t = (I + D) dP_m. Central differences with h = 1e-6 rad:
    # truncation ~ h^2 ~ 1e-12; rounding ~ eps |P| / (h |J|) ~ 1e-10 amplified
    # by the trilateration (measured worst 9e-10 over these poses). 1e-7 is
    # 100x that and 1e5 below D's own size (1e-2), so a wrong D cannot pass.
    h = 1e-6
    steps = h * np.eye(3)
    for q in ik(TABLE1, poses[:20]):
        dP_model = (fk(NOMINAL, q + steps) - fk(NOMINAL, q - steps)).T  # column j: joint j stepped
        dP_true = (fk(TABLE1, q + steps) - fk(TABLE1, q - steps)).T
        D_fd = dP_true @ np.linalg.inv(dP_model) - np.eye(3)
        np.testing.assert_allclose(mismatch(NOMINAL, TABLE1, q), D_fd, atol=1e-7)


def test_mismatch_is_the_derivative_of_the_commanded_cartesian_motion(poses):
    # Commanding P +- s u through the model's IK puts the real platform at
    # fk_t(ik_m(P +- s u)); its rate is (I + D) u. s = 1e-6 m (~2e-6 rad of
    # joint motion); same error budget as above (measured worst 5e-10).
    rng = np.random.default_rng(2)
    s = 1e-6
    for q in ik(TABLE1, poses[:20]):
        P = fk(NOMINAL, q)
        u = rng.standard_normal(3)
        u /= np.linalg.norm(u)
        rate = (fk(TABLE1, ik(NOMINAL, P + s * u)) - fk(TABLE1, ik(NOMINAL, P - s * u))) / (2 * s)
        np.testing.assert_allclose(rate, (np.eye(3) + mismatch(NOMINAL, TABLE1, q)) @ u, atol=1e-7)


def test_effective_mismatch_is_linear_in_the_error_scale(poses, velocities):
    # D is first order in the parameter error: d(2K) / d(K) = 2 + O(K |err|).
    # Measured: 1.9976 at K = 0.1 (1.989 at K = 0.5, 1.981 at K = 1, the
    # second-order term growing linearly with K); 0.02 is 8x the deviation at K = 0.1.
    k = 0.1
    d = [effective_mismatch(NOMINAL, scaled(x), ik(scaled(x), poses), velocities) for x in (k, 2 * k)]
    assert d[1] / d[0] == pytest.approx(2.0, abs=0.02)


def test_table1_size_errors_give_a_mismatch_of_order_one_percent(poses, velocities):
    q = ik(TABLE1, poses)  # the real robot is the as-built one, the controller uses nominal
    d_eff = effective_mismatch(NOMINAL, TABLE1, q, velocities)
    norm = mismatch_norm(NOMINAL, TABLE1, q)
    print(f"Table 1 vs nominal over 200 poses: d_eff = {d_eff:.4g}, mean |D|_2 = {norm:.4g}")
    # Measured d_eff = 0.0095, mean spectral norm 0.015: loose bounds around "order 1e-2".
    assert 1e-3 < d_eff < 5e-2
    assert 1e-3 < norm < 5e-2
    # The spectral norm bounds |D v| / |v| pose by pose (1e-12: rounding of the SVD).
    D = mismatch(NOMINAL, TABLE1, q)
    Dv = np.einsum("nij,nj->ni", D, velocities)
    ratio = np.linalg.norm(Dv, axis=1) / np.linalg.norm(velocities, axis=1)
    assert np.all(ratio <= np.linalg.norm(D, ord=2, axis=(-2, -1)) + 1e-12)


def test_prediction_formulas():
    # Split: d (L + 1 / (lambda T)); 1 / (30 / 120) = 4 periods of loop lag.
    assert predict_split_delta_tip(0.01, gain=30.0, latency_periods=2) == pytest.approx(0.06, rel=1e-12)
    assert predict_split_delta_tip(0.02, gain=10.0, latency_periods=0, period=0.01) == pytest.approx(0.2)
    assert predict_consistent_delta_tip(0.01, 0.44) == pytest.approx(0.0044, rel=1e-12)
    # The paper's Table 2: 0.54344 vs 0.43732 is 19.5 %.
    assert predicted_improvement_pct(0.54344 - 0.43732, 0.43732) == pytest.approx(19.53, abs=0.01)
    assert predicted_improvement_pct(0.0, 0.4) == 0.0
    # The consistent bound caps the improvement at ~100 d_eff %.
    tip = 0.44
    assert predicted_improvement_pct(predict_consistent_delta_tip(0.01, tip), tip) < 1.0


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: predict_split_delta_tip(0.01, gain=0.0, latency_periods=2), "gain must be > 0"),
        (lambda: predict_split_delta_tip(-0.01, gain=30.0, latency_periods=2), "d_eff must be"),
        (lambda: predict_split_delta_tip(0.01, gain=30.0, latency_periods=-1), "latency_periods must be"),
        (lambda: predict_split_delta_tip(0.01, 30.0, 2, period=0.0), "period must be > 0"),
        (lambda: predicted_improvement_pct(0.0, 0.0), "must be > 0"),
        (lambda: effective_mismatch(NOMINAL, TABLE1, np.zeros((4, 3)), np.ones((5, 3))), "same motion"),
        (lambda: effective_mismatch(NOMINAL, TABLE1, np.zeros((4, 3)), np.zeros((4, 3))), "all zero"),
        (lambda: effective_mismatch(NOMINAL, TABLE1, np.zeros(3), np.ones(3)), r"shape \(n, 3\)"),
        (lambda: mismatch_norm(NOMINAL, TABLE1, np.zeros((2, 2))), r"q must have shape \(n, 3\)"),
    ],
)
def test_bad_inputs_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call()
