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
#: Names of the camera's mount-rotation angles appended to U after P0 when
#: they are identified (``calibrate --identify mount-rotation``): the small
#: angles (rad) of ``R = R_design @ Rx @ Ry @ Rz`` (:func:`delta.asbuilt.rotation_xyz`).
MOUNT_NAMES = ("mount_rx", "mount_ry", "mount_rz")


def unknown_names(free: Sequence[str] = PAPER_FREE_FIELDS, mount: bool = False) -> list[str]:
    """Names of the entries of U: ``a1, b1, h1, theta01, a2, ..., Px0, Py0, Pz0``
    (then ``mount_rx, mount_ry, mount_rz`` with ``mount``)."""
    return DeltaParams.vector_names(free) + list(P0_NAMES) + (list(MOUNT_NAMES) if mount else [])


def is_angle(name: str) -> bool:
    """True for the entries of U that are angles (rad)."""
    return name.startswith(("theta0", "phi", "mount_"))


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


def _rotations(angles) -> tuple[np.ndarray, list[np.ndarray]]:
    """``Rx @ Ry @ Rz`` and its three partial derivatives (3x3 each)."""
    ax, ay, az = (float(a) for a in angles)
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    dRx = np.array([[0, 0, 0], [0, -sx, -cx], [0, cx, -sx]])
    dRy = np.array([[-sy, 0, cy], [0, 0, 0], [-cy, 0, -sy]])
    dRz = np.array([[-sz, -cz, 0], [cz, -sz, 0], [0, 0, 0]])
    return Rx @ Ry @ Rz, [dRx @ Ry @ Rz, Rx @ dRy @ Rz, Rx @ Ry @ dRz]


def rotate_increments(Pi: np.ndarray, R_design: np.ndarray, angles) -> np.ndarray:
    """The increments seen through the mount ``R_design @ Rx @ Ry @ Rz`` (m), shape (k, 3).

    ``Pi`` are the increments computed with the design rotation,
    ``Pi = -R_design (c_k - c_ref)`` (:meth:`CalibrationData.increments`); with
    the mount rotated by ``angles`` the same camera measurements give
    ``-R_design Rdev (c_k - c_ref) = R_design Rdev R_design^T Pi``. Linear in the
    measurements, so the reference pose still has a zero increment.
    """
    Rdev, _ = _rotations(angles)
    R = np.asarray(R_design, dtype=float)
    return np.asarray(Pi, dtype=float) @ (R @ Rdev @ R.T).T


def mount_jacobian(
    params: DeltaParams, P0: np.ndarray, q: np.ndarray, Pi: np.ndarray, R_design: np.ndarray, angles
) -> np.ndarray:
    """dPhi / d(mount angles): the three extra columns of J, shape (3k, 3) (m^2/rad).

    ``Pi`` are the design-rotation increments (as :func:`rotate_increments`
    takes them). With ``L`` the forearm vectors at the rotated increments and
    ``dGamma_ik/dPi_k = -2 L_ik`` (:func:`measurement_jacobians`):
    ``dGamma_ik/dalpha_j = -2 L_ik . (R_design dRdev_j R_design^T Pi_k)``.
    Rows leg-major like :func:`jacobian`.
    """
    R = np.asarray(R_design, dtype=float)
    _, dR = _rotations(angles)
    Pi = np.asarray(Pi, dtype=float)
    L, _ = leg_geometry(params, P0, q, rotate_increments(Pi, R, angles))  # (k, 3 legs, 3)
    cols = []
    for d in dR:
        dPi = Pi @ (R @ d @ R.T).T  # (k, 3)
        cols.append(-2 * np.einsum("kia,ka->ik", L, dPi).reshape(-1))
    return np.stack(cols, axis=1)


def _forearm_scale(params: DeltaParams) -> np.ndarray:
    return 2 * params.b


def length_misfit(params: DeltaParams, P0: np.ndarray, q: np.ndarray, Pi: np.ndarray) -> np.ndarray:
    """Gamma_ik / (2 b_i): the forearm-length misfit (m), shape (k, 3) (pose, leg)."""
    return residuals(params, P0, q, Pi).reshape(3, -1).T / _forearm_scale(params)


__all__ = [
    "ALL_FIELDS",
    "MOUNT_NAMES",
    "P0_NAMES",
    "is_angle",
    "jacobian",
    "leg_geometry",
    "length_misfit",
    "measurement_jacobians",
    "mount_jacobian",
    "pack",
    "residuals",
    "rotate_increments",
    "unknown_names",
    "unpack",
]
