"""Camera model: distortion round trip and the image conic of a sphere."""

import numpy as np
import pytest

from delta.camera import (
    BALL_RADIUS,
    Camera,
    CameraModelError,
    CameraMount,
    sphere_conic,
    sphere_ellipse,
    sphere_silhouette_pixels,
)


def test_project_undistort_round_trip():
    cam = Camera.default()
    rng = np.random.default_rng(0)
    uv = rng.uniform([0, 0], [cam.width - 1, cam.height - 1], size=(2000, 2))
    # Newton converges to ~1e-15 in normalised units; 1e-9 px is far below any use.
    np.testing.assert_allclose(cam.distort_pixels(cam.undistort_pixels(uv)), uv, atol=1e-9)
    pts = np.c_[rng.uniform(-0.2, 0.2, (100, 2)), rng.uniform(0.3, 0.8, 100)]
    rays = cam.rays(cam.project(pts))
    np.testing.assert_allclose(rays, pts / np.linalg.norm(pts, axis=1, keepdims=True), atol=1e-12)


def test_project_refuses_points_behind():
    with pytest.raises(CameraModelError, match="behind the camera"):
        Camera.default().project(np.array([0.0, 0.0, -1.0]))


def test_invalid_camera_refused():
    with pytest.raises(CameraModelError, match="focal lengths must be positive"):
        Camera(fx=-1, fy=600, cx=0, cy=0, width=640, height=480)


@pytest.mark.parametrize("centre", [[0.0, 0.0, 0.5], [0.15, -0.1, 0.5], [-0.12, 0.09, 0.3], [0.3, 0.2, 0.8]])
def test_sphere_conic_agrees_with_the_silhouette(centre):
    cam = Camera.default().without_distortion()
    c = np.array(centre)
    pts = sphere_silhouette_pixels(cam, c, BALL_RADIUS, n=2000)
    C = sphere_conic(c, BALL_RADIUS, cam.K)
    X = np.c_[pts, np.ones(len(pts))]
    # Algebraic residual relative to the conic's scale; 1e-12 is rounding level.
    assert np.max(np.abs(np.einsum("ni,ij,nj->n", X, C, X))) / np.abs(C).max() < 1e-9
    e = sphere_ellipse(cam, c)
    # Every silhouette point lies on the ellipse: distance in the ellipse's own frame.
    d = pts - e.center
    ca, sa = np.cos(e.angle), np.sin(e.angle)
    x, y = ca * d[:, 0] + sa * d[:, 1], -sa * d[:, 0] + ca * d[:, 1]
    np.testing.assert_allclose((x / e.semi_major) ** 2 + (y / e.semi_minor) ** 2, 1.0, atol=1e-9)


def test_ellipse_centre_is_not_the_projected_centre_off_axis():
    cam = Camera.default().without_distortion()
    c = np.array([0.2, 0.15, 0.4])
    e = sphere_ellipse(cam, c)
    projected = cam.project(c)
    # Off axis the silhouette's centre is pushed outward, away from the principal point.
    shift = e.center - projected
    assert np.linalg.norm(shift) > 0.1
    assert np.dot(shift, projected - [cam.cx, cam.cy]) > 0
    # On the axis it is a circle centred on the projection.
    e0 = sphere_ellipse(cam, np.array([0, 0, 0.5]))
    np.testing.assert_allclose(e0.center, [cam.cx, cam.cy], atol=1e-9)
    assert e0.semi_major == pytest.approx(e0.semi_minor, rel=1e-12)


def test_sphere_conic_refuses_degenerate_views():
    with pytest.raises(CameraModelError, match="inside the sphere"):
        sphere_conic(np.array([0, 0, 0.01]), BALL_RADIUS)
    with pytest.raises(CameraModelError, match="not entirely in front"):
        sphere_conic(np.array([0.5, 0, 0.01]), BALL_RADIUS)


def test_mount_transforms_invert():
    mount = CameraMount(offset=np.array([0.001, -0.002, 0.06]))
    P = np.array([0.1, 0.0, 0.8])
    pts = np.array([[0.01, 0.02, 0.5]])
    np.testing.assert_allclose(mount.camera_from_robot(P, mount.robot_from_camera(P, pts)), pts, atol=1e-15)
    with pytest.raises(CameraModelError, match="rotation matrix"):
        CameraMount(R_robot_cam=np.diag([1, 1, -1]))
