"""The speed-ups of controller.vision against their slow, obvious references.

Each fast path (scalar cone eigen-solution, warm-started 2-D model, the
vectorised edge-window moments) is checked against the straightforward
numpy computation it replaced, on random inputs (fixed seeds).
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from controller.vision.edges import (
    EDGE_DROP_POSITIONS,
    EDGE_MOMENT_WEIGHTS,
    EDGE_WINDOW_HALF_WIDTHS,
    EDGE_WINDOW_SAMPLES,
)
from controller.vision.errors import BallOccludedError
from controller.vision.exact import sphere_from_cone
from controller.vision.measure import UNDISTORT_TOL_PX, undistort_iterations, undistort_points
from controller.vision.paper import model_2d
from delta.camera import BALL_RADIUS, Camera

R = BALL_RADIUS


def _eigh_reference(cone: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    """The sphere centre and asymmetry with numpy's symmetric eigen-solver."""
    w, v = np.linalg.eigh(cone)
    single = 0 if np.sign(w[0]) != np.sign(w[1]) else 2
    pair = [i for i in range(3) if i != single]
    lam_p = 0.5 * (w[pair[0]] + w[pair[1]])
    axis = v[:, single] * np.sign(v[2, single])
    return radius * np.sqrt(1 - lam_p / w[single]) * axis, abs(w[pair[0]] - w[pair[1]]) / abs(lam_p)


@pytest.mark.parametrize("seed", range(5))
def test_scalar_cone_solution_matches_eigh(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        c = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), rng.uniform(0.25, 0.9)])
        q = (c @ c - R * R) * np.eye(3) - np.outer(c, c)
        # Up to 1e-4 of the matrix: a few times what 0.05 px edge noise does.
        noise = rng.normal(0.0, 10 ** rng.uniform(-8, -4), (3, 3)) * np.abs(q).max()
        q = q + (noise + noise.T) / 2
        q = q / np.linalg.norm(q) * rng.choice([-1.0, 1.0])  # either sign convention
        pos, asym = sphere_from_cone(q, R)
        ref_pos, ref_asym = _eigh_reference(q, R)
        # Both are rounding-limited; the trigonometric eigenvalues lose a few
        # digits against eigh (measured 1e-12 relative), far below 1e-6 of depth.
        np.testing.assert_allclose(pos, ref_pos, rtol=0, atol=1e-10 * c[2])
        # The pair difference is computed across the axis, not from the
        # closed-form roots, so even asymmetries of 1e-7 keep ~6 digits.
        assert abs(asym - ref_asym) <= 1e-6 * ref_asym + 1e-12


@pytest.mark.parametrize(("L", "C"), [(0.0, 0.3), (0.12, 0.3), (-0.3, 0.8), (0.05, 0.55)])
def test_warm_started_2d_model_reaches_the_same_fixed_point(L, C):
    d, beta, g = np.hypot(L, C), np.arctan2(L, C), np.arcsin(R / np.hypot(L, C))
    x1, x2 = np.tan(beta - g), np.tan(beta + g)
    cold = model_2d(x1, x2, R)
    warm = model_2d(x1, x2, R, start=(L * 1.001 + 1e-4, C * 0.999))
    # Both stop at 1e-12 relative change of the same contraction's fixed point.
    assert abs(warm[0] - cold[0]) < 1e-11 and abs(warm[1] - cold[1]) < 1e-11
    assert warm[2] <= cold[2]
    assert d > R


def test_scalar_cone_solution_rejects_what_is_not_a_cone():
    for q in (np.eye(3), -np.eye(3), np.diag([1.0, 1.0, 0.0])):
        with pytest.raises(BallOccludedError, match="cone"):
            sphere_from_cone(q / np.linalg.norm(q), R)


def test_window_weights_reproduce_the_direct_moments():
    rng = np.random.default_rng(7)
    n_win = 2 * EDGE_WINDOW_SAMPLES + 2
    seg_out_first = rng.normal(size=(50, n_win)).cumsum(axis=1)
    seg = seg_out_first[:, ::-1]  # inner sample first, as the direct formulas read it
    mom = seg_out_first @ EDGE_MOMENT_WEIGHTS
    for j, wdw in enumerate(EDGE_WINDOW_HALF_WIDTHS):
        lo = EDGE_WINDOW_SAMPLES - wdw
        s = seg[:, lo : lo + 2 * wdw + 2]
        trap = s.sum(axis=1) - 0.5 * (s[:, 0] + s[:, -1])
        np.testing.assert_allclose(mom[:, j], trap, rtol=1e-12, atol=1e-9)
    drop = seg[:, :-1] - seg[:, 1:]
    for p in range(3):
        np.testing.assert_allclose(mom[:, len(EDGE_WINDOW_HALF_WIDTHS) + p],
                                   (drop * EDGE_DROP_POSITIONS**p).sum(axis=1), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize(
    "coeffs",
    [{}, {"k1": -0.3, "k2": 0.1, "p1": 0.002, "p2": -0.001}, {"k1": 0.2, "k2": -0.05, "k3": 0.01},
     {"k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0}],
)
def test_undistortion_iteration_count_reaches_the_tolerance(coeffs):
    cam = replace(Camera.default(), **coeffs)
    t = np.linspace(0.0, 2 * np.pi, 60, endpoint=False)
    for u0 in range(0, 640, 80):
        for v0 in range(0, 480, 80):
            for size in (20.0, 90.0):
                pts = np.column_stack([u0 + size / 2 * (1 + np.cos(t)), v0 + size / 2 * (1 + np.sin(t))])
                pts = np.clip(pts, 0.0, [639.0, 479.0])
                ref = cv2.undistortPoints(pts.reshape(-1, 1, 2), cam.K, cam.dist_coeffs, P=cam.K,
                                          criteria=(cv2.TERM_CRITERIA_COUNT, 300, 0.0)).reshape(-1, 2)
                # The chosen count is from a bound: measured 1e-12 px at worst; the goal is 1e-10.
                assert np.abs(undistort_points(pts, cam) - ref).max() <= UNDISTORT_TOL_PX
                assert undistort_iterations(cam, pts) <= 30
