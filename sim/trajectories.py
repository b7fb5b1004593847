"""Ball trajectories: built-in families and CSV files, in the robot frame (m, z down).

A :class:`Trajectory` gives the ball centre ``position(t)`` (m) and
``velocity(t)`` (m/s) for times ``t`` (s, scalar or array, shape (...,) ->
(..., 3)). Outside ``[0, duration]`` the ball rests at its end points.

The built-in families (:func:`builtin`) are placed below the robot, around
:data:`DEFAULT_CENTRE`, so that a camera looking down (+z) from a platform in
the middle of the workspace sees the ball at 0.3-0.8 m depth while tracking
(the platform sits about :data:`DEFAULT_STANDOFF` above the ball). Each has a
maximum speed below 1 m/s by default; :func:`max_speed` measures it.

CSV files (:func:`from_csv`) have a header ``t,x,y,z`` (s, m; robot frame,
extra columns ignored), at least 4 rows, finite values and strictly increasing
time; time is taken relative to the first row. They are interpolated with a
cubic spline (continuous velocity and acceleration).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from delta.csvio import read_csv
from delta.params import DeltaParams
from delta.workspace import reachable
from sim.errors import TrajectoryError, UnreachableTrajectoryError

#: Where the built-in trajectories are centred (m, robot frame, z down).
DEFAULT_CENTRE = (0.0, 0.0, 1.45)
#: Nominal camera-to-ball depth (m) the placement assumes while tracking.
DEFAULT_STANDOFF = 0.5
#: Default duration of the non-periodic built-ins (s).
DEFAULT_DURATION = 60.0
#: Speed limit of the built-ins (m/s).
DEFAULT_MAX_SPEED = 1.0
CSV_COLUMNS = ("t", "x", "y", "z")
MIN_CSV_ROWS = 4
#: Largest |value| in a trajectory file (s or m): far beyond any robot or trial,
#: small enough that the spline's arithmetic cannot overflow.
MAX_CSV_VALUE = 1e6


@dataclass(frozen=True)
class Trajectory:
    """A ball path: callables for position (m) and velocity (m/s) over [0, duration] s."""

    name: str
    duration: float
    _position: Callable[[np.ndarray], np.ndarray]
    _velocity: Callable[[np.ndarray], np.ndarray]

    def _clamp(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        return np.clip(t, 0.0, self.duration), (t >= 0.0) & (t <= self.duration)

    def position(self, t: np.ndarray | float) -> np.ndarray:
        """Ball centre (m), shape (..., 3) for t of shape (...,)."""
        tc, _ = self._clamp(t)
        return np.asarray(self._position(tc), dtype=float)

    def velocity(self, t: np.ndarray | float) -> np.ndarray:
        """Ball velocity (m/s), shape (..., 3); zero outside [0, duration]."""
        tc, inside = self._clamp(t)
        return np.asarray(self._velocity(tc), dtype=float) * inside[..., None]

    def sample(self, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) and positions (n, 3) every ``dt`` s over the whole duration."""
        t = np.linspace(0.0, self.duration, max(2, math.ceil(self.duration / dt) + 1))
        return t, self.position(t)


def fixed(position: np.ndarray, duration: float = math.inf) -> Trajectory:
    """A ball hanging still at ``position`` (m, shape (3,)) — the calibration target."""
    p = np.asarray(position, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise TrajectoryError(f"a fixed ball position must be 3 finite numbers (m), got {position!r}")
    return Trajectory(
        "fixed", duration,
        lambda t: np.broadcast_to(p, np.shape(t) + (3,)).copy(),
        lambda t: np.zeros(np.shape(t) + (3,)),
    )


def max_speed(traj: Trajectory, dt: float = 1e-3) -> float:
    """Largest speed (m/s) over the trajectory, sampled every ``dt`` s (capped at 600 s)."""
    span = min(traj.duration, 600.0)
    t = np.linspace(0.0, span, max(2, int(span / dt) + 1))
    return float(np.max(np.linalg.norm(traj.velocity(t), axis=-1)))


def _periodic(name: str, centre: np.ndarray, duration: float, pos, vel) -> Trajectory:
    return Trajectory(name, duration, lambda t: centre + pos(t), vel)


def line(centre=DEFAULT_CENTRE, direction=(1.0, 0.0, 0.0), amplitude=0.2, period=2.0,
         duration=DEFAULT_DURATION) -> Trajectory:
    """Back and forth along ``direction`` (unit-normalised), ``centre +- amplitude`` (m).

    Sinusoidal in time (smooth ends); peak speed ``2 pi amplitude / period`` (0.63 m/s).
    """
    c, d = np.asarray(centre, float), np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    w = 2 * math.pi / period
    return _periodic("line", c, duration,
                     lambda t: (amplitude * np.sin(w * t))[..., None] * d,
                     lambda t: (amplitude * w * np.cos(w * t))[..., None] * d)


def circle(centre=DEFAULT_CENTRE, radius=0.15, period=1.5, duration=DEFAULT_DURATION) -> Trajectory:
    """A horizontal circle of ``radius`` (m); speed ``2 pi radius / period`` (0.63 m/s)."""
    c = np.asarray(centre, float)
    w = 2 * math.pi / period

    def pos(t):
        return radius * np.stack([np.cos(w * t) - 1.0, np.sin(w * t), 0 * t], axis=-1)

    def vel(t):
        return radius * w * np.stack([-np.sin(w * t), np.cos(w * t), 0 * t], axis=-1)

    # Starts at the centre point (cos - 1 = 0): no initial jump from the default home.
    return _periodic("circle", c + [radius, 0.0, 0.0], duration, pos, vel)


def figure_eight(centre=DEFAULT_CENTRE, size=(0.2, 0.1), period=3.0,
                 duration=DEFAULT_DURATION) -> Trajectory:
    """A horizontal lemniscate-like Lissajous 1:2 curve, half-extents ``size`` (m)."""
    c = np.asarray(centre, float)
    ax, ay = size
    w = 2 * math.pi / period

    def pos(t):
        return np.stack([ax * np.sin(w * t), ay * np.sin(2 * w * t), 0 * t], axis=-1)

    def vel(t):
        return np.stack([ax * w * np.cos(w * t), 2 * ay * w * np.cos(2 * w * t), 0 * t], axis=-1)

    return _periodic("figure-eight", c, duration, pos, vel)


def ping_pong(centre=DEFAULT_CENTRE, sweep=0.2, height=0.06, bounce_period=0.5,
              duration=DEFAULT_DURATION) -> Trajectory:
    """A ball bouncing on a table: parabolic arcs of ``height`` (m) while sweeping ``+-sweep``.

    The table is at ``centre``'s z (the lowest point, largest robot-frame z);
    each arc is a true parabola (constant acceleration), so velocity jumps at
    each bounce as a real ball's does. x sweeps sinusoidally over 8 bounces.
    Peak vertical speed ``4 height / bounce_period`` (0.48 m/s).
    """
    c = np.asarray(centre, float)
    wx = 2 * math.pi / (8 * bounce_period)

    def pos(t):
        s = np.mod(t, bounce_period) / bounce_period
        z = -4 * height * s * (1 - s)
        return np.stack([sweep * np.sin(wx * t), 0 * t, z], axis=-1)

    def vel(t):
        s = np.mod(t, bounce_period) / bounce_period
        vz = -4 * height * (1 - 2 * s) / bounce_period
        return np.stack([sweep * wx * np.cos(wx * t), 0 * t, vz], axis=-1)

    return _periodic("ping-pong", c, duration, pos, vel)


def _spline(name: str, t: np.ndarray, xyz: np.ndarray) -> Trajectory:
    # 'clamped' = zero end velocities: the ball starts and ends at rest.
    spline = CubicSpline(t, xyz, axis=0, bc_type="clamped")
    velocity = spline.derivative()
    t0 = float(t[0])
    return Trajectory(name, float(t[-1] - t0), lambda s: spline(s + t0), lambda s: velocity(s + t0))


def smooth_random(rng: np.random.Generator, centre=DEFAULT_CENTRE, extent=(0.2, 0.2, 0.1),
                  duration=DEFAULT_DURATION, knot_interval=0.8,
                  speed_limit=0.8) -> Trajectory:
    """A smooth random walk: a clamped cubic spline through uniform random knots.

    Knots every ``knot_interval`` s, uniform in ``centre +- extent`` (m); the
    time axis is stretched until the peak speed is at most ``speed_limit`` (m/s).
    """
    c, e = np.asarray(centre, float), np.asarray(extent, float)
    n = max(2, math.ceil(duration / knot_interval) + 1)
    knots = c + rng.uniform(-1.0, 1.0, size=(n, 3)) * e
    knots[0] = c
    t = np.linspace(0.0, duration, n)
    traj = _spline("smooth-random", t, knots)
    peak = max_speed(traj)
    if peak > speed_limit:
        traj = _spline("smooth-random", t * (peak / speed_limit), knots)
    return traj


#: Built-in family names and their constructors (``smooth-random`` needs a generator).
BUILTINS = ("line", "circle", "figure-eight", "smooth-random", "ping-pong")


def builtin(name: str, rng: np.random.Generator | None = None, **kwargs) -> Trajectory:
    """A built-in trajectory by name (see :data:`BUILTINS`), with its keyword options."""
    makers = {"line": line, "circle": circle, "figure-eight": figure_eight, "ping-pong": ping_pong}
    if name == "smooth-random":
        if rng is None:
            raise TrajectoryError("the smooth-random trajectory needs a numpy Generator (rng=...)")
        return smooth_random(rng, **kwargs)
    if name not in makers:
        raise TrajectoryError(f"unknown trajectory {name!r}; choose one of {list(BUILTINS)} "
                              "or give a CSV file")
    return makers[name](**kwargs)


def from_csv(path: str | Path) -> Trajectory:
    """Read a ``t,x,y,z`` trajectory (s, m) and interpolate it with a cubic spline.

    Raises
    ------
    TrajectoryError
        Naming the file, row (1-based, counting the header as row 1) and
        column of the first problem: a missing column, a value that is not a
        number or not finite, time not strictly increasing, fewer than
        :data:`MIN_CSV_ROWS` rows; or a file that is too large, not UTF-8 or
        not CSV (see :mod:`delta.csvio`).
    """
    path = Path(path)
    header, table = read_csv(path, TrajectoryError, "trajectory file")
    missing = [c for c in CSV_COLUMNS if c not in header]
    if missing:
        raise TrajectoryError(f"{path}: missing column(s) {missing}; the header must contain "
                              f"{','.join(CSV_COLUMNS)} (s, m), found {header[:10]}")
    columns = [header.index(c) for c in CSV_COLUMNS]
    rows = []
    for row_no, cells in enumerate(table, start=2):
        if not cells:
            continue  # a blank line, as csv.DictReader skipped them
        row = {col: (cells[j] if j < len(cells) else None)
               for col, j in zip(CSV_COLUMNS, columns, strict=True)}
        values = []
        for col in CSV_COLUMNS:
            raw = row.get(col)
            try:
                v = float(raw)
            except (TypeError, ValueError):
                raise TrajectoryError(f"{path}: row {row_no}, column {col!r}: "
                                      f"{raw!r} is not a number") from None
            if not math.isfinite(v):
                raise TrajectoryError(f"{path}: row {row_no}, column {col!r}: value {raw!r} is "
                                      "not finite (NaN/inf); fix or drop the row")
            if abs(v) > MAX_CSV_VALUE:
                raise TrajectoryError(f"{path}: row {row_no}, column {col!r}: |{raw}| exceeds "
                                      f"{MAX_CSV_VALUE:g} (s or m); values are in seconds and metres")
            values.append(v)
        if rows and values[0] <= rows[-1][0]:
            raise TrajectoryError(f"{path}: row {row_no}, column 't': time {values[0]!r} s does not "
                                  f"increase (previous row has {rows[-1][0]!r} s); sort the rows "
                                  "and remove duplicates")
        rows.append(values)
    if len(rows) < MIN_CSV_ROWS:
        raise TrajectoryError(f"{path}: {len(rows)} data row(s); a trajectory needs at least "
                              f"{MIN_CSV_ROWS} to be interpolated")
    data = np.array(rows)
    return _spline(f"csv:{path.name}", data[:, 0], data[:, 1:])


def check_trackable(params: DeltaParams, traj: Trajectory, offset: np.ndarray,
                    standoff: float = DEFAULT_STANDOFF, dt: float = 0.01) -> None:
    """Check that a camera ``standoff`` m above the ball stays inside the workspace.

    The platform that tracks the ball sits at ``ball - offset - (0, 0, standoff)``
    (``offset``: camera optical centre relative to the platform centre, m).

    Raises
    ------
    UnreachableTrajectoryError
        At the first sampled time (``dt`` s apart) where that platform position
        is outside the workspace or the joint limits of ``params``.
    """
    span = min(traj.duration, 600.0)
    t = np.linspace(0.0, span, max(2, math.ceil(span / dt) + 1))
    platform = traj.position(t) - np.asarray(offset, float) - np.array([0.0, 0.0, standoff])
    ok = reachable(params, platform)
    if not np.all(ok):
        k = int(np.argmin(ok))
        ball = traj.position(t[k])
        raise UnreachableTrajectoryError(
            f"trajectory {traj.name!r} is not trackable at t = {t[k]:.3f} s: ball at "
            f"{np.round(ball * 1e3, 1).tolist()} mm needs the platform at "
            f"{np.round(platform[k] * 1e3, 1).tolist()} mm (camera {standoff} m above it), outside "
            "the workspace or joint limits; move or shrink the trajectory",
            float(t[k]), tuple(float(v) for v in ball),
        )
