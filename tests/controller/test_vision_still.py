"""Frames of a still ball measured together: same results as one by one, bad frames rejected."""

from __future__ import annotations

import numpy as np
import pytest
from tolerances import assert_close_ulps

from controller.vision import (
    BallMeasurement,
    BallNotVisibleError,
    InvalidImageError,
    UnknownMethodError,
    VisionError,
    measure_ball,
    measure_still,
)
from delta.camera import BALL_RADIUS, Camera
from delta.interfaces import Window
from sim.exact_render import ball_coverage, image_from_coverage

CAM = Camera.default()
C = np.array([0.07, -0.05, 0.45])  # off-axis: distortion matters


def _window(c=C, size=72):
    u, v = CAM.project(c)
    return Window.around(CAM, u, v, size)


def _frames(n, seed, c=C, win=None):
    win = win or _window(c)
    cov = ball_coverage(CAM, c, window=win)
    rng = np.random.default_rng(seed)
    return [image_from_coverage(cov, rng=rng, noise_sigma=3.0) for _ in range(n)], win


@pytest.mark.parametrize("method", ["exact", "paper", "naive"])
def test_identical_frames_give_the_single_frame_measurement(method):
    # A stack of copies: its mean image is the frame, so the rays, levels and
    # every edge point are the single-frame scan's, bit for bit. The ellipse
    # fits are the same least-squares problem, solved in float64 here and by
    # cv2.fitEllipseDirect (float32 output: ~1e-7 relative) one by one, so the
    # positions agree to 2e-8 m at this depth (measured: 8e-9 m at 0.45 m;
    # the float32 error grows with depth, to ~1e-6 m at 2.6 m).
    (img,), win = _frames(1, 0)
    one = measure_ball(img, CAM, BALL_RADIUS, method=method, roi=win)
    for r in measure_still([img] * 3, CAM, BALL_RADIUS, method=method, roi=win):
        assert isinstance(r, BallMeasurement)
        np.testing.assert_allclose(r.position, one.position, rtol=0, atol=2e-8)
        # Batched vs single-frame arithmetic (another array layout): 64 ulps of the largest
        # coordinate, ~1e-11 px.
        assert_close_ulps(r.edge_points, one.edge_points, ulps=64)
        assert r.flags == one.flags


def test_noisy_frames_agree_with_one_by_one_measurement():
    imgs, win = _frames(40, 1)
    together = np.array([r.position for r in measure_still(imgs, CAM, BALL_RADIUS, roi=win)])
    alone = np.array([measure_ball(im, CAM, BALL_RADIUS, roi=win).position for im in imgs])
    spread = alone.std(axis=0)
    # Same pixels, rays from the mean image instead of each frame's own blob:
    # per frame the two differ by a part of the noise spread (measured: at
    # most 0.33 of it), and the means by well under the standard error (0.15 of it).
    assert np.all(np.abs(together - alone) < 0.5 * spread)
    assert np.all(np.abs(together.mean(axis=0) - alone.mean(axis=0)) < 0.3 * spread / np.sqrt(len(imgs)))
    assert np.all(together.std(axis=0) < 1.2 * spread)
    # ...and both are right: the mean of 40 within 0.1 % of the depth.
    assert np.linalg.norm(together.mean(axis=0) - C) < 1e-3 * C[2]


def test_bad_frames_are_reported_per_frame_not_averaged_in():
    imgs, win = _frames(12, 2)
    imgs[3] = np.full_like(imgs[0], 60)  # a dropped frame: no ball
    moved, _ = _frames(1, 3, c=C + np.array([0.004, 0.0, 0.0]), win=win)  # the ball ~5 px away
    imgs[7] = moved[0]
    out = measure_still(imgs, CAM, BALL_RADIUS, roi=win)
    assert isinstance(out[3], VisionError) and isinstance(out[7], VisionError)
    good = [r for j, r in enumerate(out) if j not in (3, 7)]
    assert all(isinstance(r, BallMeasurement) and r.ok for r in good)
    assert np.linalg.norm(np.mean([r.position for r in good], axis=0) - C) < 1e-3 * C[2]


def test_stack_array_and_list_give_the_same_numbers():
    imgs, win = _frames(5, 4)
    a = measure_still(imgs, CAM, BALL_RADIUS, roi=win)
    b = measure_still(np.stack(imgs), CAM, BALL_RADIUS, roi=win)
    rgb = measure_still([np.repeat(im[:, :, None], 3, axis=2) for im in imgs], CAM, BALL_RADIUS, roi=win)
    for x, y, z in zip(a, b, rgb, strict=True):
        # Exact: the list, the stack and the RGB frames become the same uint8 grey stack
        # (cvtColor of equal channels is exact integer arithmetic), then one code path.
        np.testing.assert_array_equal(x.position, y.position)
        np.testing.assert_array_equal(x.position, z.position)


def test_bad_input_is_refused():
    imgs, win = _frames(2, 5)
    with pytest.raises(InvalidImageError, match="no images"):
        measure_still([], CAM, BALL_RADIUS, roi=win)
    with pytest.raises(InvalidImageError, match="does not match"):
        measure_still([im[:-1] for im in imgs], CAM, BALL_RADIUS, roi=win)
    with pytest.raises(InvalidImageError, match="uint8"):
        measure_still([im.astype(np.float32) for im in imgs], CAM, BALL_RADIUS, roi=win)
    with pytest.raises(UnknownMethodError, match="unknown method"):
        measure_still(imgs, CAM, BALL_RADIUS, method="guess", roi=win)
    with pytest.raises(InvalidImageError, match="radius"):
        measure_still(imgs, CAM, -1.0, roi=win)
    with pytest.raises(BallNotVisibleError, match="no ball"):
        measure_still([np.full_like(imgs[0], 60)] * 4, CAM, BALL_RADIUS, roi=win)
