"""Synthetic calibration data from a known robot (tests, benchmarks, observability studies).

The robot is commanded to joint targets ``q_k``; it stands where *its* forward
kinematics puts it, ``P_k = fk(truth, q_k)``, and the camera sees the fixed ball
at ``c_k = R^T (ball - P_k - offset)``. Noise, when asked for, is Gaussian on
each frame's ball centre (``sigma_c``, m, per axis, independent frames) and on
the resolvers (``sigma_q``, rad); the stored means average ``n_images`` frames.
"""

from __future__ import annotations

import numpy as np

from calibration.data import CalibrationData
from delta.camera import CameraMount
from delta.kinematics import fk
from delta.params import DeltaParams


def synthetic_data(
    truth: DeltaParams,
    q: np.ndarray,
    ball: np.ndarray,
    rng: np.random.Generator | None = None,
    *,
    mount: CameraMount | None = None,
    sigma_c: float | np.ndarray = 0.0,
    sigma_q: float = 0.0,
    n_images: int = 1,
    reference: int = 0,
) -> CalibrationData:
    """Data a perfect capture of robot ``truth`` at joint readings ``q`` would store.

    Parameters
    ----------
    truth : DeltaParams
        The as-built robot.
    q : array-like, shape (k, 3)
        Absolute resolver readings of the poses (rad).
    ball : array-like, shape (3,)
        The fixed ball's centre in the robot frame (m).
    rng : numpy.random.Generator, optional
        Required when any noise is non-zero.
    mount : CameraMount, optional
        The *true* camera mount (default: the design mount).
    sigma_c : float or array-like of shape (3,)
        Per-frame standard deviation of the ball centre, camera frame (m).
    sigma_q : float
        Per-frame standard deviation of the resolver readings (rad).
    n_images : int
        Frames averaged per pose.
    """
    q = np.asarray(q, dtype=float)
    mount = mount or CameraMount()
    P = fk(truth, q)
    c = mount.camera_from_robot(P, np.asarray(ball, dtype=float))
    sig_c = np.broadcast_to(np.asarray(sigma_c, dtype=float), (3,))
    noisy = np.any(sig_c > 0) or sigma_q > 0
    if noisy and rng is None:
        raise ValueError("a random generator is required for noisy synthetic data")
    q_meas = q.copy()
    if noisy:
        c = c + rng.normal(size=c.shape) * sig_c / np.sqrt(n_images)
        q_meas = q + rng.normal(size=q.shape) * sigma_q / np.sqrt(n_images)
    k = len(q)
    cov = np.broadcast_to(np.diag(np.maximum(sig_c, 1e-12) ** 2), (k, 3, 3)).copy()
    return CalibrationData(
        q=q_meas, q_std=np.full((k, 3), sigma_q), c=c, c_cov=cov,
        n_images=np.full(k, int(n_images)), R_robot_cam=mount.R_robot_cam, reference=reference,
        meta={"source": "synthetic"},
    )


def perturbed_robot(
    base: DeltaParams,
    rng: np.random.Generator,
    *,
    length_sigma: float = 1.5e-3,
    theta0_sigma: float = np.deg2rad(0.6),
    H_sigma: float = 0.0,
    phi_sigma: float = 0.0,
) -> DeltaParams:
    """A random as-built robot: ``base`` with Gaussian errors (m, rad) on its fields.

    The defaults are the size of the differences between Table 1's nominal and
    calibrated columns (a few mm, under a degree). ``H`` and ``phi`` stay exact
    unless their sigmas are given (errors the paper's model cannot express).
    """
    return base.replace(
        a=base.a + rng.normal(size=3) * length_sigma,
        b=base.b + rng.normal(size=3) * length_sigma,
        h=base.h + rng.normal(size=3) * length_sigma,
        theta0=base.theta0 + rng.normal(size=3) * theta0_sigma,
        H=base.H + rng.normal(size=3) * H_sigma,
        phi=base.phi + rng.normal(size=3) * phi_sigma,
    )
