"""Calibration pose selection: distances, visibility, determinism, tour."""

import numpy as np
import pytest

from calibration.errors import PoseSelectionError
from calibration.poses import DEFAULT_BALL, ball_visible, select_poses, tour_order
from delta import DeltaParams
from delta.camera import Camera, CameraMount
from delta.kinematics import fk
from delta.workspace import singularity_distance


def _select(seed, n=50, **kw):
    return select_poses(DeltaParams.nominal(), np.random.default_rng(seed), n, camera=Camera.default(),
                        mount=CameraMount(), **kw)


def test_poses_are_near_the_boundary_and_see_the_ball():
    ps = _select(0)
    nominal = DeltaParams.nominal()
    d = singularity_distance(nominal, ps.P)
    assert np.all((d >= 0.05) & (d <= 0.10))
    np.testing.assert_allclose(fk(nominal, ps.q), ps.P, atol=1e-9)
    assert np.all(ball_visible(Camera.default(), CameraMount(), ps.P, DEFAULT_BALL))
    depth = DEFAULT_BALL[2] - ps.P[:, 2] - CameraMount().offset[2]
    assert np.all((depth >= 0.3) & (depth <= 0.8))


def test_same_seed_same_poses():
    a, b = _select(3), _select(3)
    assert np.array_equal(a.P, b.P) and np.array_equal(a.q, b.q)
    assert not np.array_equal(a.P, _select(4).P)


def test_tour_is_a_permutation_starting_near_the_start():
    q = np.random.default_rng(0).uniform(-0.5, 0.5, (30, 3))
    order = tour_order(q, start_q=q[17] + 1e-3)
    assert sorted(order) == list(range(30)) and order[0] == 17


def test_impossible_request_is_refused():
    with pytest.raises(PoseSelectionError, match=r"no 5 candidate poses .*only 0 of 5 points"):
        _select(0, n=5, ball=np.array([0.0, 0.0, 5.0]), max_draws=20_000)
