"""The batched ellipse fit against the one-set fit it stands in for."""

from __future__ import annotations

import numpy as np
import pytest

from controller.vision.conic import fit_conic, robust_fit
from controller.vision.conic_batch import direct_fits, robust_fits
from controller.vision.errors import BallOccludedError


def _ellipses(rng, n_sets=40, n_pts=150, noise=0.03):
    t = np.linspace(0, 2 * np.pi, n_pts, endpoint=False)
    x, y = np.zeros((n_sets, n_pts)), np.zeros((n_sets, n_pts))
    for j in range(n_sets):
        a = rng.uniform(8, 80)
        b, ang = a * rng.uniform(0.75, 1.0), rng.uniform(0, np.pi)
        cx, cy = rng.uniform(50, 600), rng.uniform(50, 430)
        ex, ey = a * np.cos(t), b * np.sin(t)
        x[j] = cx + ex * np.cos(ang) - ey * np.sin(ang) + rng.normal(0, noise, n_pts)
        y[j] = cy + ex * np.sin(ang) + ey * np.cos(ang) + rng.normal(0, noise, n_pts)
    valid = rng.random((n_sets, n_pts)) > 0.1  # dropped rays
    return x, y, valid


def test_direct_fit_is_opencvs_fit():
    x, y, valid = _ellipses(np.random.default_rng(0))
    conics, ok = direct_fits(x, y, valid.astype(float))
    assert ok.all()
    for j in range(len(x)):
        # Same minimiser; cv2 returns its ellipse in float32 (~1e-7 relative),
        # which bounds the agreement of the unit-norm conics (measured 8e-10).
        ref = fit_conic(np.c_[x[j][valid[j]], y[j][valid[j]]])
        np.testing.assert_allclose(conics[j], ref, rtol=0, atol=1e-8)


def test_robust_fits_reject_the_same_outliers_as_robust_fit():
    rng = np.random.default_rng(1)
    x, y, valid = _ellipses(rng)
    x[::3, 5] += 2.0  # a 2 px outlier in every third set
    y[1::4, 17] -= 1.0
    for j, fit in enumerate(robust_fits(x, y, valid)):
        ref = robust_fit(np.c_[x[j][valid[j]], y[j][valid[j]]])
        np.testing.assert_array_equal(fit.inliers, ref.inliers)
        np.testing.assert_allclose(fit.conic, ref.conic, rtol=0, atol=1e-8)
        # RMS Sampson distance ~0.03 px; the two conics' 1e-8 difference moves it by < 1e-4 of itself.
        assert fit.rms == pytest.approx(ref.rms, rel=1e-4)


def test_sets_without_enough_points_get_the_one_set_error():
    x, y, valid = _ellipses(np.random.default_rng(2), n_sets=3)
    valid[1] = np.arange(valid.shape[1]) < 11  # 11 points: below MIN_INLIERS
    out = robust_fits(x, y, valid)
    assert isinstance(out[1], BallOccludedError) and "only 11 edge points" in str(out[1])
    with pytest.raises(BallOccludedError, match="only 11 edge points"):
        robust_fit(np.c_[x[1][valid[1]], y[1][valid[1]]])
    assert not isinstance(out[0], BallOccludedError) and not isinstance(out[2], BallOccludedError)
