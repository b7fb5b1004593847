"""The in-hand camera renderer and the impostor ball (rendering accuracy and errors)."""

from __future__ import annotations

import numpy as np
import pytest

from delta.camera import BALL_RADIUS, Camera
from delta.interfaces import Window
from sim.ball import (
    PROFILE_MOMENT,
    RAMP_WIDTHS,
    RingGeometry,
    create_ball,
    impostor_pose,
    move_ball,
    polygon_factor,
    ramp_profile,
)
from sim.errors import BallBehindCameraError, RenderError, WindowError
from sim.render import InHandCamera
from sim.render_check import check_rendering, image_moments, polygon_moments
from sim.sensor import uniform_u16

CAMERA = Camera.default()
IDENTITY = (np.eye(3), np.zeros(3))


@pytest.fixture(scope="module")
def renderer():
    """One camera (own DIRECT client) with one ball, shared by the module's tests."""
    cam = InHandCamera(CAMERA)
    cam.add_ball(BALL_RADIUS, (0.0, 0.0, 0.5))
    yield cam
    cam.close()


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


# ------------------------------------------------------------------ geometry
def test_ramp_profile_and_moment():
    # The profile is a symmetric transition 1 -> 0 (g(t) + g(1 - t) = 1), and its
    # second-moment constant is the closed form 1/56 of the quintic smootherstep.
    t = np.linspace(0, 1, 101)
    g = ramp_profile(t)
    assert g[0] == 1.0 and g[-1] == 0.0
    np.testing.assert_allclose(g + g[::-1], 1.0, atol=1e-12)
    assert PROFILE_MOMENT == pytest.approx(1 / 56, rel=1e-9)


def test_ring_geometry_area_matched():
    # r_c^2 + 2 m w^2 = R^2: the rim's integrated coverage is the disc's area.
    geo = RingGeometry(BALL_RADIUS)
    assert geo.ramp_centre**2 + 2 * PROFILE_MOMENT * geo.ramp_width**2 == pytest.approx(BALL_RADIUS**2)
    assert geo.inner < geo.hole_radius < geo.ramp_centre < geo.outer
    # A regular N-gon with circumradius k r has the area of the circle of radius r.
    n = 64
    assert n / 2 * polygon_factor(n) ** 2 * np.sin(2 * np.pi / n) == pytest.approx(np.pi)


def test_rim_variant_keeps_ramp_2_to_5_px(client):
    # The renderer draws the variant whose ramp is 2-5 px on the image over
    # 0.13-2 m (f = 600 px), switching between the three at ~0.32 m and ~0.8 m.
    ball = create_ball(client)
    assert len(ball.variants) == 1 and len(ball.geometries) == len(RAMP_WIDTHS) == 3
    for d in np.geomspace(0.13, 2.0, 40):
        _, geo = ball.variant_for(600.0 / d)
        assert 2.0 <= geo.ramp_width * 600.0 / d <= 5.0
    assert ball.variant_for(600.0 / 0.31)[1].ramp_width == RAMP_WIDTHS[0]
    assert ball.variant_for(600.0 / 0.5)[1].ramp_width == RAMP_WIDTHS[1]
    assert ball.variant_for(600.0 / 0.9)[1].ramp_width == RAMP_WIDTHS[2]
    assert len(ball.variants) == 3  # made on first use


def test_impostor_pose_is_tangent_cone():
    # The disc of radius R at sqrt(d^2 - R^2) from the eye subtends asin(R / d).
    rng = np.random.default_rng(3)
    for _ in range(5):
        c, eye = rng.normal(size=3), rng.normal(size=3)
        pos, q = map(np.array, impostor_pose(c, BALL_RADIUS, eye))
        d = np.linalg.norm(c - eye)
        D = np.linalg.norm(pos - eye)
        assert np.arctan(BALL_RADIUS / D) == pytest.approx(np.arcsin(BALL_RADIUS / d), rel=1e-12)
        # The disc normal (local +z rotated by q) points at the eye.
        x, y, z, w = q
        normal = np.array([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)])
        np.testing.assert_allclose(normal, (eye - c) / d, atol=1e-12)
    with pytest.raises(ValueError, match="inside the ball"):
        impostor_pose(np.zeros(3), BALL_RADIUS, np.array([0.0, 0.0, 0.01]))


# ------------------------------------------------------------------ accuracy
def test_silhouette_matches_true_sphere_over_fov_and_depth():
    # The renderer's target: centre <= 0.1 px, equivalent radius <= 0.05 % in both modes.
    # Measured on this grid (9 image positions x 4 depths + 8 random): 0.003 px and
    # 1.0e-4; the bounds below leave room for renderer/platform rounding but stay
    # well inside the target.
    out = check_rendering(CAMERA, np.random.default_rng(0), n_random=8)
    for mode in ("full", "window"):
        assert out[mode]["ball_centre_error_max_px"] < 0.02
        assert out[mode]["ball_radius_error_max_rel"] < 2.5e-4
        # No systematic size bias (a 0.1 % bias would scale calibrated lengths).
        assert abs(out[mode]["ball_radius_error_mean_rel"]) < 5e-5
    assert out["n_poses"] == 44


def test_silhouette_outside_the_specified_depths():
    # Beyond the 0.3-0.8 m the rim variants keep the error small:
    # measured 1.7e-5 at 0.15-0.2 m and 4.1e-4 at 1.0-1.2 m (a 10-14 px ball).
    near = check_rendering(CAMERA, np.random.default_rng(1), n_random=0, depths=(0.15, 0.2))
    far = check_rendering(CAMERA, np.random.default_rng(1), n_random=0, depths=(1.0, 1.2))
    assert near["ball_radius_error_max_rel"] < 1e-4 and near["ball_centre_error_max_px"] < 0.02
    assert far["ball_radius_error_max_rel"] < 6e-4 and far["ball_centre_error_max_px"] < 0.02


def test_pixel_convention_undistorted_centre():
    # Pixel (0, 0) is the centre of the top-left pixel: a ball on the optical
    # axis of an undistorted camera is centred on (cx, cy) to < 0.005 px (the
    # tiny renderer's own convention is off by (0.5, -0.5) px if uncorrected).
    cam = InHandCamera(CAMERA.without_distortion())
    try:
        ball = cam.add_ball(BALL_RADIUS, (0.0123, -0.0071, 0.6))
        img = cam.render(*IDENTITY)
        _, centre = image_moments(img, Window.full(cam.camera), cam.background, cam.ball_level)
        _, truth = polygon_moments(cam.expected_silhouette(*IDENTITY, ball, n=2000))
        np.testing.assert_allclose(centre, truth, atol=0.005)
    finally:
        cam.close()


def test_arbitrary_camera_pose(renderer):
    # View matrix: a rotated, translated camera sees the ball where the analytic
    # projection says (OpenCV axes), to the same accuracy as the identity pose.
    rng = np.random.default_rng(7)
    ball = renderer.balls[0]
    for _ in range(3):
        R, t = _rotation(rng), rng.normal(size=3)
        c_cam = np.array([*rng.uniform(-0.15, 0.15, 2), rng.uniform(0.4, 0.7)])
        ball.move(t + R @ c_cam)
        img = renderer.render(R, t)
        area, centre = image_moments(img, Window.full(CAMERA), renderer.background, renderer.ball_level)
        area_t, centre_t = polygon_moments(renderer.expected_silhouette(R, t, n=2000))
        assert np.linalg.norm(centre - centre_t) < 0.02
        assert abs(np.sqrt(area / area_t) - 1) < 2.5e-4


def test_levels_backdrop_and_ball(renderer):
    # Noiseless: backdrop exactly the background level, ball interior exactly the ball level.
    renderer.balls[0].move(np.array([0.0, 0.0, 0.5]))
    img = renderer.render(*IDENTITY)
    assert img.dtype == np.uint8 and img.shape == (CAMERA.height, CAMERA.width)
    assert img[0, 0] == round(renderer.background)
    v, u = round(CAMERA.cy), round(CAMERA.cx)
    assert np.all(img[v - 10:v + 10, u - 10:u + 10] == round(renderer.ball_level))


# ------------------------------------------------------------------ modes, noise
def test_window_equals_crop_of_full_frame(renderer):
    # Same noiseless pixels in both modes. The tiny renderer's rasteriser rounds
    # texture coordinates slightly differently under different off-centre frusta,
    # so a handful of rim pixels may differ by one grey level (never more).
    ball = renderer.balls[0]
    differing = 0
    for c in ([0.0, 0.0, 0.3], [0.2, -0.15, 0.55], [-0.35, 0.25, 0.8]):
        ball.move(np.array(c))
        full = renderer.render(*IDENTITY)
        u, v = CAMERA.project(np.array(c))
        w = Window.around(CAMERA, u, v, 96)
        win = renderer.render(*IDENTITY, window=w)
        crop = full[w.v0:w.v0 + w.height, w.u0:w.u0 + w.width]
        diff = np.abs(win.astype(int) - crop)
        assert diff.max() <= 1
        differing += int((diff > 0).sum())
    assert differing <= 10  # of 3 x 9216 pixels


def test_window_at_sensor_corner(renderer):
    # Windows touching the sensor's edges and corners render (the ideal region
    # then extends beyond the sensor because of the barrel distortion).
    for w in (Window(0, 0, 96, 96), Window(CAMERA.width - 96, CAMERA.height - 96, 96, 96),
              Window(0, 0, 1, 1)):
        img = renderer.render(*IDENTITY, window=w)
        assert img.shape == (w.height, w.width)


def test_noise_is_seeded_and_has_stated_sigma(renderer):
    renderer.balls[0].move(np.array([0.0, 0.0, 0.5]))
    w = Window(0, 0, 200, 200)  # backdrop only
    a = renderer.render(*IDENTITY, window=w, rng=np.random.default_rng(42))
    b = renderer.render(*IDENTITY, window=w, rng=np.random.default_rng(42))
    c = renderer.render(*IDENTITY, window=w, rng=np.random.default_rng(43))
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)
    # 40000 samples: the std of a rounded N(0, 2.5) is sqrt(2.5^2 + 1/12) = 2.52,
    # known to +-1 % (1 sigma 0.35 %); the mean to +-0.05 grey levels.
    assert np.std(a.astype(float)) == pytest.approx(np.hypot(renderer.noise_sigma, np.sqrt(1 / 12)), rel=0.02)
    assert np.mean(a.astype(float)) == pytest.approx(renderer.background, abs=0.1)


def test_noise_draws_are_uniform_16_bit_words():
    # uniform_u16 splits raw 64-bit outputs into four 16-bit words: they must
    # be uniform on 0..65535 and independent of their position in the word.
    draw = uniform_u16(np.random.default_rng(7), (401, 301))  # odd count: a partial word
    assert draw.dtype == np.uint16 and draw.shape == (401, 301)
    np.testing.assert_array_equal(draw, uniform_u16(np.random.default_rng(7), (401, 301)))
    flat = draw.ravel()[: (draw.size // 4) * 4].astype(float)
    for lane in range(4):  # each word position: mean 32767.5, sd 18918.6
        x = flat[lane::4]  # 30k samples: the mean is known to +-109 (1 sigma)
        assert abs(x.mean() - 32767.5) < 5 * 18918.6 / np.sqrt(x.size)
        assert x.std() == pytest.approx(65536 / np.sqrt(12), rel=0.01)
    # High byte: 256 equally likely bins; chi-square with 255 dof (mean 255,
    # sd 22.6) stays far below 400 for a uniform source.
    counts = np.bincount(flat.astype(np.int64) >> 8, minlength=256)
    expected = flat.size / 256
    assert ((counts - expected) ** 2 / expected).sum() < 400


# ------------------------------------------------------------------ bad input
def test_window_off_sensor_is_refused(renderer):
    for w in (Window(600, 0, 96, 96), Window(-1, 0, 10, 10), Window(0, 400, 96, 96)):
        with pytest.raises(WindowError, match="not inside the 640x480 sensor"):
            renderer.render(*IDENTITY, window=w)


def test_bad_pose_is_refused(renderer):
    with pytest.raises(RenderError, match="rotation matrix"):
        renderer.render(2 * np.eye(3), np.zeros(3))
    with pytest.raises(RenderError, match="rotation matrix"):
        renderer.render(np.diag([1.0, 1.0, -1.0]), np.zeros(3))  # a reflection
    with pytest.raises(RenderError, match="3 finite numbers"):
        renderer.render(np.eye(3), np.array([0.0, np.nan, 0.0]))


def test_camera_inside_ball_is_refused(renderer):
    ball = renderer.balls[0]
    ball.move(np.array([0.0, 0.0, 0.01]))
    with pytest.raises(RenderError, match="inside the ball"):
        renderer.render(*IDENTITY)
    # The failed render put the ball back where it was.
    np.testing.assert_allclose(ball.position(), [0.0, 0.0, 0.01])


def test_ball_behind_camera(renderer):
    # A real camera simply does not see it: the image is the backdrop. Asking
    # for its silhouette (ground truth) is an error that says why.
    renderer.balls[0].move(np.array([0.0, 0.0, -0.5]))
    img = renderer.render(*IDENTITY)
    assert np.all(img == round(renderer.background))
    with pytest.raises(BallBehindCameraError, match="in front of the camera"):
        renderer.expected_silhouette(*IDENTITY)


def test_ball_api_rejects_bad_values(client):
    with pytest.raises(ValueError, match="ball radius"):
        create_ball(client, radius=0.001)
    ball = create_ball(client, position=(0.1, 0.2, 0.3))
    np.testing.assert_allclose(ball.position(), [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="3 finite numbers"):
        move_ball(client, ball.body, np.array([0.0, np.inf, 0.0]))
