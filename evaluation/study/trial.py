"""One study trial, from its JSON spec to its metrics — what a worker process runs.

A spec is plain JSON (it is hashed, stored and shipped to workers):

``index``        position in the study's trial list
``robot``        label of the as-built robot; ``robot_params`` its parameter set (SI dict)
``controller``   label; ``settings`` the :class:`~controller.tracker.TrackerSettings` overrides
``params_set``   label of what the controller is given; ``params`` the set used for the
                 estimate's camera->robot transform, ``motion_params`` the set used for the
                 joint mapping (the same set but in the split ablation)
``trajectory``   family label; ``motion`` the randomised draw (:class:`~evaluation.study.motions.Motion`)
``motion_index`` which ball motion of the cell (the pairing key of common random numbers)
``seed``         the simulator's noise seed (the same for every set on one motion)
``duration``, ``settle``  s

The metrics keep the TIP sums so that trials pool honestly (a ratio of pooled
sums, :mod:`evaluation.tip`), the headline TIP and its two variants (error from
the raw measurement instead of the estimate; ground truth), and the
first-order mismatch the theory needs (:mod:`evaluation.study.theory`).
"""

from __future__ import annotations

import hashlib
import json
import math
import time

import numpy as np

from controller.tracker import TrackerSettings
from delta.params import DeltaParams
from evaluation.experiment import run_trial
from evaluation.study.motions import Motion
from evaluation.study.theory import mismatch
from evaluation.tip import tip_sums


def spec_hash(spec: dict) -> str:
    """A stable hash of a spec (canonical JSON, sorted keys): the key of ``--resume``."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def tracker_settings(overrides: dict) -> TrackerSettings:
    return TrackerSettings().replace(**overrides)


def run_spec(spec: dict) -> dict:
    """Run one trial spec; returns ``{"index", "hash", "metrics"}`` (JSON-ready)."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    robot = DeltaParams.from_dict(spec["robot_params"])
    params = DeltaParams.from_dict(spec["params"])
    motion_params = DeltaParams.from_dict(spec["motion_params"])
    settings = tracker_settings(spec["settings"])
    trajectory = Motion.from_dict(spec["motion"]).build(spec["duration"])
    result = run_trial(robot, params, trajectory, seed=spec["seed"], duration=spec["duration"],
                       settings=settings, settle_time=spec["settle"], params_label=spec["params_set"],
                       motion_params=motion_params)
    keep = result.t >= result.settle_time
    desired = np.array([0.0, 0.0, settings.distance])
    e_meas = result.ball_cam_meas[keep] - desired
    sums = {"estimate": tip_sums(result.error_vis[keep], result.ball_est_vel[keep]),
            "measurement": tip_sums(e_meas, result.ball_est_vel[keep]),
            "true": tip_sums(result.error_true[keep], result.ball_true_vel[keep])}
    speed = np.linalg.norm(result.ball_true_vel[keep], axis=1)
    metrics = {
        "tip": _ratio(*sums["estimate"]),
        "tip_measurement": _ratio(*sums["measurement"]),
        "tip_true": _ratio(*sums["true"]),
        "sums": {k: list(v) for k, v in sums.items()},
        "error_rms_mm": _finite(result.error_rms_m * 1e3),
        "error_true_rms_mm": _finite(result.error_true_rms_m * 1e3),
        "error_true_max_mm": _finite(result.error_true_max_m * 1e3),
        "lost_frames": int(result.lost_frames),
        "stable": bool(result.stable),
        "failure": result.failure or None,
        "ball_speed_mean_m_s": float(speed.mean()) if speed.size else None,
        "ball_speed_max_m_s": float(speed.max()) if speed.size else None,
        "mismatch": _mismatch(robot, params, motion_params, result.q[keep], result.ball_true_vel[keep]),
        "sim_s": float(len(result.t) * (result.t[1] - result.t[0])) if len(result.t) > 1 else 0.0,
        "wall_s": time.perf_counter() - wall0,
        "cpu_s": time.process_time() - cpu0,
    }
    return {"index": spec["index"], "hash": spec_hash(spec), "metrics": metrics}


def _mismatch(robot: DeltaParams, params: DeltaParams, motion: DeltaParams, q: np.ndarray,
              v: np.ndarray) -> dict:
    """First-order velocity errors along the motion (scoring: reads the as-built truth).

    ``D_e`` (estimate's transform) and ``D_m`` (joint mapping) are
    ``J_true J_set^-1 - I`` at the measured readings; a command through the
    motion set of the velocity estimated through the estimate's set executes
    ``(I + D_m)(I + D_e)^-1 v ~ (I + D_m - D_e) v``: ``net`` is the relative size
    of ``(D_m - D_e) v``, which is zero for a consistent controller.
    """
    if len(q) == 0:
        return {"estimate": None, "motion": None, "net": None}
    D_e, D_m = mismatch(params, robot, q), mismatch(motion, robot, q)
    vsum = float(np.sum(np.linalg.norm(v, axis=1)))

    def eff(D: np.ndarray) -> float | None:
        return float(np.sum(np.linalg.norm(np.einsum("kij,kj->ki", D, v), axis=1)) / vsum) if vsum else None

    return {"estimate": eff(D_e), "motion": eff(D_m), "net": eff(D_m - D_e)}


def _ratio(num: float, den: float) -> float | None:
    return num / den if den > 0 else None


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None
