"""Scalar fast paths used by the simulator's closed loop, against the array code they replace.

Tolerances: a fast path and the array code it replaces are different code
paths, so they are compared in ulps (``tests/tolerances.py``): the same
formula may round differently there (OpenBLAS's ``@`` kernels differ by CPU;
on AVX-512 the scalar camera-frame point and ``R @ p`` differed by one ulp).
Exact equality is kept only where one code path runs twice (the render cache
test: cached tables are the ones the same code computed). The issue allows
1e-12 rad for IK, the ``atol`` checks below.
"""

from __future__ import annotations

import numpy as np
import pytest
from tolerances import assert_close_ulps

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
    """World evaluates a moving ball for many exposures per call: the same numbers as single calls.

    4 ulps: the block and the single call are different array shapes through
    the same formulas (elementwise; a vectorised loop and its tail may round
    differently); today they agree exactly here.
    """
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
                assert_close_ulps(world.ball_position(), traj.position(world.t - t0), ulps=4)
            world.robot.next_frame()
            assert_close_ulps(world.ball_position(), traj.position(world.t - t0), ulps=4)
        world.truth.ball_position()[:] = 0.0  # callers get copies
        assert_close_ulps(world.ball_position(), traj.position(world.t - t0), ulps=4)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def test_pose_geometry_in_scalars_equals_the_array_formulas():
    """CameraPose's scalar camera-frame point and view matrix: the array formulas' numbers.

    4 ulps of the largest entry: each output is a sum of three products; the
    array path (``R.T @ (p - t)``, OpenBLAS) may use FMA or another summation
    order (1 ulp seen on AVX-512 SkylakeX kernels, issue 12).
    """
    rng = np.random.default_rng(9)
    sign = np.array([1.0, -1.0, -1.0])
    for _ in range(200):
        pose = CameraPose(_random_rotation(rng), rng.normal(size=3))
        p = rng.normal(size=3)
        assert_close_ulps(pose.camera_from_world_point(p.tolist()), pose.camera_from_world(p), ulps=4)
        # The view matrix [R_gl^T, -R_gl^T t; 0 0 0 1], column-major, R_gl = R diag(1, -1, -1).
        rows = (pose.R_world_cam * sign).T
        expected = np.eye(4)
        expected[:3, :3] = rows
        expected[:3, 3] = [-sum(rows[k][r] * pose.t_world_cam[r] for r in range(3)) for k in range(3)]
        assert_close_ulps(view_matrix(pose), expected.T.ravel(), ulps=4)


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
            np.testing.assert_array_equal(kept, fresh)  # same code, same inputs: bit-identical
        assert hits >= 3  # the cache was actually exercised
    finally:
        cam.close()
