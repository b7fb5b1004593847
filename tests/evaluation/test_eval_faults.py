"""The fault battery's scoring (evaluation/faults.py) on one short trial, and its config checks."""

import pytest

from delta import DeltaParams
from evaluation.experiment import run_trial
from evaluation.faults import FaultsConfig, FaultsConfigError, markdown, score_trial


def test_score_of_a_burst_from_the_truth():
    robot = DeltaParams.table1()
    spec = "burst:t=1.2,n=12"
    r = run_trial(robot, robot, "circle", duration=2.2, faults=spec)
    row = score_trial(r, spec, "burst 12", robot)
    assert row["violations"] == [] and row["failure"] is None
    assert row["stops"] == 0 and row["ball_lost"] is False
    assert row["error_during_max_m"] is None  # no frame arrives during a burst
    assert 0 < row["recovery_s"] < 0.5
    assert row["peak_speed_m_s"] < 6 and row["peak_accel_m_s2"] < 58
    text = markdown({"battery": [row], "burst_sweep": [], "violations": 0, "failures": 0})
    assert "| burst 12 | circle |" in text


@pytest.mark.parametrize("kw, match", [
    ({"trajectories": ("spiral",)}, "built-in"),
    ({"duration": 2.0}, "duration must be 4-60 s"),
    ({"workers": 0}, "workers"),
])
def test_bad_config(kw, match):
    with pytest.raises(FaultsConfigError, match=match):
        FaultsConfig(**kw)
