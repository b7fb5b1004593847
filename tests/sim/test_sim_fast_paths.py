"""Scalar fast paths used by the simulator's closed loop, against the array code they replace.

Tolerance: exact equality where the fast path performs the same float64
operations in the same order (math's and numpy's elementary functions agree
on this platform); the issue allows 1e-12 rad, so a platform whose libm
differs from numpy's by an ulp would still pass the ``atol`` checks.
"""

from __future__ import annotations

import numpy as np
import pytest

from delta.errors import UnreachablePoseError
from delta.kinematics import ik
from delta.params import DeltaParams
from delta.workspace import sample_workspace


@pytest.mark.parametrize("params", [DeltaParams.table1(), DeltaParams.nominal()])
def test_ik_of_few_points_matches_the_batch(params):
    P = sample_workspace(params, np.random.default_rng(11), 400)
    batch = ik(params, P)  # 400 points: the array path
    singles = np.array([ik(params, p) for p in P])
    pairs = np.concatenate([ik(params, P[i:i + 2]) for i in range(0, len(P), 2)])
    fours = ik(params, P[:4])
    np.testing.assert_allclose(singles, batch, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pairs, batch, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fours, batch[:4], rtol=0, atol=1e-12)
    assert singles.shape == (400, 3) and ik(params, P[:1]).shape == (1, 3)


@pytest.mark.parametrize("P, match", [
    ([0.0, 0.0, -0.5], "below the base plane"),
    ([5.0, 0.0, 1.0], "outside the workspace"),
    ([[0.0, 0.0, 0.9], [5.0, 0.0, 1.0]], "outside the workspace"),
])
def test_ik_of_few_points_refuses_unreachable(P, match):
    with pytest.raises(UnreachablePoseError, match=match):
        ik(DeltaParams.table1(), np.array(P))


def test_ik_of_few_points_refuses_nan():
    with pytest.raises(ValueError, match="finite"):
        ik(DeltaParams.table1(), np.array([np.nan, 0.0, 0.9]))
