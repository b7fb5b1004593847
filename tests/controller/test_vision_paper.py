"""The paper's eqs. 9-22 and the exact cone solution on analytic silhouettes (no image)."""

from __future__ import annotations

import numpy as np
import pytest

from controller.vision.exact import sphere_from_cone
from controller.vision.paper import measure_paper, model_2d
from delta.camera import BALL_RADIUS, sphere_conic

R = BALL_RADIUS


def _grid():
    for z in (0.3, 0.55, 0.8):
        for fx, fy in [(0, 0), (0.8, 0), (0, 0.8), (0.8, 0.8), (-0.8, 0.6), (0.5, -0.3)]:
            # Fractions of the 640x480, f = 600 px half field of view.
            yield np.array([fx * 0.45 * z, fy * 0.34 * z, z])


@pytest.mark.parametrize(("L", "C"), [(0.0, 0.3), (0.12, 0.3), (-0.3, 0.8), (0.05, 0.55)])
def test_2d_model_converges_to_the_tangent_circle(L, C):
    d, beta, g = np.hypot(L, C), np.arctan2(L, C), np.arcsin(R / np.hypot(L, C))
    x1, x2 = np.tan(beta - g), np.tan(beta + g)
    lb, cb, it = model_2d(x1, x2, R)
    # The fixed point is the exact circle tangent to both rays (eqs. 10-12);
    # the iteration stops at 1e-12 relative change.
    assert abs(lb - L) < 1e-9 and abs(cb - C) < 1e-9
    assert 1 <= it < 50
    assert d > R


@pytest.mark.parametrize("c", list(_grid()))
def test_exact_cone_solution_is_exact(c):
    conic = sphere_conic(c, R)
    pos, asym = sphere_from_cone(conic / np.linalg.norm(conic), R)
    np.testing.assert_allclose(pos, c, atol=1e-12)  # closed form: rounding only
    assert asym < 1e-9


@pytest.mark.parametrize("c", list(_grid()))
def test_paper_model_error_is_far_below_the_goal(c):
    r = measure_paper(sphere_conic(c, R), R)
    # Eq. (18) (b = a cos theta_z) drops terms of order
    # sin^2(half-angle) tan^2(theta_z): measured <= 0.015 % of depth on this grid.
    assert np.linalg.norm(r.position - c) < 2e-4 * c[2]
    assert r.correction_iterations <= 6  # the paper: "usually two or three cycles"


def test_correction_is_what_makes_the_paper_accurate_off_axis():
    c = np.array([0.8 * 0.45 * 0.3, 0.8 * 0.34 * 0.3, 0.3])
    r = measure_paper(sphere_conic(c, R), R)
    # The simplified model on the row through the ellipse centre is off by ~0.5 %.
    assert np.linalg.norm(r.position_simplified - c) > 3e-3 * c[2]
    assert np.linalg.norm(r.position - c) < 2e-4 * c[2]


def test_on_the_horizontal_axis_the_simplified_model_is_already_exact():
    c = np.array([0.12, 0.0, 0.3])
    r = measure_paper(sphere_conic(c, R), R)
    # The image row through the centre is then the major axis, in the ball's plane.
    np.testing.assert_allclose(r.position_simplified, c, atol=1e-12)
    np.testing.assert_allclose(r.position, c, atol=1e-12)
