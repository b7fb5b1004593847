"""Bad images give a clear error (or a flag), never a plausible wrong number."""

from __future__ import annotations

import numpy as np
import pytest

from controller.vision import (
    BallNotVisibleError,
    BallOccludedError,
    BallTouchesBorderError,
    InvalidImageError,
    MultipleBlobsError,
    UnknownMethodError,
    VisionError,
    measure_ball,
)
from delta.camera import BALL_RADIUS, Camera
from delta.errors import RobotenisError
from delta.interfaces import Window
from sim.exact_render import ball_coverage, image_from_coverage, render_ball

CAM = Camera.default()
C = np.array([0.03, -0.02, 0.4])


@pytest.fixture(scope="module")
def ball():
    return render_ball(CAM, C, rng=np.random.default_rng(1), noise_sigma=3.0)


def test_errors_are_robotenis_errors():
    assert issubclass(VisionError, RobotenisError)


@pytest.mark.parametrize("value", [0, 255, 60])
def test_uniform_frames_have_no_ball(value):
    with pytest.raises(BallNotVisibleError, match="uniform image"):
        measure_ball(np.full((480, 640), value, np.uint8), CAM, BALL_RADIUS)


def test_noise_only_has_no_ball():
    img = np.clip(60 + np.random.default_rng(0).normal(0, 3, (480, 640)), 0, 255).astype(np.uint8)
    with pytest.raises(BallNotVisibleError, match="low-contrast"):
        measure_ball(img, CAM, BALL_RADIUS)


@pytest.mark.parametrize(
    ("image", "match"),
    [
        (np.zeros((480, 640), np.float64), "uint8"),
        (np.zeros((480, 640), np.uint16), "uint8"),
        (np.zeros((480, 640, 4), np.uint8), r"\(H, W\) or \(H, W, 3\)"),
        (np.zeros((480,), np.uint8), r"\(H, W\) or \(H, W, 3\)"),
        (np.zeros((100, 640), np.uint8), "does not match the camera's full frame"),
        ([[0, 1], [2, 3]], "numpy array"),
    ],
)
def test_wrong_type_dtype_or_shape(image, match):
    with pytest.raises(InvalidImageError, match=match):
        measure_ball(image, CAM, BALL_RADIUS)


def test_window_shape_must_match_roi(ball):
    with pytest.raises(InvalidImageError, match="does not match the window"):
        measure_ball(ball[:96, :96], CAM, BALL_RADIUS, roi=Window(0, 0, 100, 100))
    with pytest.raises(InvalidImageError, match="does not lie on"):
        measure_ball(ball[:96, :96], CAM, BALL_RADIUS, roi=Window(600, 0, 96, 96))


def test_unknown_method_lists_the_choices(ball):
    with pytest.raises(UnknownMethodError, match="exact, paper, naive"):
        measure_ball(ball, CAM, BALL_RADIUS, method="fast")


def test_two_balls_are_ambiguous():
    cov = ball_coverage(CAM, C) + ball_coverage(CAM, np.array([-0.1, 0.05, 0.5]))
    with pytest.raises(MultipleBlobsError, match="2 blobs"):
        measure_ball(image_from_coverage(cov), CAM, BALL_RADIUS)


def test_ball_partly_outside_the_image():
    img = render_ball(CAM, np.array([0.27, 0.0, 0.5]))
    with pytest.raises(BallTouchesBorderError, match="touches the image edge"):
        measure_ball(img, CAM, BALL_RADIUS)


def test_ball_cut_by_the_window(ball):
    u, v = CAM.project(C)
    win = Window(int(u) - 10, int(v) - 48, 96, 96)
    crop = ball[win.v0 : win.v0 + 96, win.u0 : win.u0 + 96]
    with pytest.raises(BallTouchesBorderError, match="touches the image edge"):
        measure_ball(crop, CAM, BALL_RADIUS, roi=win)


def _occlude(img, du0, du1):
    u, v = CAM.project(C)
    out = img.copy()
    out[int(v) - 60 : int(v) + 60, int(u) + du0 : int(u) + du1] = 60  # background-grey bar
    return out


@pytest.mark.parametrize(("du0", "du1"), [(10, 40), (20, 40)])
def test_occluded_ball_raises(ball, du0, du1):
    # The ball's image radius is ~28.5 px: a bar from +10 px hides ~1/3 of the
    # edge, one from +20 px cuts a chord the ellipse fit cannot explain.
    with pytest.raises(BallOccludedError):
        measure_ball(_occlude(ball, du0, du1), CAM, BALL_RADIUS)


def test_slightly_occluded_ball_is_flagged_and_still_right(ball):
    m = measure_ball(_occlude(ball, 27, 40), CAM, BALL_RADIUS)
    assert not m.ok and "rejected" in m.flags[0]
    # The remaining 88 % of the edge still fits the sphere: within the goal.
    assert np.linalg.norm(m.position - C) < 1e-3 * C[2]


def test_specular_spot_inside_the_ball_is_harmless(ball):
    u, v = CAM.project(C)
    yy, xx = np.mgrid[0:480, 0:640]
    img = ball.copy()
    img[(xx - u + 8) ** 2 + (yy - v + 8) ** 2 < 16] = 255
    m = measure_ball(img, CAM, BALL_RADIUS)
    assert m.ok
    assert np.linalg.norm(m.position - C) < 1e-3 * C[2]


def test_ball_too_small():
    img = render_ball(CAM, np.array([0.0, 0.0, 3.0]))
    with pytest.raises(BallNotVisibleError, match="too small"):
        measure_ball(img, CAM, BALL_RADIUS)


def test_bad_radius(ball):
    with pytest.raises(InvalidImageError, match="radius"):
        measure_ball(ball, CAM, -1.0)


def test_wrong_camera_model_is_flagged_not_trusted():
    # A distorted image measured with a distortion-free model: the undistorted
    # silhouette is no longer a circular cone's section.
    c = np.array([0.28, 0.20, 0.8])
    img = render_ball(CAM, c)
    assert measure_ball(img, CAM, BALL_RADIUS).ok
    m = measure_ball(img, CAM.without_distortion(), BALL_RADIUS)
    assert any("wrong camera model" in f for f in m.flags)
