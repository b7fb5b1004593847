"""Fault injection (sim/faults.py): the SPEC grammar and each kind's visible effect."""

from __future__ import annotations

import numpy as np
import pytest

from delta.camera import CAMERA_PERIOD
from sim.faults import FaultSpecError, parse_faults
from sim.world import World, WorldConfig


def test_parse_examples_of_the_issue():
    f = parse_faults("burst:t=3.0,n=12;occlude:t=4,dur=0.3,frac=0.6;latency:+1@t=5;"
                     "saturate:leg=1,torque=0.5@t=8,dur=0.5;jitter:std=1ms;glitch:leg=2,t=7,rad=0.01;"
                     "light:step=-40@t=6;drop:p=0.05;distractor:t=2,dur=0.3")
    assert [x.kind for x in f] == ["burst", "occlude", "latency", "saturate", "jitter", "glitch",
                                   "light", "drop", "distractor"]
    assert f[0]["n"] == 12 and f[0].start == 3.0
    assert f[1]["frac"] == 0.6 and f[1].end() == pytest.approx(4.3)
    assert f[2]["periods"] == 1 and f[2].start == 5.0
    assert f[3]["leg"] == 0  # legs 1..3 in the SPEC, 0-based inside
    assert f[4]["std"] == pytest.approx(1e-3) and f[4]["honest"] is True
    assert f[5]["leg"] == 1 and f[5]["rad"] == 0.01


@pytest.mark.parametrize("spec, match", [
    ("", "empty fault SPEC"),
    ("bogus:x=1", "unknown fault kind 'bogus'; valid kinds and keys: drop"),
    ("burst:t=3,m=1", "fault 'burst' has no key 'm'; keys of burst: t, n"),
    ("burst:t=3", "fault 'burst' needs n="),
    ("burst:t=3,n=1.5", "must be an integer"),
    ("glitch:leg=4,t=1,rad=0.1", "legs are 1, 2, 3"),
    ("occlude:t=1,dur=0.1,frac=1.5", "outside"),
    ("jitter:std=abc", "not a number"),
    ("jitter:std=1ms,honest=maybe", "not true or false"),
    ("burst:t=3,t=4,n=1", "given twice"),
    ("drop:p=0.1,t=1kg", "not a number"),
])
def test_bad_specs(spec, match):
    with pytest.raises(FaultSpecError, match=match):
        parse_faults(spec)


def _world(spec, **kw):
    return World(WorldConfig(), seed=0, faults=spec, **kw)


def test_burst_drop_and_latency_show_in_frame_indices_and_time():
    with _world("burst:t=0.05,n=3;latency:+1@t=0.1") as w:
        got = []
        for _ in range(12):
            f = w.robot.next_frame()
            got.append((f.index, round(f.t / CAMERA_PERIOD), round(w.t / CAMERA_PERIOD)))
    idx = [g[0] for g in got]
    assert idx[:5] == [1, 2, 3, 4, 5] and idx[5] == 9  # frames 6, 7, 8 (from t = 0.05 s) lost
    late = [g for g in got if g[2] > g[1]]
    assert late == [(12, 12, 13)]  # frame 12 (t = 0.1 s) arrives one period late ...
    assert (13, 13, 13) in got  # ... and the next one on time
    with _world("drop:p=0.5") as w:
        idx = [w.robot.next_frame().index for _ in range(40)]
    assert max(idx) > 60 and len(set(np.diff(idx))) > 1


def _ball_pixels(image):
    return int((image > 130).sum())  # backdrop 60, ball 200: the middle


def test_occluder_covers_the_requested_fraction_and_goes_away():
    with _world(None) as w:
        frames = [w.robot.next_frame().image for _ in range(3)]
        clear = _ball_pixels(frames[0])
    with _world("occlude:t=0,dur=0.02,frac=0.6") as w:
        occluded = _ball_pixels(w.robot.next_frame().image)
        w.robot.next_frame()
        later = _ball_pixels(w.robot.next_frame().image)  # t = 0.025 s: the plate is gone
    # 60 % of the disc hidden: the plate's edge is exact for the undistorted
    # disc; the 1-2 px blurred rim and the distortion make it ~1 % off.
    assert occluded / clear == pytest.approx(0.4, abs=0.03)
    assert later == _ball_pixels(frames[2])


def test_light_step_and_distractor_are_in_the_image():
    with _world(None) as w:
        a = w.robot.next_frame().image.astype(float)
    with _world("light:step=-40@t=0") as w:
        b = w.robot.next_frame().image.astype(float)
    assert np.mean(a - b) == pytest.approx(40, abs=0.5)
    with _world("distractor:t=0.1,dur=0.4,sep=0.05") as w:
        before = w.robot.next_frame().image  # t < 0.1 s: the second ball is hidden
        for _ in range(35):
            mid = w.robot.next_frame().image  # t = 0.3 s: right beside the ball
    # Two balls of the same size at nearly the same depth: twice the pixels.
    assert _ball_pixels(mid) / _ball_pixels(before) == pytest.approx(2.0, rel=0.05)


def test_glitch_is_one_wrong_reading_and_jitter_moves_the_stamp():
    with _world(None) as w:
        q0 = [w.robot.next_frame().q.copy() for _ in range(4)]
    with _world("glitch:leg=2,t=0.02,rad=0.01") as w:
        q1 = [w.robot.next_frame().q.copy() for _ in range(4)]
    d = np.array(q1) - np.array(q0)
    assert np.allclose(d[[0, 1, 3]], 0) and d[2] == pytest.approx([0, 0.01, 0])
    with _world("jitter:std=1ms") as w:
        ts = np.array([w.robot.next_frame().t for _ in range(50)])
    dev = ts - CAMERA_PERIOD * np.arange(1, 51)
    assert 0.5e-3 < dev.std() < 1.5e-3  # 50 draws of a 1 ms std: within +-50 %
    with _world("jitter:std=1ms,honest=false") as w:
        ts = np.array([w.robot.next_frame().t for _ in range(5)])
    assert np.allclose(ts, CAMERA_PERIOD * np.arange(1, 6))


def test_weak_motor_scales_the_torque_limit():
    with _world("saturate:leg=1,torque=0.5@t=0.02,dur=0.05") as w:
        base = list(w.mechanism.drive_arguments()[3])
        assert w.faults.motor_forces(0.01, base) == base
        assert w.faults.motor_forces(0.03, base) == [0.5 * base[0], base[1], base[2]]
        assert w.faults.motor_forces(0.08, base) == base


def test_faultless_world_is_unchanged():
    with _world(None) as a, _world("light:step=0@t=100") as b:
        for _ in range(3):
            fa, fb = a.robot.next_frame(), b.robot.next_frame()
            # The injector's frame path computes the stamp its own way (k T): equal to an ulp. The image
            # and the reading come from the same render and resolver calls on the same inputs and
            # generators, so they are compared exactly.
            assert fa.t == pytest.approx(fb.t, rel=4 * np.finfo(float).eps)
            assert np.array_equal(fa.image, fb.image) and np.array_equal(fa.q, fb.q)
