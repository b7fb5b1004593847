"""Randomised ball motions for studies: a trajectory family drawn in phase, size, centre and speed.

A :class:`Motion` is plain data (it goes into a trial's JSON spec); the worker
that runs the trial turns it into a :class:`sim.trajectories.Trajectory` with
:meth:`Motion.build`. Draws come from a generator the caller seeds per ball
motion, so the three parameter sets of one paired comparison see the very same
motion (common random numbers).

What is randomised, for a built-in family (:data:`sim.trajectories.BUILTINS`):

* **speed**: the peak speed, uniform in :data:`SPEED_RANGE` (below 1 m/s, as
  in the paper's Table 2); the periodic families are time-scaled to it
  exactly (their speed is inversely proportional to their period), the
  smooth random walk gets it as its speed limit;
* **size**: the amplitude (line), radius (circle), half-extents
  (figure-eight, smooth-random) or sweep and height (ping-pong) times a
  factor uniform in :data:`SCALE_RANGE`;
* **centre**: shifted by up to :data:`CENTRE_SHIFT` (m) per axis;
* **phase**: the trial starts a uniform fraction of one period into the path;
* **shape** (smooth-random only): its knots' seed.

A CSV trajectory is used as it is (a user's recorded path is not ours to
distort); its content's SHA-256 goes into the spec, so a changed file is a
changed study for ``--resume``.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from sim import trajectories
from sim.errors import TrajectoryError
from sim.trajectories import DEFAULT_CENTRE, Trajectory

#: Peak ball speed of a randomised motion (m/s).
SPEED_RANGE = (0.4, 0.95)
#: Size factor of a randomised motion.
SCALE_RANGE = (0.8, 1.2)
#: Largest shift of the centre per axis (m).
CENTRE_SHIFT = (0.04, 0.04, 0.04)
#: The periodic families' period at their default size and how it is named.
_PERIOD_ARG = {"line": "period", "circle": "period", "figure-eight": "period", "ping-pong": "bounce_period"}
_DEFAULT_PERIOD = {"line": 2.0, "circle": 1.5, "figure-eight": 3.0, "ping-pong": 0.5}
#: A shifted motion's phase is at most one period; smooth-random has none, so this many seconds.
_SMOOTH_PHASE_SPAN = 5.0


@dataclass(frozen=True)
class Motion:
    """One ball motion: a family and its draw (SI units; JSON-able with :meth:`as_dict`).

    ``family`` is a built-in name or a CSV path. ``speed`` (m/s) is the peak
    speed (``None``: the family's default), ``scale`` the size factor,
    ``centre_offset`` (m) the centre shift, ``phase`` the start as a fraction
    of one period, ``shape_seed`` the smooth-random knots' seed.
    """

    family: str
    speed: float | None = None
    scale: float = 1.0
    centre_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    phase: float = 0.0
    shape_seed: int = 0
    file_sha256: str | None = None  # a CSV family's content: a changed file is a different motion

    @classmethod
    def draw(cls, family: str, rng: np.random.Generator) -> Motion:
        """A random motion of ``family`` (a CSV path is returned undrawn, with its content's hash)."""
        if family not in trajectories.BUILTINS:
            return cls.of_file(family)
        speed = float(rng.uniform(*SPEED_RANGE))
        scale = float(rng.uniform(*SCALE_RANGE))
        shift = tuple(float(v) for v in rng.uniform(-1.0, 1.0, 3) * np.asarray(CENTRE_SHIFT))
        return cls(family, speed, scale, shift, float(rng.uniform()), int(rng.integers(2**31)))

    @classmethod
    def undrawn(cls, family: str) -> Motion:
        """The family's default motion (a CSV file as it is)."""
        return cls(family) if family in trajectories.BUILTINS else cls.of_file(family)

    @classmethod
    def of_file(cls, path: str) -> Motion:
        """A CSV trajectory as it is, identified by its content."""
        return cls(path, file_sha256=_sha256(path))

    @classmethod
    def from_dict(cls, data: dict) -> Motion:
        return cls(data["family"], data.get("speed"), data.get("scale", 1.0),
                   tuple(data.get("centre_offset", (0.0, 0.0, 0.0))), data.get("phase", 0.0),
                   data.get("shape_seed", 0), data.get("file_sha256"))

    def as_dict(self) -> dict:
        out = asdict(self)
        out["centre_offset"] = list(self.centre_offset)
        if self.file_sha256 is None:
            del out["file_sha256"]  # built-in families: nothing to identify
        return out

    def build(self, duration: float) -> Trajectory:
        """The trajectory, long enough for a trial of ``duration`` s after the phase shift."""
        if self.family not in trajectories.BUILTINS:
            traj = trajectories.from_csv(self.family)
            if self.file_sha256 is not None and _sha256(self.family) != self.file_sha256:
                raise TrajectoryError(f"trajectory file {self.family!r} changed since the study was defined; "
                                      "run the study anew (another --out)")
            return traj
        centre = tuple(c + d for c, d in zip(DEFAULT_CENTRE, self.centre_offset, strict=True))
        span = duration + 2 * max(_DEFAULT_PERIOD.values()) + _SMOOTH_PHASE_SPAN + 1.0
        if self.family == "smooth-random":
            base = trajectories.smooth_random(
                np.random.default_rng(self.shape_seed), centre=centre,
                extent=tuple(self.scale * e for e in (0.2, 0.2, 0.1)), duration=span,
                speed_limit=self.speed if self.speed is not None else 0.8)
            return _shifted(base, self.phase * _SMOOTH_PHASE_SPAN, duration)
        size = _size_kwargs(self.family, self.scale)
        period = _DEFAULT_PERIOD[self.family]
        if self.speed is not None:
            reference = trajectories.builtin(self.family, centre=centre, duration=2 * period, **size)
            period *= trajectories.max_speed(reference) / self.speed
        base = trajectories.builtin(self.family, centre=centre, duration=span,
                                    **{_PERIOD_ARG[self.family]: period}, **size)
        cycle = period * (8 if self.family == "ping-pong" else 1)  # ping-pong sweeps over 8 bounces
        return _shifted(base, self.phase * cycle, duration)


def _sha256(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise TrajectoryError(f"cannot read trajectory file {path!r}: {exc.strerror or exc}") from None


def _size_kwargs(family: str, scale: float) -> dict:
    if family == "line":
        return {"amplitude": 0.2 * scale}
    if family == "circle":
        return {"radius": 0.15 * scale}
    if family == "figure-eight":
        return {"size": (0.2 * scale, 0.1 * scale)}
    if family == "ping-pong":
        return {"sweep": 0.2 * scale, "height": 0.06 * scale}
    raise TrajectoryError(f"no size parameters for trajectory family {family!r}")


def _shifted(base: Trajectory, t0: float, duration: float) -> Trajectory:
    """``base`` started ``t0`` s into its path, lasting ``duration`` s."""
    if not (math.isfinite(t0) and t0 >= 0):
        raise TrajectoryError(f"a motion's phase shift must be >= 0 s, got {t0!r}")
    return Trajectory(base.name, duration, lambda t: base.position(t + t0), lambda t: base.velocity(t + t0))
