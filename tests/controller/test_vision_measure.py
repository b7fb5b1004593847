"""measure_ball on images from the exact renderer: known positions, method agreement, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from controller.vision import measure_ball
from delta.camera import BALL_RADIUS, Camera
from delta.interfaces import Window
from sim.exact_render import ball_coverage, image_from_coverage, render_ball

CAM = Camera.default()

# Ball centres (camera frame, m) from the optical axis to near the corners,
# at the ends of the 0.3-0.8 m depth range.
POSITIONS = [
    (0.0, 0.0, 0.3),
    (0.12, 0.08, 0.3),
    (-0.14, -0.10, 0.3),
    (0.0, 0.0, 0.8),
    (0.28, 0.20, 0.8),
]


@pytest.fixture(scope="module")
def noiseless():
    return {c: render_ball(CAM, np.array(c)) for c in POSITIONS}


@pytest.mark.parametrize("center", POSITIONS)
def test_exact_recovers_known_positions_on_noiseless_images(noiseless, center):
    c = np.array(center)
    m = measure_ball(noiseless[center], CAM, BALL_RADIUS, method="exact")
    # Measured worst case 0.014 % of depth over the benchmark grid (sub-pixel
    # edge errors of ~0.002 px after the curvature correction); 0.03 % leaves
    # room for platform rounding while staying 3x inside the 0.1 % goal.
    assert np.linalg.norm(m.position - c) <= 3e-4 * c[2]
    assert m.ok, m.flags
    assert m.residual_rms < 0.05  # px; noiseless sub-pixel edges scatter ~0.02 px


@pytest.mark.parametrize("center", POSITIONS)
def test_paper_recovers_known_positions_on_noiseless_images(noiseless, center):
    c = np.array(center)
    m = measure_ball(noiseless[center], CAM, BALL_RADIUS, method="paper")
    # The paper's model itself is off by <= 0.015 % (eq. 18's approximation,
    # see test_vision_paper); plus the edge errors above: 0.05 %.
    assert np.linalg.norm(m.position - c) <= 5e-4 * c[2]


def test_naive_is_clearly_worse_off_axis(noiseless):
    c = np.array(POSITIONS[1])
    naive = measure_ball(noiseless[POSITIONS[1]], CAM, BALL_RADIUS, method="naive").position
    exact = measure_ball(noiseless[POSITIONS[1]], CAM, BALL_RADIUS, method="exact").position
    # ~29 deg off-axis the apparent size no longer gives the depth (5.8 % error measured).
    assert np.linalg.norm(naive - c) > 0.02 * c[2]
    assert np.linalg.norm(naive - c) > 100 * np.linalg.norm(exact - c)


@pytest.mark.parametrize("depth", [0.3, 0.8])
def test_methods_agree_on_the_optical_axis(noiseless, depth):
    img = noiseless[(0.0, 0.0, depth)]
    p = {m: measure_ball(img, CAM, BALL_RADIUS, method=m).position for m in ("exact", "paper", "naive")}
    # exact and paper solve the same on-axis geometry (a circle): same answer
    # to well below the 0.1 % goal.
    assert np.linalg.norm(p["exact"] - p["paper"]) < 1e-4 * depth
    # naive differs on the axis only by the sphere's perspective term
    # sin^2(half-angle)/2: 0.2 % at 0.3 m, 0.03 % at 0.8 m.
    half = np.arcsin(BALL_RADIUS / depth)
    assert abs(p["naive"][2] - p["exact"][2]) < depth * (np.sin(half) ** 2 / 2 + 2e-4)
    for v in p.values():
        assert abs(v[0]) < 1e-5 and abs(v[1]) < 1e-5  # m: centred within 0.02 px


def test_noisy_image_still_within_goal():
    c = np.array((0.05, -0.03, 0.5))
    cov = ball_coverage(CAM, c)
    rng = np.random.default_rng(7)
    errs = [
        measure_ball(image_from_coverage(cov, rng=rng, noise_sigma=3.0), CAM, BALL_RADIUS).position - c
        for _ in range(8)
    ]
    # One frame at sigma = 3 grey levels scatters by ~0.03 % of depth (benchmark);
    # the mean of 8 must be within the 0.1 % goal.
    assert np.linalg.norm(np.mean(errs, axis=0)) < 1e-3 * c[2]


def test_window_gives_the_same_answer_as_the_full_frame(noiseless):
    c = POSITIONS[1]
    full = noiseless[c]
    u, v = CAM.project(np.array(c))
    win = Window.around(CAM, u, v, 120)
    crop = full[win.v0 : win.v0 + win.height, win.u0 : win.u0 + win.width]
    a = measure_ball(full, CAM, BALL_RADIUS).position
    b = measure_ball(crop, CAM, BALL_RADIUS, roi=win).position
    # Same pixels, same rays; only the background estimate's ring differs.
    np.testing.assert_allclose(a, b, atol=2e-6)


def test_rgb_and_grey_agree_and_dark_ball_works(noiseless):
    c = np.array(POSITIONS[2])
    grey = noiseless[POSITIONS[2]]
    rgb = np.repeat(grey[:, :, None], 3, axis=2)
    # Exact: cvtColor of equal channels gives the same uint8 grey image (integer arithmetic),
    # and from there one code path.
    np.testing.assert_array_equal(
        measure_ball(rgb, CAM, BALL_RADIUS).position, measure_ball(grey, CAM, BALL_RADIUS).position
    )
    dark = image_from_coverage(ball_coverage(CAM, c), background=200.0, ball=50.0)
    assert np.linalg.norm(measure_ball(dark, CAM, BALL_RADIUS).position - c) <= 3e-4 * c[2]


def test_same_image_same_numbers_bit_for_bit():
    c = np.array((0.02, 0.01, 0.45))
    imgs = [render_ball(CAM, c, rng=np.random.default_rng(3), noise_sigma=3.0) for _ in range(2)]
    np.testing.assert_array_equal(imgs[0], imgs[1])
    a = measure_ball(imgs[0], CAM, BALL_RADIUS, method="paper")
    b = measure_ball(imgs[1], CAM, BALL_RADIUS, method="paper")
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.edge_points, b.edge_points)
