"""Distance to singularities and workspace sampling.

Two kinds of singularity bound a Delta's useful workspace:

* **boundary (serial)**: a leg's arm and forearm aligned, stretched or folded —
  the edge of the reachable set. For leg i the platform joint C_i can be at any
  distance from the elbow circle between ``sqrt((a - rho)^2 + t^2)`` and
  ``sqrt((a + rho)^2 + t^2)`` (rho: distance of C_i from the motor axis in the
  arm plane, t: offset across it). The forearm length ``b`` must lie in that
  interval; how far inside it lies is a distance in metres, and since both
  bounds are point-to-circle distances (unit gradient in P) it is, to first
  order, the Cartesian distance of P from that leg's boundary surface.
* **parallel**: the three forearms coplanar, where the platform gains a free
  motion. Measured by the determinant of the unit forearm directions,
  converted to an approximate distance in metres by dividing by its gradient.

:func:`singularity_distance` is the smaller of the two — the number the
calibration uses to keep poses "5–10 cm from a singularity" (section V.A).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from delta.errors import UnreachablePoseError
from delta.kinematics import ik, leg_local, leg_vectors
from delta.params import DeltaParams

#: Geometric arm-angle range the mechanism allows (rad): arms may not swing
#: up into the base nor far past straight down.
JOINT_LIMITS = (math.radians(-40.0), math.radians(95.0))

#: Cartesian box the sampler draws from (m, robot frame, z down).
SAMPLE_BOX = np.array([[-0.8, 0.8], [-0.8, 0.8], [0.35, 1.5]])

_PARALLEL_STEP = 1e-4  # m; central-difference step for the determinant's gradient


def boundary_margin(params: DeltaParams, P: np.ndarray) -> np.ndarray:
    """Per-leg distance to the stretched/folded boundary (m), shape (..., 3).

    Negative outside the workspace. Vectorised over P of shape (..., 3).
    """
    P = np.asarray(P, dtype=float)
    dx, cy, cz = leg_local(params, P)
    rho = np.hypot(dx, cz)
    far = np.sqrt((params.a + rho) ** 2 + cy**2) - params.b
    near = params.b - np.sqrt((params.a - rho) ** 2 + cy**2)
    return np.minimum(far, near)


def _unit_forearm_det(params: DeltaParams, P: np.ndarray) -> np.ndarray:
    L = leg_vectors(params, ik(params, P), P)
    return np.linalg.det(L / np.linalg.norm(L, axis=-1, keepdims=True))


def parallel_distance(params: DeltaParams, P: np.ndarray) -> np.ndarray:
    """Approximate distance (m) to the parallel singularity, shape (...,).

    ``|det(n)| / |grad det(n)|`` with ``n`` the unit forearm directions — a
    first-order estimate, exact for a locally linear determinant.

    Raises
    ------
    UnreachablePoseError
        When P (or a point within 0.1 mm of it) is outside the workspace.
    """
    P = np.asarray(P, dtype=float)
    det = _unit_forearm_det(params, P)
    grad = np.empty(P.shape)
    for k in range(3):
        step = np.zeros(3)
        step[k] = _PARALLEL_STEP
        grad[..., k] = (_unit_forearm_det(params, P + step) - _unit_forearm_det(params, P - step)) / (
            2 * _PARALLEL_STEP
        )
    return np.abs(det) / np.maximum(np.linalg.norm(grad, axis=-1), 1e-12)


def singularity_distance(params: DeltaParams, P: np.ndarray) -> np.ndarray:
    """Distance (m) from P to the nearest singularity of either kind, shape (...,)."""
    P = np.asarray(P, dtype=float)
    return np.minimum(np.min(boundary_margin(params, P), axis=-1), parallel_distance(params, P))


def within_joint_limits(params: DeltaParams, q: np.ndarray) -> np.ndarray:
    """True where every geometric arm angle q + theta0 lies in :data:`JOINT_LIMITS`."""
    theta = np.asarray(q) + params.theta0
    return np.all((theta >= JOINT_LIMITS[0]) & (theta <= JOINT_LIMITS[1]), axis=-1)


def reachable(params: DeltaParams, P: np.ndarray) -> np.ndarray:
    """True where P (..., 3) has an IK solution within the joint limits; shape (...,)."""
    P = np.asarray(P, dtype=float)
    ok = np.all(boundary_margin(params, P) > 0, axis=-1)
    result = np.zeros(ok.shape, dtype=bool)
    if np.any(ok):
        q = ik(params, P[ok])
        result[ok] = within_joint_limits(params, q)
    return result


def sample_workspace(
    params: DeltaParams,
    rng: np.random.Generator,
    n: int,
    *,
    distance_range: tuple[float, float] = (0.0, np.inf),
    box: np.ndarray = SAMPLE_BOX,
    max_draws: int = 200_000,
    accept: Callable[[np.ndarray], np.ndarray] | None = None,
    batch: int | None = None,
) -> np.ndarray:
    """Draw ``n`` reachable points (m), shape (n, 3), uniformly in ``box``.

    Points are kept when within the joint limits and their
    :func:`singularity_distance` lies in ``distance_range`` (m) — e.g.
    ``(0.05, 0.10)`` for the paper's calibration poses near the boundary.

    Parameters
    ----------
    accept : callable, optional
        An extra filter applied first: candidates (m, shape (k, 3)) -> bool
        mask (k,), e.g. "the ball is in view from there".
    batch : int, optional
        Candidates drawn per round (default ``max(256, 4 n)``).

    Raises
    ------
    UnreachablePoseError
        If fewer than ``n`` points qualify after ``max_draws`` candidates.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    lo, hi = distance_range
    if not 0 <= lo < hi:
        raise ValueError(f"distance_range must satisfy 0 <= low < high, got {distance_range}")
    box = np.asarray(box, dtype=float)
    kept: list[np.ndarray] = []
    count, drawn = 0, 0
    batch = batch or max(256, 4 * n)
    while count < n and drawn < max_draws:
        cand = rng.uniform(box[:, 0], box[:, 1], size=(batch, 3))
        drawn += batch
        if accept is not None:
            cand = cand[accept(cand)]
        cand = cand[reachable(params, cand)]
        if len(cand) == 0:
            continue
        d = singularity_distance(params, cand)
        cand = cand[(d >= lo) & (d <= hi)]
        kept.append(cand)
        count += len(cand)
    if count < n:
        raise UnreachablePoseError(
            f"only {count} of {n} points with singularity distance in [{lo}, {hi}] m"
            f"{' (and accepted by the filter)' if accept is not None else ''} found in {drawn} draws; "
            "widen distance_range or the sampling box"
        )
    return np.concatenate(kept)[:n]
