"""The exact ground-truth renderer (sim.exact_render) against the analytic sphere image."""

from __future__ import annotations

import numpy as np
import pytest
from tolerances import assert_close_ulps

from delta.camera import BALL_RADIUS, Camera, sphere_ellipse
from delta.interfaces import Window
from sim.exact_render import ball_coverage, image_from_coverage, render_ball

CAM = Camera.default()


@pytest.mark.parametrize("c", [(0.0, 0.0, 0.3), (0.1, -0.08, 0.4), (0.2, 0.15, 0.8)])
def test_coverage_area_matches_the_analytic_ellipse_without_distortion(c):
    cam = CAM.without_distortion()
    ell = sphere_ellipse(cam, np.array(c), BALL_RADIUS)
    area = ball_coverage(cam, np.array(c), supersample=16).sum()
    # 16x16 samples per edge pixel: area error per pixel <= 1/16 px^2 but
    # unbiased; summed over ~2 pi r edge pixels it stays below 0.05 %.
    assert area == pytest.approx(np.pi * ell.semi_major * ell.semi_minor, rel=5e-4)


def test_window_is_the_crop_of_the_full_frame():
    c = np.array([0.05, 0.02, 0.5])
    u, v = CAM.project(c)
    win = Window.around(CAM, u, v, 80)
    full = ball_coverage(CAM, c)
    part = ball_coverage(CAM, c, window=win)
    # A window vs the crop of the full frame: different array shapes through the same per-pixel
    # formulas; 16 ulps of full coverage (1.0), ~4e-15.
    assert_close_ulps(part, full[win.v0 : win.v0 + 80, win.u0 : win.u0 + 80], ulps=16)


def test_noise_is_seeded_and_levels_are_right():
    c = np.array([0.0, 0.0, 0.5])
    a = render_ball(CAM, c, rng=np.random.default_rng(5), noise_sigma=3.0)
    b = render_ball(CAM, c, rng=np.random.default_rng(5), noise_sigma=3.0)
    np.testing.assert_array_equal(a, b)
    clean = render_ball(CAM, c)
    assert clean.dtype == np.uint8 and clean[0, 0] == 60 and clean[240, 320] == 200
    assert np.std(a[:50, :50].astype(float)) == pytest.approx(3.0, rel=0.1)


def test_bad_arguments():
    with pytest.raises(ValueError, match="in front of the camera"):
        ball_coverage(CAM, np.array([0.0, 0.0, 0.01]))
    with pytest.raises(ValueError, match="Generator"):
        image_from_coverage(np.zeros((4, 4)), noise_sigma=1.0)
