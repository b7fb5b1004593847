"""The tracker's answer to injected faults: events, the distractor and the resolver glitch.

Short closed-loop trials (2.5-3 s, ~1.5 s each) on the simulator with the
as-built oracle, so the estimate can be compared with the truth directly.
"""

from __future__ import annotations

import numpy as np
import pytest

from controller.servo import CartesianLimits
from delta.camera import CAMERA_PERIOD
from delta.kinematics import fk
from delta.params import DeltaParams
from evaluation.experiment import run_trial

ROBOT = DeltaParams.table1()


def _trial(spec, duration=3.0):
    return run_trial(ROBOT, ROBOT, "circle", duration=duration, faults=spec)


def test_no_fault_no_events():
    r = _trial(None, duration=2.0)
    assert r.events == [] and r.injected == []


def test_event_log_of_a_burst_and_an_occlusion():
    r = _trial("burst:t=1.5,n=12;occlude:t=2.0,dur=0.3,frac=0.6")
    kinds = [(e["kind"], e["action"]) for e in r.events]
    assert ("frames_dropped", "coast") in kinds
    drop = next(e for e in r.events if e["kind"] == "frames_dropped")
    assert drop["n"] == 12 and drop["t"] == pytest.approx(1.5 + 12 * CAMERA_PERIOD, abs=1e-9)
    occ = next(e for e in r.events if e["kind"] == "occluded")
    assert occ["action"] == "coast" and occ["t"] == pytest.approx(2.0, abs=CAMERA_PERIOD)
    # 0.3 s of occlusion > max_coast 0.25 s: a safe stop, then the ball is re-acquired.
    assert ("ball_lost", "stop") in kinds and ("reacquired", "resume") in kinds
    assert all(set(e) >= {"t", "kind", "action"} for e in r.events)
    assert not r.failure


def test_distractor_never_takes_the_lock():
    r = _trial("distractor:t=1.5,dur=0.4,sep=0.05")
    assert any(e["kind"] == "ambiguous" for e in r.events)
    # Whenever the controller measures, its estimate is the true ball: the
    # distractor is 50 mm away, a lock on it would put the estimate >= 40 mm
    # off; coasting on the circle over the passage costs < 10 mm.
    measured = ~r.lost & (r.t > 1.0)
    off = np.linalg.norm(r.ball_est_pos - r.ball_true_pos, axis=1)
    assert off[measured].max() < 0.010
    assert off[r.t > 1.0].max() < 0.025


def test_resolver_glitch_is_rejected_and_does_not_jump_the_command():
    r = _trial("glitch:leg=2,t=1.5,rad=0.01", duration=2.5)
    jumps = [e for e in r.events if e["kind"] == "resolver_jump"]
    assert len(jumps) == 1 and jumps[0]["leg"] == 2 and jumps[0]["action"] == "reject"
    lim = CartesianLimits()
    v = r.v_cmd[r.t > 1.0]
    dv = np.linalg.norm(np.diff(v, axis=0), axis=1)
    # Planned velocity: changes at most max_accel * T per period (1e-9: rounding).
    assert dv.max() <= lim.max_accel * CAMERA_PERIOD + 1e-9
    assert np.linalg.norm(v, axis=1).max() <= lim.max_speed + 1e-9
    # The joint reference follows the plan: consecutive references are at
    # most one period of the speed limit apart.
    P_ref = fk(ROBOT, r.q_ref[r.t > 1.0])
    step = np.linalg.norm(np.diff(P_ref, axis=0), axis=1)
    assert step.max() <= lim.max_speed * CAMERA_PERIOD
    assert np.linalg.norm(r.error_true[r.t > 1.0], axis=1).max() < 0.003
