"""Singularity distances and the workspace sampler."""

import numpy as np
import pytest

from delta import DeltaParams, UnreachablePoseError
from delta.kinematics import ik, jacobian
from delta.workspace import (
    boundary_margin,
    reachable,
    sample_workspace,
    singularity_distance,
)


def test_boundary_margin_is_a_cartesian_distance():
    """Stepping 1 mm along the margin's gradient changes it by ~1 mm (unit gradient)."""
    params = DeltaParams.nominal()
    P = sample_workspace(params, np.random.default_rng(0), 50)
    h = 1e-6
    grads = np.stack(
        [(boundary_margin(params, P + h * e) - boundary_margin(params, P - h * e)) / (2 * h)
         for e in np.eye(3)], axis=-1)
    # Point-to-circle distances have gradient norm exactly 1 (away from the circle's axis).
    np.testing.assert_allclose(np.linalg.norm(grads, axis=-1), 1.0, atol=1e-6)


def test_margin_vanishes_at_full_stretch():
    params = DeltaParams.nominal()
    # Straight down along the axis until leg 1 stretches: walk outward and find the sign change.
    zs = np.linspace(0.8, 1.6, 4001)
    m = np.min(boundary_margin(params, np.stack([np.zeros_like(zs)] * 2 + [zs], axis=1)), axis=1)
    z_edge = zs[np.argmax(m < 0)]
    # On the axis the stretched pose has B at H + a cos(theta), with sqrt((a + rho)^2) = b.
    assert 1.45 < z_edge < 1.5
    assert not reachable(params, np.array([0, 0, z_edge + 0.01]))


def test_jacobian_degenerates_near_the_boundary():
    params = DeltaParams.nominal()
    far = sample_workspace(params, np.random.default_rng(1), 50, distance_range=(0.2, 1.0))
    near = sample_workspace(params, np.random.default_rng(1), 50, distance_range=(0.0, 0.01))
    cond = lambda P: np.linalg.cond(jacobian(params, ik(params, P)))  # noqa: E731
    assert np.median(cond(near)) > 3 * np.median(cond(far))


def test_sampler_respects_distance_range_and_is_seeded():
    params = DeltaParams.nominal()
    a = sample_workspace(params, np.random.default_rng(7), 300, distance_range=(0.05, 0.10))
    b = sample_workspace(params, np.random.default_rng(7), 300, distance_range=(0.05, 0.10))
    np.testing.assert_array_equal(a, b)
    d = singularity_distance(params, a)
    assert a.shape == (300, 3) and d.min() >= 0.05 and d.max() <= 0.10


def test_sampler_reports_impossible_requests():
    with pytest.raises(UnreachablePoseError, match="widen distance_range"):
        sample_workspace(DeltaParams.nominal(), np.random.default_rng(0), 10,
                         distance_range=(5.0, 6.0), max_draws=2000)
    with pytest.raises(ValueError, match="distance_range"):
        sample_workspace(DeltaParams.nominal(), np.random.default_rng(0), 10, distance_range=(0.2, 0.1))
