"""The 38 mm ball as a PyBullet body whose rendered silhouette is a true sphere's.

Why not a tessellated sphere
----------------------------
PyBullet's ``GEOM_SPHERE`` is a coarse tessellation whose silhouette is ~1.5 %
too small. A fine mesh sphere fixes the size but not the cost. Measured with
the tiny renderer on this machine: ~0.3 us per triangle in the client (in view
or not) and ~0.2 us per covered pixel (fragment). An icosphere fine enough for
a 0.05 % silhouette (level 4, 5120 triangles) costs ~1.3 ms a render before a
single pixel is drawn, and a ball 76 px across another ~1 ms of fragments —
over the whole 1 ms window budget. And a point-sampled (aliased) edge biases
the apparent size by up to 0.4 %, so it would need supersampling on top
(measured: 4x4 supersampling of the ball's box cost ~5 ms and still left 6e-4).

What we do: a camera-facing impostor with an anti-aliased rim
--------------------------------------------------------------
The image of a sphere (centre ``c``, radius R) seen from an eye at distance
``d`` is the disc bounded by its tangent cone, of half-angle ``asin(R / d)``. A
flat disc of radius R perpendicular to the eye–centre axis at distance
``D = sqrt(d^2 - R^2)`` from the eye has exactly that cone. So the ball is a
flat **ring** that :func:`face_camera` turns towards the eye
and slides along the axis (by ``d - D``, <= 0.6 mm at d >= 0.3 m) before each
render. The rims stay posed for that camera until the next render poses them
again; :meth:`Ball.position` reports the true centre (recorded by
:meth:`Ball.move`; move a ball with it, not with PyBullet directly), and
:func:`restore` puts the rims back on it.

The ring is the ball's **rim** and carries a texture: coverage ("darkness")
falls from 1 at its inner edge to 0 at its outer edge across its ramp width
w (m, in the ring's plane), with
the C2-smooth profile :func:`ramp_profile` (1 - smootherstep), centred on the
radius r_c. A symmetric transition of width w centred on r_c covers
``pi (r_c^2 + 2 m w^2)`` (m = :data:`PROFILE_MOMENT` = 1/56), so
``r_c^2 = R^2 - 2 m w^2`` makes the image's integrated coverage exactly the
sphere silhouette's area — as a real lens's point-spread function conserves
flux. The smooth ramp is the anti-aliasing: sampled once per pixel it
integrates to ~1e-4 of the true area, where a binary (point-sampled) edge is
off by up to 4e-3 and a linear ramp by 4e-4 (measured in prototypes; the
shipped figures are in ``benchmarks/bench_render.py``). Its 0.5-level contour
lies ``m w^2 / R`` inside the true edge (<= 4e-4 R, 0.005 px at 0.8 m), as
the mid-level contour of any blurred curved edge does.

A ramp samples well when it is 2–5 px wide on the image, so the ball has
three rim variants (ramps :data:`RAMP_WIDTHS` = 1.08, 2.7 and 6.75 mm); each
render draws the one nearest :data:`TARGET_RAMP_PX` (3.2 px) at the ball's
distance — for f = 600 px the switches are at 0.32 m and 0.80 m — and
parks the others beyond the far plane (a variant's body is made on first
use). The edge blur is thus 2–5 px wide at any
depth from ~0.13 m to ~2 m.

The inside of the rim (a uniform flat-lit ball) is not drawn — each covered
pixel costs the tiny renderer ~0.2 us — but filled by the renderer
(:mod:`sim.ball_conic`) over the image of :attr:`RingGeometry.hole_radius`, a
quarter of the way into the rim, where the rim itself is drawn with coverage
~0.9 (the fill only touches undrawn pixels).

The rim polygons (``POLYGON_SIDES``-gons) are enlarged so their areas equal the
circles' (radial ripple +-(1 - cos(pi/N))/2 = +-6e-4 R for N = 64, 0.02 px at 0.3 m).

The body has no collision shape and mass 0 (kinematic): it is moved with
``resetBasePositionAndOrientation`` and never takes part in the physics.
"""

from __future__ import annotations

import functools
import math
import os
import struct
import tempfile
import zlib
from dataclasses import dataclass, field

import numpy as np

from delta.camera import BALL_RADIUS
from sim._pybullet import pb

#: Sides of the impostor polygons.
POLYGON_SIDES = 64
#: Width (m, in the ring's plane) of the middle rim variant's coverage ramp:
#: 2 px at 0.8 m and 5.3 px at 0.3 m for a 600 px focal length. Sampled once
#: per pixel, the smootherstep ramp integrates to within 1e-4 of the true area
#: for any width of 2-5 px (a linear one needs > 3 px and resonates at
#: half-integer widths).
RAMP_WIDTH = 0.0027
#: Rim variants: ramp widths (m). The renderer draws, for each frame, the one
#: whose ramp is nearest (in ratio) to TARGET_RAMP_PX on the image, keeping the
#: ramp 2-5 px wide from ~0.3 m to ~2 m for f = 600 px (the switch is at 0.8 m).
RAMP_WIDTHS = (RAMP_WIDTH / 2.5, RAMP_WIDTH, 2.5 * RAMP_WIDTH)
#: Preferred ramp width on the image (px): the geometric mean of 2 and 5.
TARGET_RAMP_PX = float(np.sqrt(10.0))
#: Where unused rim variants wait during a render, relative to the eye (m):
#: beyond any far plane, so they are clipped without being rasterised.
PARK_OFFSET = np.array([0.0, 0.0, 1.0e4])
#: Texels across the ramp texture (nearest-texel lookup: 1/255 steps in t).
TEXELS = 256
_UNROTATED = (0.0, 0.0, 0.0, 1.0)


def ramp_profile(t: np.ndarray) -> np.ndarray:
    """Coverage across the rim at fraction ``t`` (0 inner edge .. 1 outer edge).

    ``1 - smootherstep(t)`` (Perlin's quintic): C2-smooth, so its spectrum falls
    as 1/f^3 and one sample per pixel integrates it almost exactly.
    """
    t = np.clip(np.asarray(t, dtype=float), 0.0, 1.0)
    return 1.0 - t * t * t * (t * (6 * t - 15) + 10)


def _profile_moment() -> float:
    """m = 2 int_0^(1/2) s g(s) ds for the unit-width profile g(s) = ramp_profile(s + 1/2).

    A symmetric transition of width w centred on r_c covers pi (r_c^2 + 2 m w^2)
    (1/24 for a linear ramp); computed once by Simpson's rule on 2001 points.
    """
    s = np.linspace(0.0, 0.5, 2001)
    f = s * ramp_profile(s + 0.5)
    h = s[1] - s[0]
    return float(2 * h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()))


#: Second-moment constant of :func:`ramp_profile` (see :func:`_profile_moment`).
PROFILE_MOMENT = _profile_moment()


@functools.lru_cache(maxsize=64)
def polygon_factor(sides: int = POLYGON_SIDES) -> float:
    """Circumradius / radius of the regular ``sides``-gon with the circle's area (cached)."""
    return float(np.sqrt(2 * np.pi / (sides * np.sin(2 * np.pi / sides))))


def _write_png(path: str, grey: np.ndarray) -> None:
    """A minimal 8-bit RGB PNG writer (stdlib only) for the ramp texture."""
    rgb = np.repeat(np.asarray(grey, np.uint8)[..., None], 3, axis=-1)
    h, _w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[i].tobytes() for i in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    header = struct.pack(">IIBBBBB", rgb.shape[1], h, 8, 2, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw))
                + chunk(b"IEND", b""))


def ramp_texture(client: int) -> int:
    """Load the rim texture into ``client``; its id.

    Texel k holds grey ``round(255 (1 - ramp_profile(k / 255)))`` (white =
    backdrop); the mesh's u = (0.5 + 255 t) / 256 makes nearest-texel lookup
    pick texel ``round(255 t)``.
    """
    grey = np.rint(255 * (1 - ramp_profile(np.arange(TEXELS) / (TEXELS - 1))))
    grey = np.repeat(grey[None, :], 4, axis=0)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "ball_ramp.png")
        _write_png(path, grey)
        return pb.loadTexture(path, physicsClientId=client)


@dataclass(frozen=True)
class RingGeometry:
    """Radii (m, in the impostor's plane) of the ball's rim, before the polygon factor."""

    radius: float
    ramp_width: float = RAMP_WIDTH

    # Cached: the renderer reads these every frame (a frozen dataclass keeps them valid).
    @functools.cached_property
    def ramp_centre(self) -> float:
        """r_c = sqrt(R^2 - 2 m w^2): the rim's coverage then integrates to pi R^2."""
        return float(np.sqrt(self.radius**2 - 2 * PROFILE_MOMENT * self.ramp_width**2))

    @functools.cached_property
    def inner(self) -> float:
        return self.ramp_centre - self.ramp_width / 2

    @functools.cached_property
    def outer(self) -> float:
        return self.ramp_centre + self.ramp_width / 2

    @functools.cached_property
    def hole_radius(self) -> float:
        """Radius (m) inside which the renderer fills undrawn pixels as ball.

        A quarter of the way into the rim, where the rim is drawn with coverage
        ~0.9 (so the fill never touches it) and well clear of rasterisation
        slivers at the inner polygon edge.
        """
        return self.inner + self.ramp_width / 4


def ring_mesh(geometry: RingGeometry, sides: int = POLYGON_SIDES):
    """Vertices (2 sides, 3), uvs (2 sides, 2) and front-facing triangles (2 sides, 3).

    Two polygons (inner and outer edge of the rim) in the local xy plane; the
    front faces (counter-clockwise seen from +z) face local +z. Texture u is
    linear across the rim, so its level sets are concentric regular polygons.
    """
    k = polygon_factor(sides)
    t = 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([np.cos(t), np.sin(t), np.zeros(sides)], axis=1)
    vertices = np.vstack([k * geometry.inner * ring, k * geometry.outer * ring])
    u_in, u_out = 0.5 / TEXELS, (TEXELS - 0.5) / TEXELS
    uvs = np.array([[u_in, 0.5]] * sides + [[u_out, 0.5]] * sides)
    i = np.arange(sides)
    j = (i + 1) % sides
    tris = np.vstack([np.stack([i, sides + i, sides + j], axis=1),
                      np.stack([i, sides + j, j], axis=1)])
    return vertices, uvs, tris


@dataclass(frozen=True)
class Ball:
    """A ball: PyBullet client id, body id, radius (m) and its rim variants.

    ``body`` holds the ball's position (the middle variant's body, made at
    creation). The rims for the other ramp widths of ``geometries`` are made
    the first time a render needs them (each body in the client costs the
    tiny renderer ~25 us a frame, in view or not) and parked out of sight
    while unused.
    """

    client: int
    body: int
    radius: float = BALL_RADIUS
    geometries: tuple[RingGeometry, ...] = ()
    texture: int = -1
    sides: int = POLYGON_SIDES
    bodies: dict[int, int] = field(default_factory=dict, compare=False, repr=False)
    #: ``"centre"``: the centre last set (m, 3 floats). The renderer leaves the
    #: rims posed for its camera after a frame (the next frame poses them
    #: again), so the bodies' PyBullet positions are not the centre then.
    state: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def variants(self) -> tuple[tuple[int, RingGeometry], ...]:
        """``(body, geometry)`` of the rims made so far."""
        return tuple((body, self.geometries[i]) for i, body in sorted(self.bodies.items()))

    def position(self) -> np.ndarray:
        """The ball's centre (m, world frame), shape (3,)."""
        centre = self.state.get("centre")
        if centre is None:
            centre = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[0]
        return np.array(centre)

    def centre(self) -> list[float]:
        """:meth:`position` as 3 floats (a fresh list)."""
        centre = self.state.get("centre")
        if centre is None:
            return list(pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[0])
        return list(centre)

    def move(self, position: np.ndarray) -> None:
        """Put the ball's centre at ``position`` (m, world frame)."""
        self.state["centre"] = move_ball(self.client, self.body, position)

    def variant_for(self, px_per_m: float) -> tuple[int, RingGeometry]:
        """The rim (body, geometry) whose ramp is nearest :data:`TARGET_RAMP_PX` at ``px_per_m``.

        ``px_per_m`` is the image scale at the ball (focal length / distance).
        Makes the rim's body if it does not exist yet.
        """
        if not self.geometries:
            return self.body, RingGeometry(self.radius)
        # The first variant of least |log(ramp px / target)| (as min() picks it).
        i, best = 0, math.inf
        for k, geometry in enumerate(self.geometries):
            score = abs(math.log(geometry.ramp_width * px_per_m / TARGET_RAMP_PX))
            if score < best:
                i, best = k, score
        if i not in self.bodies:
            self.bodies[i] = _create_rim(self.client, self.geometries[i], self.position(),
                                         self.sides, self.texture)
        return self.bodies[i], self.geometries[i]


def _create_rim(client: int, geometry: RingGeometry, position, sides: int, texture: int) -> int:
    vertices, uvs, tris = ring_mesh(geometry, sides)
    shape = pb.createVisualShape(
        pb.GEOM_MESH, vertices=vertices.tolist(), indices=tris.ravel().tolist(), uvs=uvs.tolist(),
        rgbaColor=[1, 1, 1, 1], physicsClientId=client,
    )
    body = pb.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=shape,
        basePosition=[float(x) for x in np.asarray(position, float)], physicsClientId=client,
    )
    pb.changeVisualShape(body, -1, textureUniqueId=texture, physicsClientId=client)
    return body


def create_ball(
    client: int,
    radius: float = BALL_RADIUS,
    position: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
    sides: int = POLYGON_SIDES,
) -> Ball:
    """Create the ball (textured camera-facing rims, no collision, mass 0) in ``client``.

    Parameters
    ----------
    client : int
        PyBullet physics client id.
    radius : float
        Ball radius (m); default the 38 mm ball. Must exceed the widest ramp
        of :data:`RAMP_WIDTHS` (6.75 mm).
    position : array-like, shape (3,)
        Initial centre (m, world frame).
    sides : int
        Polygon sides (>= 16).

    Returns
    -------
    Ball
        Its ``body`` is the PyBullet body id holding the ball's position.
        Render it with :class:`sim.render.InHandCamera` (which faces a rim to
        the camera and fills its inside); other cameras see flat rings.
    """
    if not (np.isfinite(radius) and radius > max(RAMP_WIDTHS)):
        raise ValueError(f"ball radius must be a number of metres > {max(RAMP_WIDTHS)}, got {radius}")
    geometries = [RingGeometry(float(radius), w) for w in RAMP_WIDTHS]
    if sides < 16:
        raise ValueError(f"the ball polygon needs at least 16 sides, got {sides}")
    texture = ramp_texture(client)
    holder = RAMP_WIDTHS.index(RAMP_WIDTH)
    body = _create_rim(client, geometries[holder], position, sides, texture)
    ball = Ball(client, body, float(radius), tuple(geometries), texture, sides, {holder: body})
    ball.move(position)
    return ball


def move_ball(client: int, body: int, position: np.ndarray) -> list[float]:
    """Put the ball's centre at ``position`` (m, world frame, shape (3,)); the centre as 3 floats.

    Prefer :meth:`Ball.move`, which also records the centre for :meth:`Ball.position`.
    """
    p = np.asarray(position, dtype=float)
    centre = p.tolist()
    if p.shape != (3,) or not all(map(math.isfinite, centre)):
        raise ValueError(f"ball position must be 3 finite numbers (m), got {centre}")
    pb.resetBasePositionAndOrientation(body, centre, _UNROTATED, client)  # positional: every frame
    return centre


def impostor_pose(center, radius: float, eye) -> tuple[list[float], list[float]]:
    """Where the impostor must be for an eye at ``eye`` (all m, world frame).

    Scalar arithmetic: this runs every frame and numpy's per-call overhead
    would dominate for 3-vectors.

    Returns
    -------
    position : list of 3 floats
        Ring centre: on the centre–eye axis, ``sqrt(d^2 - R^2)`` from the eye.
    quaternion : list of 4 floats
        PyBullet (x, y, z, w) quaternion turning the ring's normal (+z) to the eye.

    Raises
    ------
    ValueError
        If the eye is inside the ball (no silhouette exists).
    """
    cx, cy, cz = (float(v) for v in center)
    ax, ay, az = float(eye[0]) - cx, float(eye[1]) - cy, float(eye[2]) - cz
    d = math.sqrt(ax * ax + ay * ay + az * az)
    if d <= radius:
        raise ValueError(f"the camera is inside the ball (distance {d:.4g} m <= radius {radius} m)")
    ax, ay, az = ax / d, ay / d, az / d
    shift = d - math.sqrt(d * d - radius * radius)
    position = [cx + ax * shift, cy + ay * shift, cz + az * shift]
    # Shortest rotation taking z = (0, 0, 1) to the axis: q = (z x a, 1 + z.a), normalised.
    w = 1.0 + az
    if w < 1e-9:  # axis = -z: a half turn about x
        return position, [1.0, 0.0, 0.0, 0.0]
    n = math.sqrt(ay * ay + ax * ax + w * w)
    return position, [-ay / n, ax / n, 0.0, w / n]


def face_camera(ball: Ball, center, eye, focal_px: float) -> RingGeometry:
    """Pose the rim of ``ball`` (true centre ``center``) for a camera at ``eye``.

    The variant suited to the image scale ``focal_px / distance`` faces the eye;
    the others are parked far beyond the renderer's far plane. Returns the
    geometry of the variant drawn.
    """
    center, eye = [float(v) for v in center], [float(v) for v in eye]
    position, quaternion = impostor_pose(center, ball.radius, eye)
    distance = math.dist(center, eye)
    body, geometry = ball.variant_for(focal_px / distance)
    if len(ball.bodies) > 1:
        park = [eye[0] + float(PARK_OFFSET[0]), eye[1] + float(PARK_OFFSET[1]),
                eye[2] + float(PARK_OFFSET[2])]
        for other, _ in ball.variants:
            if other != body:
                pb.resetBasePositionAndOrientation(other, park, _UNROTATED, ball.client)
    pb.resetBasePositionAndOrientation(body, position, quaternion, ball.client)
    return geometry


def restore(ball: Ball, center) -> None:
    """Put every rim variant of ``ball`` back on its centre, unrotated."""
    p = [float(v) for v in center]
    for body, _ in ball.variants or ((ball.body, None),):
        pb.resetBasePositionAndOrientation(body, p, [0, 0, 0, 1], physicsClientId=ball.client)
