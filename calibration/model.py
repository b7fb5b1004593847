"""The calibration's constraint equations (paper eqs. 3–5) and their Jacobian (eq. 7).

Each calibration pose k gives absolute resolver readings ``q_k`` (rad, shape
(3,)) and a platform increment ``Pi_k`` (m) measured by the camera relative to
the reference pose. With the unknowns

``U = [u_1, u_2, u_3, P0]``,  ``u_i = [a_i, b_i, h_i, theta0_i]``

(15 numbers; lengths in m, angles in rad) the pose must satisfy, for each leg,

``Gamma_ik = |B_i(q_ik + theta0_i) - C_i(P0 + Pi_k)|^2 - b_i^2 = 0``   (eq. 4)

with ``theta = q + theta0`` exactly as :mod:`delta.kinematics` uses it, so the
fitted ``theta0`` is the home offset of *absolute* resolver readings and the
calibrated :class:`~delta.DeltaParams` is directly usable by the controller.
``P0`` is the platform centre at the reference pose (``Pi_ref = 0``).

The paper writes the observation matrix as 3k x 18; with ``u_i`` of four
entries and ``P0`` of three, ``U`` has 15 entries, so J here is 3k x 15. The
18 of the paper matches one more unknown per leg (five per leg + P0, e.g. with
``H_i`` still in U before it was found unidentifiable); the full-set study in
:mod:`calibration.observability` uses 3k x 21 (all six fields per leg + P0).

Rows are grouped leg-major as in eq. (5):
``[Gamma_11 .. Gamma_1k, Gamma_21 .. Gamma_2k, Gamma_31 .. Gamma_3k]``.
Gamma is in m^2; ``Gamma / (2 b)`` is, to first order, the forearm-length
misfit in m, which is what reports quote.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from delta.kinematics import radial
from delta.params import FIELDS, PAPER_FREE_FIELDS, DeltaParams

#: Names of the reference platform position entries appended to U.
P0_NAMES = ("Px0", "Py0", "Pz0")
#: Every per-leg field the model can differentiate (the full observability set).
ALL_FIELDS = ("a", "b", "h", "theta0", "H", "phi")


def unknown_names(free: Sequence[str] = PAPER_FREE_FIELDS) -> list[str]:
    """Names of the entries of U: ``a1, b1, h1, theta01, a2, ..., Px0, Py0, Pz0``."""
    return DeltaParams.vector_names(free) + list(P0_NAMES)


def is_angle(name: str) -> bool:
    """True for the entries of U that are angles (rad)."""
    return name.startswith(("theta0", "phi"))


def pack(params: DeltaParams, P0: np.ndarray, free: Sequence[str] = PAPER_FREE_FIELDS) -> np.ndarray:
    """U from a parameter set and the reference position; shape (3 len(free) + 3,)."""
    return np.concatenate([params.to_vector(free), np.asarray(P0, dtype=float).reshape(3)])


def unpack(
    U: np.ndarray, base: DeltaParams, free: Sequence[str] = PAPER_FREE_FIELDS
) -> tuple[DeltaParams, np.ndarray]:
    """(parameter set, P0) from U; fields not in ``free`` are taken from ``base``.

    Raises
    ------
    delta.InvalidParamsError
        When U describes no valid robot (e.g. a negative length).
    """
    U = np.asarray(U, dtype=float)
    n = 3 * len(free)
    return base.with_vector(U[:n], free), U[n:].copy()


def unpack_unchecked(
    U: np.ndarray, base: DeltaParams, free: Sequence[str] = PAPER_FREE_FIELDS
) -> tuple[DeltaParams, np.ndarray]:
    """Like :func:`unpack` without validation (the solver's inner loop): (candidate, P0).

    The candidate comes from :meth:`delta.DeltaParams.with_vector_unchecked`:
    an iterate may leave the valid robots on its way to the answer.
    """
    U = np.asarray(U, dtype=float)
    n = 3 * len(free)
    return base.with_vector_unchecked(U[:n], free), U[n:].copy()


def _check_poses(q: np.ndarray, Pi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q = np.asarray(q, dtype=float)
    Pi = np.asarray(Pi, dtype=float)
    if q.ndim != 2 or q.shape[1] != 3 or Pi.shape != q.shape:
        raise ValueError(f"q and Pi must both have shape (k, 3), got {q.shape} and {Pi.shape}")
    return q, Pi


def leg_geometry(params: DeltaParams, P0: np.ndarray, q: np.ndarray, Pi: np.ndarray):
    """Per-pose, per-leg forearm vectors and arm angles.

    Returns
    -------
    L : ndarray, shape (k, 3, 3)
        ``B_i - C_i`` (m) for pose k, leg i.
    theta : ndarray, shape (k, 3)
        Geometric arm angles ``q + theta0`` (rad).
    """
    q, Pi = _check_poses(q, Pi)
    theta = q + params.theta0
    u = radial(params)
    reach = params.H + params.a * np.cos(theta)  # (k, 3)
    B = reach[..., None] * u + (params.a * np.sin(theta))[..., None] * np.array([0.0, 0.0, 1.0])
    C = (np.asarray(P0, dtype=float) + Pi)[:, None, :] + params.h[:, None] * u
    return B - C, theta


def residuals(params: DeltaParams, P0: np.ndarray, q: np.ndarray, Pi: np.ndarray) -> np.ndarray:
    """Phi(U, V) of eq. (5): the stacked Gamma_ik (m^2), shape (3k,), leg-major."""
    L, _ = leg_geometry(params, P0, q, Pi)
    gamma = np.sum(L**2, axis=-1) - params.b**2  # (k, 3)
    return gamma.T.reshape(-1)


def jacobian(
    params: DeltaParams,
    P0: np.ndarray,
    q: np.ndarray,
    Pi: np.ndarray,
    free: Sequence[str] = PAPER_FREE_FIELDS,
) -> np.ndarray:
    """The observation matrix J = dPhi/dU of eq. (7), shape (3k, 3 len(free) + 3).

    Analytic, with ``L = B - C``, ``u`` the radial and ``t`` the tangential
    unit vector of the leg and ``e = (cos th, 0, sin th)`` in the leg plane:

    * dGamma/da     = 2 L . (cos th u + sin th z)
    * dGamma/db     = -2 b
    * dGamma/dh     = -2 L . u
    * dGamma/dtheta0 = 2 a L . (-sin th u + cos th z)
    * dGamma/dH     = 2 L . u            (= -dGamma/dh: only H - h matters)
    * dGamma/dphi   = 2 (H + a cos th - h) L . t
    * dGamma/dP0    = -2 L

    Leg i's row block is zero outside its own u_i columns and the P0 columns
    (the block structure of eq. 7).
    """
    bad = [f for f in free if f not in FIELDS]
    if bad:
        raise ValueError(f"free fields must be among {list(FIELDS)}, got {list(free)}")
    L, theta = leg_geometry(params, P0, q, Pi)
    k = L.shape[0]
    u = radial(params)  # (3 legs, 3)
    t = np.stack([-np.sin(params.phi), np.cos(params.phi), np.zeros(3)], axis=1)
    Lu = np.einsum("kij,ij->ki", L, u)
    Lt = np.einsum("kij,ij->ki", L, t)
    Lz = L[..., 2]
    c, s = np.cos(theta), np.sin(theta)
    per_field = {
        "a": 2 * (c * Lu + s * Lz),
        "b": np.broadcast_to(-2 * params.b, (k, 3)),
        "h": -2 * Lu,
        "theta0": 2 * params.a * (-s * Lu + c * Lz),
        "H": 2 * Lu,
        "phi": 2 * (params.H + params.a * c - params.h) * Lt,
    }
    nf = len(free)
    J = np.zeros((3, k, 3 * nf + 3))
    for i in range(3):
        for j, name in enumerate(free):
            J[i, :, i * nf + j] = per_field[name][:, i]
        J[i, :, 3 * nf :] = -2 * L[:, i, :]
    return J.reshape(3 * k, 3 * nf + 3)


def measurement_jacobians(
    params: DeltaParams, P0: np.ndarray, q: np.ndarray, Pi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Sensitivities of Gamma_ik to the measurements of pose k.

    Returns
    -------
    dG_dPi : ndarray, shape (k, 3, 3)
        dGamma_ik / dPi_k (m): row i is ``-2 L_ik``.
    dG_dq : ndarray, shape (k, 3)
        dGamma_ik / dq_ik (m^2/rad); Gamma_ik depends on its own leg's q only.
    """
    L, theta = leg_geometry(params, P0, q, Pi)
    u = radial(params)
    Lu = np.einsum("kij,ij->ki", L, u)
    dG_dq = 2 * params.a * (-np.sin(theta) * Lu + np.cos(theta) * L[..., 2])
    return -2 * L, dG_dq


def _forearm_scale(params: DeltaParams) -> np.ndarray:
    return 2 * params.b


def length_misfit(params: DeltaParams, P0: np.ndarray, q: np.ndarray, Pi: np.ndarray) -> np.ndarray:
    """Gamma_ik / (2 b_i): the forearm-length misfit (m), shape (k, 3) (pose, leg)."""
    return residuals(params, P0, q, Pi).reshape(3, -1).T / _forearm_scale(params)


__all__ = [
    "ALL_FIELDS",
    "P0_NAMES",
    "is_angle",
    "jacobian",
    "leg_geometry",
    "length_misfit",
    "measurement_jacobians",
    "pack",
    "residuals",
    "unknown_names",
    "unpack",
]
