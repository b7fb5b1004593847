"""The arm resolvers: what the drives report of the arm angles.

A resolver reads the arm angle relative to its own zero, which sits at the
robot's true home offset: ``q = theta - theta0_true`` (docs/ARCHITECTURE.md, "Conventions"). The reading
is then

* perturbed by optional Gaussian noise (``noise_std``, rad, per reading), and
* quantised to ``resolution`` rad: ``q = round(q / resolution) * resolution``.

The default resolution is one count of a 20-bit absolute resolver on the motor
shaft behind a 10:1 gearbox: ``2 pi / (2**20 * 10)`` = 0.599 urad at the arm,
i.e. 0.3 um at the 0.5 m elbow — far below the calibration's resolution, but
not zero, so quantisation is real and testable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.errors import SimError

#: Counts per motor revolution (20-bit resolver) and the gearbox ratio.
COUNTS_PER_MOTOR_REV = 2**20
GEAR_RATIO = 10
#: Default quantisation step at the arm (rad).
DEFAULT_RESOLUTION = 2 * math.pi / (COUNTS_PER_MOTOR_REV * GEAR_RATIO)


@dataclass(frozen=True)
class ResolverModel:
    """Quantisation step (rad, > 0) and Gaussian noise (rad, standard deviation, >= 0)."""

    resolution: float = DEFAULT_RESOLUTION
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise SimError(f"resolver resolution must be positive (rad), got {self.resolution!r}")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise SimError(f"resolver noise_std must be >= 0 (rad), got {self.noise_std!r}")

    def read(self, theta: np.ndarray, theta0: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Resolver readings (rad, shape (3,)) for true arm angles ``theta`` (rad).

        ``rng`` is drawn from only when ``noise_std > 0``, so a noiseless
        resolver leaves the generator's stream untouched.
        """
        if self.noise_std == 0 and isinstance(theta, list) and isinstance(theta0, list):
            return np.array(self.quantise([a - b for a, b in zip(theta, theta0, strict=True)]))
        q = np.asarray(theta, dtype=float) - np.asarray(theta0, dtype=float)
        if self.noise_std > 0:
            q = q + rng.normal(0.0, self.noise_std, size=q.shape)
        if q.shape == (3,):
            return np.array(self.quantise(q.tolist()))
        return np.round(q / self.resolution) * self.resolution

    def quantise(self, q: list[float]) -> list[float]:
        """Readings (rad, floats) rounded to the resolution, in scalar arithmetic.

        The same numbers as ``np.round(q / resolution) * resolution`` (half
        to even, as Python's round); numpy's per-call cost dominates for three
        angles read every frame. ``theta`` and ``theta0`` given to :meth:`read`
        as lists of floats skip numpy altogether (noiseless resolvers).
        """
        r = self.resolution
        return [round(v / r) * r for v in q]
