"""Still-ball frames, odd cases: polarity, full frames, stack size, shifted and bad frames, batched fits."""

from __future__ import annotations

import numpy as np
import pytest
from tolerances import assert_close_ulps

from calibration.capture import VisionMeasure
from controller.vision import (
    BallMeasurement,
    BallNotVisibleError,
    BallOccludedError,
    VisionError,
    measure_ball,
    measure_still,
)
from controller.vision.conic import MIN_INLIERS, robust_fit
from controller.vision.conic_batch import direct_fits, robust_fits
from delta.camera import BALL_RADIUS, Camera
from delta.interfaces import Frame, Window
from sim.exact_render import ball_coverage, image_from_coverage

CAM = Camera.default()
C = np.array([0.07, -0.05, 0.45])  # off-axis: distortion matters
#: Identical frames: same edge points bit for bit; the float64 batched fit and
#: cv2.fitEllipseDirect's float32 output agree to this (see test_vision_still.py).
SAME_POSITION_M = 2e-8


def _window(c=C, size=72):
    u, v = CAM.project(c)
    return Window.around(CAM, u, v, size)


def _images(n, seed, c=C, win="auto", noise=3.0, background=60.0, ball=200.0):
    win = _window(c) if win == "auto" else win
    cov = ball_coverage(CAM, c, window=win)
    rng = np.random.default_rng(seed)
    return [image_from_coverage(cov, rng=rng, noise_sigma=noise, background=background, ball=ball)
            for _ in range(n)], win


def _assert_same_as_single(img, win, results):
    one = measure_ball(img, CAM, BALL_RADIUS, roi=win)
    for r in results:
        assert isinstance(r, BallMeasurement)
        # Batched vs single-frame arithmetic: 64 ulps of the largest coordinate (~1e-11 px);
        # reductions over differently shaped arrays may sum in another order.
        assert_close_ulps(r.edge_points, one.edge_points, ulps=64)
        np.testing.assert_allclose(r.position, one.position, rtol=0, atol=SAME_POSITION_M)
        assert (r.flags, r.n_rays, r.n_rejected) == (one.flags, one.n_rays, one.n_rejected)


def test_a_dark_ball_on_a_bright_background_is_measured_as_one_by_one():
    (img,), win = _images(1, 0, background=200.0, ball=60.0)  # polarity -1
    _assert_same_as_single(img, win, measure_still([img] * 3, CAM, BALL_RADIUS, roi=win))
    imgs, _ = _images(8, 1, background=200.0, ball=60.0, win=win)
    out = measure_still(imgs, CAM, BALL_RADIUS, roi=win)
    assert all(isinstance(r, BallMeasurement) and r.ok for r in out)
    # Per frame within the single-frame noise (sigma ~60 um in depth at 0.45 m here; measured max 0.2 mm).
    assert max(np.linalg.norm(r.position - C) for r in out) < 0.5e-3


@pytest.mark.parametrize("c", [C, np.array([-0.15, 0.1, 0.4])])
def test_full_frames_use_the_blob_patch_and_its_offsets(c):
    # roi=None: the blob is found in a patch (x0, y0 != 0) of the 640x480 mean image.
    (img,), _ = _images(1, 2, c=c, win=None)
    _assert_same_as_single(img, None, measure_still(np.stack([img, img]), CAM, BALL_RADIUS))
    rgb = np.repeat(img[:, :, None], 3, axis=2)
    _assert_same_as_single(img, None, measure_still([rgb], CAM, BALL_RADIUS))


def test_a_stack_of_one_is_measure_ball():
    (img,), win = _images(1, 3)
    _assert_same_as_single(img, win, measure_still([img], CAM, BALL_RADIUS, roi=win))
    _assert_same_as_single(img, win, measure_still(img[None], CAM, BALL_RADIUS, roi=win))


@pytest.mark.parametrize(("depth", "size", "n_rays"), [(2.6, 24, 48), (0.3, 100, 236), (0.1, 300, 256)])
def test_ray_count_extremes_give_the_single_frame_edges(depth, size, n_rays):
    # 2.6 m: apparent radius 4.4 px (MIN_RADIUS_PX 4), the 48-ray floor; 0.1 m: the 256-ray cap.
    c = np.array([0.01, 0.005, depth])
    (img,), win = _images(1, 4, c=c, win=_window(c, size))
    out = measure_still([img, img], CAM, BALL_RADIUS, roi=win)
    assert out[0].n_rays == n_rays
    one = measure_ball(img, CAM, BALL_RADIUS, roi=win)
    for r in out:
        assert_close_ulps(r.edge_points, one.edge_points, ulps=64)  # batched vs single: see above
        # Depth ~ 1 / apparent radius: cv2's float32 ellipse (~6e-8 relative) costs more at
        # 2.6 m (measured 9e-7 m) than the 2e-8 m at 0.45 m; 1e-6 of the depth bounds all three.
        np.testing.assert_allclose(r.position, one.position, rtol=0, atol=1e-6 * depth)


@pytest.mark.parametrize("shift_px", [1.0, 2.0, 3.0, 5.0])
@pytest.mark.parametrize("n_moved", [1, 5])
def test_shifted_frames_are_measured_right_or_not_passed_as_good(shift_px, n_moved):
    # Noiseless frames: the single-frame bias here is 12 um. Rays from the mean
    # image's centre, off the frame's own by up to ~1.5 px, add at most 15 um
    # (measured: worst ok frame 27 um over 1..5 px, 1/10..9/10 frames moved);
    # 50 um is 1.1e-4 of the depth, below one noisy frame's spread (~60-130 um).
    win = _window()
    moved_c = C + np.array([shift_px * C[2] / CAM.fx, 0.0, 0.0])
    moved, _ = _images(n_moved, 5, c=moved_c, win=win, noise=0.0)
    still, _ = _images(10 - n_moved, 6, win=win, noise=0.0)
    out = measure_still(moved + still, CAM, BALL_RADIUS, roi=win)
    truths = [moved_c] * n_moved + [C] * (10 - n_moved)
    for r, truth in zip(out, truths, strict=True):
        if isinstance(r, BallMeasurement) and r.ok:
            assert np.linalg.norm(r.position - truth) < 50e-6
    if n_moved == 1:
        # The other nine are untouched by it; a frame 3+ px from the mean is not passed as good.
        assert all(isinstance(r, BallMeasurement) and r.ok for r in out[1:])
        if shift_px >= 3.0:
            assert isinstance(out[0], VisionError)
        if shift_px <= 1.0:
            assert isinstance(out[0], BallMeasurement) and out[0].ok


def test_an_occluded_or_specular_frame_is_flagged_or_rejected_and_spares_the_others():
    imgs, win = _images(8, 7)
    u, v = CAM.project(C)
    cx, cy = round(u - win.u0), round(v - win.v0)
    imgs[0] = imgs[0].copy()
    imgs[0][:, cx + 15 : cx + 25] = 60  # a background-coloured bar over the right edge
    imgs[1] = imgs[1].copy()
    imgs[1][cy - 4 : cy + 4, cx + 16 : cx + 24] = 255  # a specular spot on the rim
    out = measure_still(imgs, CAM, BALL_RADIUS, roi=win)
    for j in (0, 1):
        single = measure_ball(imgs[j], CAM, BALL_RADIUS, roi=win) if j == 1 else None
        assert isinstance(out[j], VisionError) or not out[j].ok
        if single is not None:
            assert not single.ok  # the one-by-one path flags it too
    assert all(isinstance(r, BallMeasurement) and r.ok for r in out[2:])


def test_a_frame_showing_only_a_sliver_of_edge_gets_the_too_few_points_error():
    imgs, win = _images(6, 8)
    u, _ = CAM.project(C)
    cx = round(u - win.u0)
    imgs[0] = np.full_like(imgs[0], 60)
    imgs[0][:, cx + 22 :] = imgs[1][:, cx + 22 :]  # only the outermost right rim left
    out = measure_still(imgs, CAM, BALL_RADIUS, roi=win)
    assert isinstance(out[0], BallOccludedError) and "edge points found" in str(out[0])
    assert all(isinstance(r, BallMeasurement) and r.ok for r in out[1:])


def test_degenerate_point_sets_fail_their_own_row_only():
    rng = np.random.default_rng(9)
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    good_x = 300 + 20 * np.cos(t) + rng.normal(0, 0.03, 40)
    good_y = 200 + 20 * np.sin(t) + rng.normal(0, 0.03, 40)
    line = np.linspace(0, 100, 40)
    x = np.array([good_x, line, np.full(40, 5.0), np.zeros(40), line])
    y = np.array([good_y, 0.5 * line, np.full(40, 5.0), np.zeros(40), np.full(40, 7.0)])
    with np.errstate(divide="raise", over="raise", invalid="raise"):  # no NaN/inf on the way either
        conics, ok = direct_fits(x, y, np.ones_like(x))
    assert ok.tolist() == [True, False, False, False, False]
    alone, _ = direct_fits(x[:1], y[:1], np.ones((1, 40)))
    np.testing.assert_allclose(conics[0], alone[0], rtol=0, atol=1e-12)
    valid = np.ones(x.shape, bool)
    valid[3, MIN_INLIERS - 1 :] = False  # 11 valid points
    fits = robust_fits(x, y, valid)
    ref = robust_fit(np.c_[good_x, good_y])
    np.testing.assert_array_equal(fits[0].inliers, ref.inliers)
    assert all(isinstance(f, BallOccludedError) for f in fits[1:])
    assert "only 11 edge points" in str(fits[3])


def _frames(images, win):
    return [Frame(t=j / 120, image=im, window=win, q=np.zeros(3), index=j) for j, im in enumerate(images)]


def test_vision_measure_many_gives_none_for_rejected_and_flagged_frames():
    imgs, win = _images(6, 10)
    u, v = CAM.project(C)
    cx, cy = round(u - win.u0), round(v - win.v0)
    imgs[1] = np.full_like(imgs[0], 60)  # dropped frame
    imgs[4] = imgs[4].copy()
    imgs[4][cy - 4 : cy + 4, cx + 16 : cx + 24] = 255  # flagged (specular rim)
    vm = VisionMeasure(CAM)
    out = vm.many(_frames(imgs, win))
    assert [p is None for p in out] == [False, True, False, False, True, False]
    for j in (0, 2, 3, 5):  # the rest: as the one-frame measure gives them (within the fits' agreement)
        np.testing.assert_allclose(out[j], vm(_frames([imgs[j]], win)[0])[0], rtol=0, atol=2e-5)
    with pytest.raises(BallNotVisibleError, match="no ball"):
        vm.many(_frames([np.full_like(imgs[0], 60)] * 3, win))


# Frames that differ from the others, and non-finite points in the batched fit.

def _setup(n, seed):
    u, v = CAM.project(C)
    win = Window.around(CAM, u, v, 72)
    cov = ball_coverage(CAM, C, window=win)
    return cov, win, np.random.default_rng(seed)


@pytest.mark.parametrize(("n_bad", "fill"), [(2, 255), (6, 0)])
def test_saturated_or_black_frames_do_not_poison_the_good_frames(n_bad, fill):
    # 2 all-white (or 6 all-black) frames of 20 move the mean image's
    # background by more than LEVEL_OUTLIER_FRACTION * contrast: judged against
    # the mean's levels, every good frame would lose all its rays. Each frame
    # is judged against its own levels instead, as measure_ball judges it.
    cov, win, rng = _setup(20, 0)
    imgs = [image_from_coverage(cov, rng=rng, noise_sigma=3.0) for _ in range(20)]
    for j in range(n_bad):
        imgs[j] = np.full_like(imgs[0], fill)
    assert all(measure_ball(im, CAM, BALL_RADIUS, roi=win).ok for im in imgs[n_bad:])
    out = measure_still(imgs, CAM, BALL_RADIUS, roi=win)
    assert all(isinstance(r, BallMeasurement) and r.ok for r in out[n_bad:])


def test_frame_to_frame_brightness_flicker_keeps_the_frames():
    # Alternate frames +-25 grey levels (exposure/lighting flicker): each frame is fine alone.
    cov, win, rng = _setup(20, 1)
    imgs = [image_from_coverage(cov, rng=rng, noise_sigma=3.0, background=60 + o, ball=200 + o)
            for o in [25, -25] * 10]
    assert all(measure_ball(im, CAM, BALL_RADIUS, roi=win).ok for im in imgs)
    out = measure_still(imgs, CAM, BALL_RADIUS, roi=win)
    assert all(isinstance(r, BallMeasurement) and r.ok for r in out)


def test_a_non_finite_point_fails_its_row_not_the_batch():
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    x = np.array([300 + 20 * np.cos(t)] * 2)
    y = np.array([200 + 20 * np.sin(t)] * 2)
    x[1, 0] = np.nan
    _, ok = direct_fits(x, y, np.ones_like(x))
    assert ok.tolist() == [True, False]
    fits = robust_fits(x, y, np.ones(x.shape, bool))
    assert not isinstance(fits[0], Exception)
    # As the one-set fit (cv2 refuses NaN): that row's set has no ellipse.
    assert isinstance(fits[1], BallOccludedError) and "non-finite" in str(fits[1])
