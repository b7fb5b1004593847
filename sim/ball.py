"""The 38 mm ball as a PyBullet body whose rendered silhouette is a true sphere's.

Why not a tessellated sphere
----------------------------
PyBullet's ``GEOM_SPHERE`` is a coarse tessellation whose silhouette is ~1.5 %
too small. A finely tessellated mesh sphere fixes the size but not the cost:
the tiny renderer pays ~0.3 us per triangle in view, so an icosphere fine
enough for a 0.05 % silhouette (level 4, 5120 triangles) costs ~1.3 ms per
render on its own — more than the whole window-render budget — and a level-3
one (1280 triangles) still has a view-dependent silhouette.

What we do instead: an impostor
-------------------------------
The image of a sphere (centre ``c``, radius R) seen from an eye ``e`` at
distance ``d = |c - e|`` is the disc bounded by its tangent cone, of half-angle
``asin(R / d)``. A flat disc of radius R, perpendicular to the eye–centre axis,
placed at distance ``sqrt(d^2 - R^2)`` from the eye has *exactly* that cone. So
the ball is a flat regular N-gon (double-sided, flat-lit it looks like a
flat-lit sphere) that :func:`face_camera` orients and slides along the axis
(by ``d - sqrt(d^2 - R^2)``, <= 0.6 mm at d >= 0.3 m) just before each render;
:func:`move_ball` / :func:`set_ball_pose` put it back on the true centre. The
N-gon's circumradius is enlarged so its area equals the circle's (area and
centroid of the silhouette exact; the polygon's radial ripple is
+-(1 - cos(pi/N))/2 = +-3e-4 for N = 64, i.e. <= 0.01 px for a 76 px ball).
64 triangles per side: ~0.04 ms per render.

The body has no collision shape and mass 0 (kinematic): it is moved with
``resetBasePositionAndOrientation`` and never takes part in the physics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from delta.camera import BALL_RADIUS

#: Sides of the impostor polygon.
POLYGON_SIDES = 64
#: Default colour: black. The renderer draws on the tiny renderer's white clear
#: colour and the sensor model inverts, giving a bright ball on a dark backdrop.
BALL_RGBA = (0.0, 0.0, 0.0, 1.0)


def polygon_circumradius(radius: float, sides: int = POLYGON_SIDES) -> float:
    """Circumradius of the regular ``sides``-gon whose area is ``pi radius^2`` (m)."""
    return radius * float(np.sqrt(2 * np.pi / (sides * np.sin(2 * np.pi / sides))))


def disc_mesh(radius: float, sides: int = POLYGON_SIDES) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (sides + 1, 3) and triangle indices (2 sides, 3) of a double-sided disc.

    The disc lies in the local xy plane, centred at the origin, normal +z; its
    area is exactly ``pi radius^2``. Both windings are present so back-face
    culling can never remove it.
    """
    rho = polygon_circumradius(radius, sides)
    t = 2 * np.pi * np.arange(sides) / sides
    rim = np.stack([rho * np.cos(t), rho * np.sin(t), np.zeros(sides)], axis=1)
    vertices = np.vstack([np.zeros((1, 3)), rim])
    i = np.arange(sides)
    front = np.stack([np.zeros(sides, int), 1 + i, 1 + (i + 1) % sides], axis=1)
    back = front[:, [0, 2, 1]]
    return vertices, np.vstack([front, back])


@dataclass(frozen=True)
class Ball:
    """A ball body: PyBullet client id, body id, radius (m)."""

    client: int
    body: int
    radius: float = BALL_RADIUS

    def position(self) -> np.ndarray:
        """The ball's true centre (m, world frame), shape (3,)."""
        return np.array(pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[0])

    def move(self, position: np.ndarray) -> None:
        """Put the ball's centre at ``position`` (m, world frame)."""
        move_ball(self.client, self.body, position)


def create_ball(
    client: int,
    radius: float = BALL_RADIUS,
    position: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
    rgba: tuple[float, float, float, float] = BALL_RGBA,
    sides: int = POLYGON_SIDES,
) -> Ball:
    """Create the ball (impostor disc, no collision, mass 0) in ``client``.

    Parameters
    ----------
    client : int
        PyBullet physics client id.
    radius : float
        Ball radius (m); default the 38 mm ball.
    position : array-like, shape (3,)
        Initial centre (m, world frame).
    rgba : 4 floats in [0, 1]
        Render colour. Keep the default (black) for the in-hand camera's
        bright-ball-on-dark-backdrop image.
    sides : int
        Polygon sides (>= 16).

    Returns
    -------
    Ball
        Its ``body`` is the PyBullet body id.
    """
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"ball radius must be a positive number of metres, got {radius}")
    if sides < 16:
        raise ValueError(f"the ball polygon needs at least 16 sides, got {sides}")
    vertices, indices = disc_mesh(radius, sides)
    shape = pb.createVisualShape(
        pb.GEOM_MESH, vertices=vertices.tolist(), indices=indices.ravel().tolist(),
        rgbaColor=list(rgba), physicsClientId=client,
    )
    body = pb.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=shape,
        basePosition=[float(x) for x in np.asarray(position, float)], physicsClientId=client,
    )
    return Ball(client, body, float(radius))


def move_ball(client: int, body: int, position: np.ndarray) -> None:
    """Put the ball's centre at ``position`` (m, world frame, shape (3,))."""
    p = np.asarray(position, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"ball position must be 3 finite numbers (m), got {p.tolist()}")
    pb.resetBasePositionAndOrientation(body, p.tolist(), [0, 0, 0, 1], physicsClientId=client)


def impostor_pose(center: np.ndarray, radius: float, eye: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the impostor disc must be for an eye at ``eye`` (all m, world frame).

    Returns
    -------
    position : ndarray, shape (3,)
        Disc centre: on the centre–eye axis, ``sqrt(d^2 - R^2)`` from the eye.
    quaternion : ndarray, shape (4,)
        PyBullet (x, y, z, w) quaternion turning the disc normal (+z) towards the eye.

    Raises
    ------
    ValueError
        If the eye is inside the ball (no silhouette exists).
    """
    c = np.asarray(center, dtype=float)
    axis = np.asarray(eye, dtype=float) - c
    d = float(np.linalg.norm(axis))
    if d <= radius:
        raise ValueError(f"the camera is inside the ball (distance {d:.4g} m <= radius {radius} m)")
    axis /= d
    position = c + axis * (d - np.sqrt(d * d - radius * radius))
    # Shortest rotation taking z = (0, 0, 1) to axis: q = (z x a, 1 + z.a), normalised.
    w = 1.0 + axis[2]
    if w < 1e-9:  # axis = -z: a half turn about x
        return position, np.array([1.0, 0.0, 0.0, 0.0])
    q = np.array([-axis[1], axis[0], 0.0, w])
    return position, q / np.linalg.norm(q)


def face_camera(ball: Ball, center: np.ndarray, eye: np.ndarray) -> None:
    """Pose the impostor of ``ball`` (true centre ``center``) for a camera at ``eye``."""
    position, quaternion = impostor_pose(center, ball.radius, eye)
    pb.resetBasePositionAndOrientation(
        ball.body, position.tolist(), quaternion.tolist(), physicsClientId=ball.client
    )
