"""Averaging N measurements: mean, spread, rejection, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from controller.vision import BallNotVisibleError, average_measurements, measure_ball, measure_many
from delta.camera import BALL_RADIUS, Camera
from delta.interfaces import Window
from sim.exact_render import ball_coverage, image_from_coverage

CAM = Camera.default()


def test_mean_std_and_outlier_rejection_on_positions():
    rng = np.random.default_rng(0)
    p = np.array([0.01, 0.02, 0.5]) + rng.normal(0, 1e-4, (200, 3))
    p[5] += [0.0, 0.0, 0.01]  # a wild frame: 100 sigma off
    avg = average_measurements([*list(p), None])
    assert avg.n_used == 199 and avg.n_rejected == 2
    np.testing.assert_allclose(avg.position, p[np.arange(200) != 5].mean(axis=0))
    # sample std of 199 draws of sigma 1e-4: within ~15 %
    np.testing.assert_allclose(avg.std, 1e-4, rtol=0.15)
    np.testing.assert_allclose(avg.sem, avg.std / np.sqrt(199))


def test_nothing_usable_raises():
    with pytest.raises(BallNotVisibleError, match="none of 3 frames"):
        average_measurements([None, None, None])


def test_measure_many_averages_noisy_frames_and_rejects_empty_ones():
    c = np.array([-0.04, 0.03, 0.6])
    u, v = CAM.project(c)
    win = Window.around(CAM, u, v, 64)
    cov = ball_coverage(CAM, c, window=win)

    def frames(seed):
        rng = np.random.default_rng(seed)
        out = [image_from_coverage(cov, rng=rng, noise_sigma=3.0) for _ in range(30)]
        out[3] = np.full_like(out[0], 60)  # a dropped / empty frame
        return out

    avg = measure_many(frames(11), CAM, BALL_RADIUS, roi=win)
    # The empty frame is rejected; the 5-robust-sigma outlier test may also
    # drop a genuine frame from the tail of 29 (MAD of 29 samples is itself
    # ~15 % uncertain), never more than one here.
    assert avg.n_used + avg.n_rejected == 30 and 1 <= avg.n_rejected <= 2
    # One frame scatters ~0.1 mm at 0.6 m; the mean of 29 must be within the
    # 0.1 % goal and its standard error must explain the residual error.
    assert np.linalg.norm(avg.position - c) < 1e-3 * c[2]
    assert np.all(avg.std < 5e-4) and np.all(avg.std > 0)
    again = measure_many(frames(11), CAM, BALL_RADIUS, roi=win)
    np.testing.assert_array_equal(avg.position, again.position)  # same seed, same numbers


def test_flagged_measurements_are_rejected_unless_accepted():
    c = np.array([0.0, 0.0, 0.4])
    img = image_from_coverage(ball_coverage(CAM, c))
    u, v = CAM.project(c)
    img[int(v) - 40 : int(v) + 40, int(u) + 26 : int(u) + 40] = 60
    m = measure_ball(img, CAM, BALL_RADIUS)
    assert not m.ok
    with pytest.raises(BallNotVisibleError):
        average_measurements([m])
    assert average_measurements([m], accept_flagged=True).n_used == 1
