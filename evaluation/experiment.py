"""One tracking trial: the as-built robot in the simulator, a controller with a parameter set.

A TRIAL is ``(as-built robot, controller parameter set, ball trajectory, seed,
controller settings) -> time series + metrics``. It is the only place where a
simulated world is put behind :class:`delta.interfaces.RobotInterface` for
tracking; the controller sees resolvers, images and its own parameter set,
while the ground truth is read here, for scoring only.

Everything is deterministic: the same arguments give the same numbers, bit
for bit.

Time series are sampled once per controller sample ``k`` (one camera frame,
``T = 1/120 s``), shape ``(N, ...)``, SI units, robot frame unless the name
says ``cam``. ``NaN`` marks values that do not exist at a sample (e.g. the
measurement of a frame where the ball was not found).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.tracker import TrackerSettings
from delta.params import DeltaParams


@dataclass(frozen=True)
class KeptImage:
    """A camera image kept for recordings: frame ``index`` at time ``t`` (s), its window."""

    index: int
    t: float
    image: np.ndarray
    window: tuple[int, int, int, int]  # u0, v0, width, height (px)


@dataclass
class TrialResult:
    """Time series and metrics of one tracking trial.

    Time series (N controller samples)
    ----------------------------------
    t : (N,) s — mid-exposure time of frame k.
    q : (N, 3) rad — resolver readings latched at exposure.
    q_ref : (N, 3) rad — joint reference issued after frame k.
    ball_est_pos, ball_est_vel : (N, 3) m, m/s — Kalman estimate (robot frame,
        the controller's parameter set) at the exposure time of frame k.
    ball_true_pos, ball_true_vel : (N, 3) m, m/s — simulator truth at t.
    platform_true : (N, 3) m — true platform centre P at t.
    platform_model : (N, 3) m — ``fk(controller params, q)``: where the
        controller believes the platform is.
    ball_cam_meas : (N, 3) m — the vision's ball centre in the camera frame
        (NaN where the ball was not measured).
    feature_error : (N, 3) — image-feature error ``(x, y, Z - Z*)``
        (normalised image coordinates, m).
    error_vis : (N, 3) m — controller-visible tracking error: estimated ball
        position relative to the camera minus the desired one
        ``(0, 0, Z*)``, camera frame.
    error_true : (N, 3) m — the same from simulator truth (true ball, true
        camera pose); evaluation only.
    v_cmd : (N, 3) m/s — commanded platform velocity (after saturation).
    nis : (N,) — normalised innovation squared of the update (NaN if none).
    lost : (N,) bool — no valid measurement at frame k.
    stopped : (N,) bool — the controller had given up coasting and held still.

    Metrics (over samples with ``t >= settle_time``)
    -------------------------------------------------
    tip, tip_true : eq. (23) with the controller-visible / true error and
        estimated / true velocity (see :mod:`evaluation.tip` for units).
    error_rms_m, error_max_m : norm of ``error_vis`` (m).
    error_true_rms_m, error_true_max_m : norm of ``error_true`` (m).
    lost_frames : frames without a valid measurement (whole trial).
    stable : bool — finite, never stopped, true error bounded (see
        :func:`run_trial`).
    """

    t: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray
    ball_est_pos: np.ndarray
    ball_est_vel: np.ndarray
    ball_true_pos: np.ndarray
    ball_true_vel: np.ndarray
    platform_true: np.ndarray
    platform_model: np.ndarray
    ball_cam_meas: np.ndarray
    feature_error: np.ndarray
    error_vis: np.ndarray
    error_true: np.ndarray
    v_cmd: np.ndarray
    nis: np.ndarray
    lost: np.ndarray
    stopped: np.ndarray
    # metrics
    tip: float = float("nan")
    tip_true: float = float("nan")
    error_rms_m: float = float("nan")
    error_max_m: float = float("nan")
    error_true_rms_m: float = float("nan")
    error_true_max_m: float = float("nan")
    lost_frames: int = 0
    stable: bool = False
    settle_time: float = 1.0
    # provenance
    trajectory: str = ""
    seed: int = 0
    params_label: str = ""
    settings: TrackerSettings = field(default_factory=TrackerSettings)
    images: list[KeptImage] = field(default_factory=list)

    def metrics(self) -> dict[str, float | int | bool]:
        """The scalar metrics as a JSON-ready dict."""
        return {
            "tip": self.tip,
            "tip_true": self.tip_true,
            "error_rms_m": self.error_rms_m,
            "error_max_m": self.error_max_m,
            "error_true_rms_m": self.error_true_rms_m,
            "error_true_max_m": self.error_true_max_m,
            "lost_frames": int(self.lost_frames),
            "stable": bool(self.stable),
        }


def run_trial(
    robot: DeltaParams,
    params: DeltaParams,
    trajectory: object,
    *,
    seed: int = 0,
    duration: float = 10.0,
    settings: TrackerSettings | None = None,
    settle_time: float = 1.0,
    keep_images_every: int = 0,
    params_label: str = "",
) -> TrialResult:
    """Run one tracking trial on the simulator.

    Parameters
    ----------
    robot : DeltaParams
        The as-built robot (the simulator's truth).
    params : DeltaParams
        The parameter set the controller is given (nominal, calibrated, or
        ``robot`` itself as an oracle).
    trajectory : str or path or trajectory object
        A built-in trajectory name, a CSV file (``t,x,y,z``), or a ``sim``
        trajectory object.
    seed : int
        Seeds the simulator's noise (the controller is deterministic).
    duration : float
        Simulated time (s).
    settings : TrackerSettings, optional
        Controller gains and filter settings (default: the tuned operating point).
    settle_time : float
        Initial transient (s) excluded from the metrics.
    keep_images_every : int
        Keep every n-th camera image in ``TrialResult.images`` (0: none).
    params_label : str
        A name for ``params`` in reports ("nominal", "calibrated", "as-built").
    """
    raise NotImplementedError("run_trial wiring lands with sim/world.py")
