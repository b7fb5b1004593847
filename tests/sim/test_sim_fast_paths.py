"""Scalar fast paths used by the simulator's closed loop, against the array code they replace.

Tolerance: exact equality where the fast path performs the same float64
operations in the same order (math's and numpy's elementary functions agree
on this platform); the issue allows 1e-12 rad, so a platform whose libm
differs from numpy's by an ulp would still pass the ``atol`` checks.
"""

from __future__ import annotations

import numpy as np
import pytest

from delta.camera import BALL_RADIUS, Camera
from delta.errors import UnreachablePoseError
from delta.interfaces import Window
from delta.kinematics import ik
from delta.params import DeltaParams
from delta.workspace import sample_workspace
from sim import trajectories
from sim.render import InHandCamera
from sim.tiny_render import CameraPose, view_matrix
from sim.world import World, WorldConfig


@pytest.mark.parametrize("params", [DeltaParams.table1(), DeltaParams.nominal()])
def test_ik_of_few_points_matches_the_batch(params):
    P = sample_workspace(params, np.random.default_rng(11), 400)
    batch = ik(params, P)  # 400 points: the array path
    singles = np.array([ik(params, p) for p in P])
    pairs = np.concatenate([ik(params, P[i:i + 2]) for i in range(0, len(P), 2)])
    fours = ik(params, P[:4])
    np.testing.assert_allclose(singles, batch, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pairs, batch, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fours, batch[:4], rtol=0, atol=1e-12)
    assert singles.shape == (400, 3) and ik(params, P[:1]).shape == (1, 3)


@pytest.mark.parametrize("P, match", [
    ([0.0, 0.0, -0.5], "below the base plane"),
    ([5.0, 0.0, 1.0], "outside the workspace"),
    ([[0.0, 0.0, 0.9], [5.0, 0.0, 1.0]], "outside the workspace"),
])
def test_ik_of_few_points_refuses_unreachable(P, match):
    with pytest.raises(UnreachablePoseError, match=match):
        ik(DeltaParams.table1(), np.array(P))


def test_ik_of_few_points_refuses_nan():
    with pytest.raises(ValueError, match="finite"):
        ik(DeltaParams.table1(), np.array([np.nan, 0.0, 0.9]))


@pytest.mark.parametrize("name", trajectories.BUILTINS + ("csv",))
def test_ball_positions_evaluated_in_blocks_equal_single_calls(name, tmp_path):
    """World evaluates a moving ball for many exposures per call: the same numbers, exactly."""
    if name == "csv":
        path = tmp_path / "ball.csv"
        t = np.linspace(0.0, 3.0, 13)
        rows = np.column_stack([t, 0.1 * np.sin(t), 0.05 * t, 1.4 + 0.02 * np.cos(3 * t)])
        path.write_text("t,x,y,z\n" + "\n".join(",".join(map(repr, r)) for r in rows.tolist()))
        traj = trajectories.from_csv(path)
    else:
        traj = trajectories.builtin(name, rng=np.random.default_rng(5))
    with World(WorldConfig(render=False)) as world:
        world.advance(3)  # the ball's time 0 off the exposure grid
        world.set_ball(traj, check_standoff=None)
        t0 = world.t
        for k in range(80):
            if k == 40:
                world.advance(5)  # a position between exposures, then back on the grid
                np.testing.assert_array_equal(world.ball_position(), traj.position(world.t - t0))
            world.robot.next_frame()
            np.testing.assert_array_equal(world.ball_position(), traj.position(world.t - t0))
        world.truth.ball_position()[:] = 0.0  # callers get copies
        np.testing.assert_array_equal(world.ball_position(), traj.position(world.t - t0))


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def test_pose_geometry_in_scalars_equals_the_array_formulas():
    """CameraPose's scalar camera-frame point (to 1e-15) and view matrix (exactly): the array formulas."""
    rng = np.random.default_rng(9)
    sign = np.array([1.0, -1.0, -1.0])
    for _ in range(200):
        pose = CameraPose(_random_rotation(rng), rng.normal(size=3))
        p = rng.normal(size=3)
        # Different code paths (scalars vs numpy's vector-matrix product, which
        # goes to OpenBLAS): equal only to an ulp on some CPUs (AVX-512
        # kernels), so compared to 1e-15 m for O(1) inputs, not bit for bit.
        np.testing.assert_allclose(pose.camera_from_world_point(p.tolist()), pose.camera_from_world(p),
                                   rtol=0, atol=1e-15)
        # The view matrix [R_gl^T, -R_gl^T t; 0 0 0 1], column-major, R_gl = R diag(1, -1, -1).
        rows = (pose.R_world_cam * sign).T
        expected = np.eye(4)
        expected[:3, :3] = rows
        expected[:3, 3] = [-sum(rows[k][r] * pose.t_world_cam[r] for r in range(3)) for k in range(3)]
        assert view_matrix(pose) == expected.T.ravel().tolist()


def test_window_renders_reusing_the_rectangle_tables_are_unchanged():
    """The kept box geometry and rectangle taps/weights of the last frame: the same coverage."""
    cam = InHandCamera(Camera.default())
    try:
        ball = cam.add_ball(BALL_RADIUS, (0.0, 0.0, 0.5))
        pose = CameraPose(np.eye(3), np.zeros(3))
        window = Window(270, 190, 96, 96)
        hits = 0
        for dx in np.linspace(0.0, 2e-4, 6):  # sub-pixel moves: mostly the same rectangle
            ball.move(np.array([0.01 + dx, -0.005, 0.5]))
            key = cam.resampler.rect_key
            kept = cam.render_coverage(pose, window)
            hits += cam.resampler.rect_key == key
            cam.resampler.clear_caches()  # force fresh tables and box geometry
            fresh = cam.render_coverage(pose, window)
            np.testing.assert_array_equal(kept, fresh)
        assert hits >= 3  # the cache was actually exercised
    finally:
        cam.close()
