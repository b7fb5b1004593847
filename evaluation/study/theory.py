r"""First-order theory of the TIP penalty of a kinematic model error.

The velocity mismatch
---------------------
The controller maps a Cartesian platform velocity ``u`` to joints through its
*model* parameter set, ``dq/dt = J_m(q)^{-1} u`` (``J = dP/dq``,
:func:`delta.kinematics.jacobian`); the real robot (the *true* set) moves
the platform by ``J_t(q) dq/dt``. So the executed velocity is

.. math::

    \dot P = J_t J_m^{-1} u = (I + D)\, u, \qquad D(q) = J_t(q)\, J_m(q)^{-1} - I.

The joint *positions* are commanded through the model's inverse kinematics,
``q = ik_m(P)``, whose derivative is ``J_m^{-1}``; the platform ends at
``fk_t(ik_m(P))``, whose derivative along the commanded motion is again
``I + D``. The position offset itself (``fk_t(ik_m(P)) - P``, millimetres,
slowly varying) is invisible to a camera in hand, whose loop regulates the
ball's position *relative to the camera*; only its rate of change ``D u``
disturbs the tracking. For Table 1-size errors ``|D|`` is of order 1e-2.

Along a tracked motion with ball velocity samples ``v_k`` at joint readings
``q_k``, the relative size of the velocity error is summarised by

.. math::

    d_{eff} = \frac{\sum_k |D(q_k)\, v_k|}{\sum_k |v_k|}

(:func:`effective_mismatch`; weighted like the TIP's own denominator), and by
the mean spectral norm of ``D`` (:func:`mismatch_norm`), an upper bound of
``|D v| / |v|`` in every direction.

The controller
--------------
Look-and-move with feedforward: the commanded platform velocity is
``u = \hat v_b + \lambda \hat e`` (gain ``\lambda`` in 1/s, ``e`` the ball's
position relative to its desired place in the camera, measured directly by
the camera, hence independent of the kinematic parameters), acting
``L`` camera periods (``T = 1/120`` s) after the image it comes from. The ball
velocity estimate is the rate of the ball's estimated robot-frame position
``fk(q) + R c``: with the ball's velocity relative to the camera ``r``
(measured directly) and the true ``v_b = \dot P + r``,

.. math::

    \hat v_b = J_{est}\, J_t^{-1} \dot P + r,

where ``J_est`` is the Jacobian of the parameter set the *estimator* uses.
TIP (eq. 23, :mod:`evaluation.tip`) in sample units is
``sum |e| / (T sum |v_b|)``, so an error ``\Delta e`` adds at most
``sum |\Delta e| / (T sum |v_b|)`` to it (triangle inequality).

Split controller (an ablation)
------------------------------
Estimation through the true set and motion through the wrong model
(``J_est = J_t``, ``J_m`` wrong): ``\hat v_b = v_b`` exactly, and the
feedforward executes ``(I + D) v_b``: a velocity disturbance ``D v_b``.
Conversely (estimation through the wrong set, motion through the true one):
``\hat v_b = (I + D)^{-1} \dot P + r \approx (I - D) v_b`` while tracking
(``\dot P \approx v_b``), executed unchanged: the disturbance is ``-D v_b``,
the same size to first order. Either way, for a disturbance ``w = D v_b``
varying slowly compared with the loop:

* the proportional loop ``\dot e = -\lambda e + w`` settles at
  ``e = w / \lambda``;
* the latency: the disturbance acts for ``L`` periods before any image that
  shows it can be acted upon, adding ``w L T``.

So ``|\Delta e| \approx |D v_b| (L T + 1/\lambda)`` and, in sample units,

.. math::

    \Delta TIP_{split} \approx d_{eff} \left(L + \frac{1}{\lambda T}\right)

(:func:`predict_split_delta_tip`). This is the full first-order size: it is
reached when ``\Delta e`` is aligned with the error already present; when it
is orthogonal to a larger existing error ``e_0`` it adds only about
``|\Delta e|^2 / (2 |e_0|)``. With ``d_eff = 1e-2``, ``L = 2`` and
``\lambda = 30`` /s it gives 0.06 samples (a 12 % improvement at TIP 0.44);
the paper's 19.5 % (``\Delta TIP = 0.106`` at 0.437) needs
``L + 1/(\lambda T) \approx 10`` — e.g. ``\lambda \approx 14`` /s at ``L = 2``.

Consistent controller (the faithful one)
----------------------------------------
Estimation and motion through the same wrong model (``J_est = J_m``):

.. math::

    \hat v_b = (I + D)^{-1} \dot P + r, \qquad
    \dot P_{next} = (I + D)(\hat v_b + \lambda \hat e)
                  = \dot P + (I + D)\, r + \lambda (I + D)\, \hat e .

With ``\dot P = v_b - r``: ``\dot P_{next} = v_b + D r + \lambda (I + D) \hat e``.
While the platform moves with the ball the feedforward error cancels
exactly — ``(I + D)(I + D)^{-1} v_b = v_b`` — and what remains acts on the
relative motion ``r`` (the rate of the tracking error itself) and on the
loop gain, ``\lambda`` becoming ``\lambda (I + D)``. Both perturb the error
dynamics by a relative amount of order ``|D|``, so to first order the tracking
error, and TIP, change by at most that fraction:

.. math::

    |\Delta TIP_{consistent}| \lesssim d_{eff}\, TIP

(:func:`predict_consistent_delta_tip`); removing the model error improves
TIP by at most about ``100 d_eff`` percent — ~1 % for Table 1-size errors.
(``D`` here acts on ``r`` and ``e``, not on ``v_b``, so the spectral norm,
:func:`mismatch_norm`, is the strict bound; ``d_eff`` is the typical size.)

Improvement
-----------
If the better set has ``TIP_improved`` and the worse ``TIP_improved +
\Delta TIP``, the improvement as Table 2 reports it is

.. math::

    100 \frac{\Delta TIP}{TIP_{improved} + \Delta TIP} \ \%

(:func:`predicted_improvement_pct`).
"""

from __future__ import annotations

import numpy as np

from delta.camera import CAMERA_PERIOD
from delta.kinematics import jacobian
from delta.params import DeltaParams


def _check_samples(x: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise ValueError(f"{name} must have shape (n, 3) with n >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def mismatch(model: DeltaParams, true: DeltaParams, q: np.ndarray) -> np.ndarray:
    """Velocity mismatch ``D = J_true(q) J_model(q)^{-1} - I`` (dimensionless).

    A Cartesian velocity ``u`` commanded through ``model``'s Jacobian moves the
    real (``true``) platform at ``(I + D) u``.

    Parameters
    ----------
    q : array-like, shape (..., 3)
        Resolver readings (rad) of the real robot.

    Returns
    -------
    D : ndarray, shape (..., 3, 3)

    Raises
    ------
    UnreachablePoseError
        From :func:`delta.kinematics.jacobian` (no assembly, or a singularity).
    """
    J_true = jacobian(true, q)
    J_model = jacobian(model, q)
    # X = J_t J_m^-1  <=>  J_m^T X^T = J_t^T: one solve, no explicit inverse.
    X = np.swapaxes(np.linalg.solve(np.swapaxes(J_model, -1, -2), np.swapaxes(J_true, -1, -2)), -1, -2)
    return X - np.eye(3)


def effective_mismatch(model: DeltaParams, true: DeltaParams, q: np.ndarray, v: np.ndarray) -> float:
    """``sum_k |D(q_k) v_k| / sum_k |v_k|``: the relative velocity error along a motion.

    Parameters
    ----------
    q : array-like, shape (n, 3)
        Resolver readings (rad) at the samples.
    v : array-like, shape (n, 3)
        Ball (platform) velocities (m/s) at the same samples, not all zero.

    Returns
    -------
    float
        Dimensionless; weighted by speed like TIP's denominator.

    Raises
    ------
    ValueError
        On shapes other than (n, 3) each, or a motion that never moves.
    """
    q = _check_samples(q, "q")
    v = _check_samples(v, "v")
    if q.shape != v.shape:
        raise ValueError(f"q and v must be samples of the same motion, got shapes {q.shape} and {v.shape}")
    speed = np.sum(np.linalg.norm(v, axis=1))
    if not speed > 0:
        raise ValueError("v must not be all zero (the motion must move)")
    Dv = np.einsum("nij,nj->ni", mismatch(model, true, q), v)
    return float(np.sum(np.linalg.norm(Dv, axis=1)) / speed)


def mismatch_norm(model: DeltaParams, true: DeltaParams, q: np.ndarray) -> float:
    """Mean spectral norm of ``D`` over the samples ``q`` (rad, shape (n, 3)); dimensionless."""
    q = _check_samples(q, "q")
    return float(np.mean(np.linalg.norm(mismatch(model, true, q), ord=2, axis=(-2, -1))))


def _check_nonnegative(value: float, name: str) -> float:
    value = float(value)
    if not (np.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return value


def predict_split_delta_tip(
    d_eff: float, gain: float, latency_periods: float, period: float = CAMERA_PERIOD
) -> float:
    """First-order TIP increase (sample units) of the split controller: ``d_eff (L + 1/(gain T))``.

    Parameters
    ----------
    d_eff : float
        Relative velocity mismatch (:func:`effective_mismatch`).
    gain : float
        Visual-loop gain lambda (1/s), > 0.
    latency_periods : float
        Latency L in camera periods, >= 0.
    period : float
        Camera period T (s), > 0.
    """
    d_eff = _check_nonnegative(d_eff, "d_eff")
    latency_periods = _check_nonnegative(latency_periods, "latency_periods")
    if not (np.isfinite(gain) and gain > 0):
        raise ValueError(f"gain must be > 0 (1/s), got {gain!r}")
    if not (np.isfinite(period) and period > 0):
        raise ValueError(f"period must be > 0 (s), got {period!r}")
    return d_eff * (latency_periods + 1.0 / (gain * period))


def predict_consistent_delta_tip(d_eff: float, tip: float) -> float:
    """First-order bound on ``|Delta TIP|`` of the consistent controller: ``d_eff * tip``.

    ``tip`` is the TIP (sample units) of the controller without the model error.
    """
    return _check_nonnegative(d_eff, "d_eff") * _check_nonnegative(tip, "tip")


def predicted_improvement_pct(delta_tip: float, tip_improved: float) -> float:
    """``100 delta_tip / (tip_improved + delta_tip)`` (%): the better set's improvement over the worse.

    The worse set has TIP ``tip_improved + delta_tip``.
    """
    delta_tip = _check_nonnegative(delta_tip, "delta_tip")
    tip_improved = _check_nonnegative(tip_improved, "tip_improved")
    if tip_improved + delta_tip == 0:
        raise ValueError("tip_improved + delta_tip must be > 0")
    return 100.0 * delta_tip / (tip_improved + delta_tip)
