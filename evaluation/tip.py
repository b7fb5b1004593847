"""The tracking index of performance, TIP (paper eq. 23).

``TIP = sum_k |e(k)| / sum_k |v_b(k)|``

over the visual-controller samples ``k``, with ``e`` the tracking error and
``v_b`` the ball velocity in the world (robot) frame.

Unit convention: ``e`` in mm and ``v_b`` in mm *per visual sample*
(``|v_b| T``, T = 1/120 s). TIP is then dimensionless — the tracking error
expressed as an effective lag in samples of the ball's own motion — and of the
order of the paper's values (0.543 nominal, 0.437 calibrated: an error of
about half a sample of motion). In SI: ``TIP = sum |e| / (T sum |v|)`` with
``e`` in m and ``v`` in m/s.

Two forms are reported:

* the paper's: the controller-visible error and the *estimated* ball velocity
  (all the real system could measure);
* ground truth: the true error and the true ball velocity, which only the
  simulator knows.
"""

from __future__ import annotations

import numpy as np

from delta.camera import CAMERA_PERIOD


def tip_sums(
    errors: np.ndarray, velocities: np.ndarray, period: float = CAMERA_PERIOD
) -> tuple[float, float]:
    """The two sums of eq. (23): ``(sum |e|, T sum |v|)`` in m, over samples where both are finite.

    Kept separate so trials can be pooled honestly (the ratio of pooled sums is
    the TIP of the concatenated run; a mean of ratios is not).

    Raises
    ------
    ValueError
        On mismatched shapes or a non-positive period.
    """
    e = np.asarray(errors, dtype=float)
    v = np.asarray(velocities, dtype=float)
    if e.shape != v.shape or e.ndim != 2 or e.shape[1] != 3:
        raise ValueError(f"errors and velocities must both have shape (N, 3), got {e.shape} and {v.shape}")
    if not period > 0:
        raise ValueError(f"period must be positive (s), got {period!r}")
    ok = np.all(np.isfinite(e), axis=1) & np.all(np.isfinite(v), axis=1)
    return (float(np.sum(np.linalg.norm(e[ok], axis=1))),
            float(np.sum(np.linalg.norm(v[ok], axis=1))) * period)


def tip(errors: np.ndarray, velocities: np.ndarray, period: float = CAMERA_PERIOD) -> float:
    """TIP of error vectors (m, (N, 3)) and ball velocities (m/s, (N, 3)).

    Samples where either vector is not finite (no estimate yet) are left out
    of both sums. Returns NaN when no sample remains or the ball never moved.

    Raises
    ------
    ValueError
        On mismatched shapes or a non-positive period.
    """
    num, den = tip_sums(errors, velocities, period)
    return num / den if den > 0 else float("nan")
