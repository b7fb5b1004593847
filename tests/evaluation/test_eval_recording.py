"""The Rerun recording: written through an injected stream and read back."""

import numpy as np
import rerun as rr

from delta import DeltaParams
from delta.camera import Camera, CameraMount
from delta.kinematics import fk
from evaluation.experiment import KeptImage, TrialResult
from evaluation.recording import blueprint, entity_paths, log_trials


def synthetic_result(n=240):
    t = np.arange(n) / 120
    robot = DeltaParams.table1()
    q = np.c_[0.1 * np.sin(t), 0.1 * np.cos(t), 0.05 * np.sin(2 * t)]
    P = fk(robot, q)
    z = np.zeros((n, 3))
    return TrialResult(
        t=t, t_world=t, q=q, q_ref=q, ball_est_pos=P + [0, 0, 0.56], ball_est_vel=z + 0.3,
        ball_true_pos=P + [0, 0, 0.56],
        ball_true_vel=z + 0.3, platform_true=P, platform_model=P, ball_cam_meas=z + [0, 0, 0.5],
        feature_error=z, error_vis=z + 0.002, error_true=z + 0.003, v_cmd=z, nis=np.ones(n),
        lost=np.zeros(n, bool), stopped=np.zeros(n, bool), saturated=np.zeros(n, bool),
        windows=np.tile([100, 120, 96, 96], (n, 1)),
        images=[KeptImage(k, t[k], np.full((96, 96), 80, np.uint8), (100, 120, 96, 96))
                for k in range(0, n, 60)],
    )


def test_recording_holds_robot_ball_camera_and_error_series(tmp_path):
    path = tmp_path / "trial.rrd"
    rec = rr.RecordingStream("robotenis-test", recording_id="test")
    rec.save(str(path), default_blueprint=blueprint())
    results = {label: synthetic_result() for label in ("nominal", "calibrated", "as_built")}
    log_trials(rec, results, robot=DeltaParams.table1(), camera=Camera.default(), mount=CameraMount())
    rec.disconnect()  # writes the footer
    paths = set(entity_paths(path))
    assert {"/world/robot/legs", "/world/robot/platform", "/world/ball/true", "/world/robot/camera",
            "/world/robot/camera/image"} <= paths
    assert {f"/errors/{label}" for label in results} <= paths
    assert {f"/tip/{label}" for label in results} <= paths


def test_fault_events_are_marked_on_the_timeline(tmp_path):
    path = tmp_path / "faults.rrd"
    rec = rr.RecordingStream("robotenis-test", recording_id="faults")
    rec.save(str(path))
    result = synthetic_result()
    result.injected = [{"t": 1.0, "kind": "burst", "what": "12 frames lost from frame 120"}]
    result.events = [{"t": 1.1, "kind": "frames_dropped", "action": "coast", "n": 12}]
    log_trials(rec, {"as_built": result}, robot=DeltaParams.table1(), camera=Camera.default(),
               mount=CameraMount())
    rec.disconnect()
    paths = set(entity_paths(path))
    assert {"/events/as_built/injected", "/events/as_built/controller"} <= paths
