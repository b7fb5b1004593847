"""The PyBullet Delta mechanism against the analytic model."""

from __future__ import annotations

import numpy as np
import pytest

from delta import DeltaParams
from delta.kinematics import fk
from sim._pybullet import pb
from sim.check import fast_move, tilt_deg
from sim.errors import MechanismError
from sim.robot import DeltaMechanism, MechanismSpec, configure_physics

DT = (1.0 / 120.0) / 8


@pytest.mark.parametrize("params", [DeltaParams.table1(), DeltaParams.nominal()])
def test_assembly_matches_fk_and_holds_still(client, params):
    configure_physics(client, DT)
    theta = np.deg2rad([20.0, 35.0, 10.0])
    mech = DeltaMechanism(client, params, MechanismSpec(), theta)
    # Assembled exactly: the closure gap is rounding only (< 1 um).
    assert mech.closure_error() < 1e-6
    mech.drive(theta.tolist(), [0.0, 0.0, 0.0])
    for _ in range(240):
        pb.stepSimulation(physicsClientId=client)
    P, R = mech.platform_pose()
    # The simulator's target: physics vs FK at the measured angles <= 0.02 mm static.
    assert np.linalg.norm(P - fk(params, mech.theta() - params.theta0)) < 2e-5
    # Tilt <= 0.01 deg static.
    assert np.degrees(np.arccos(np.clip(R[2, 2], -1, 1))) < 0.01
    # Under gravity the servo holds the arms within 0.1 mrad of the target.
    assert np.max(np.abs(mech.theta() - theta)) < 1e-4


def test_links_are_mapped_to_their_legs(client):
    configure_physics(client, DT)
    params = DeltaParams.table1()
    mech = DeltaMechanism(client, params, MechanismSpec(), np.zeros(3))
    for i, j in enumerate(mech.arm_joints):
        info = pb.getJointInfo(mech.robot, j, physicsClientId=client)
        assert info[2] == pb.JOINT_REVOLUTE
        # PyBullet reports the axis in the link's centre-of-mass frame: rotate it
        # to the world; it must be k_i = u_i x z = (sin phi_i, -cos phi_i, 0).
        state = pb.getLinkState(mech.robot, j, computeForwardKinematics=1, physicsClientId=client)
        R_com = np.array(pb.getMatrixFromQuaternion(state[1])).reshape(3, 3)
        axis = R_com @ np.array(info[13])
        expected = [np.sin(params.phi[i]), -np.cos(params.phi[i]), 0.0]
        np.testing.assert_allclose(axis, expected, atol=1e-12)


def test_bad_spec_is_refused():
    with pytest.raises(MechanismError, match="rod_mass must be positive"):
        MechanismSpec(rod_mass=-1.0)


def test_drives_reach_6_m_per_s_and_58_m_per_s2():

    result = fast_move(DeltaParams.table1())
    # The real robot's figures; the planned profile peaks exactly there,
    # the measured peaks may differ by the servo's ~1 ms lag: 2 % slack.
    assert result["fast_speed_max_mps"] > 0.98 * 6.0
    assert result["fast_accel_max_mps2"] > 0.98 * 58.0
    # Physics stays on the analytic model even at 6 m/s (measured 0.027 mm).
    assert result["fast_fk_error_max_m"] < 1e-4
    # Within the drives' torque limit, with margin: the servo never saturates.
    assert result["fast_torque_max_nm"] < MechanismSpec().max_torque


def test_tilt_measure_is_accurate_near_zero():
    from scipy.spatial.transform import Rotation


    # arccos(trace) would lose everything below ~1e-6 deg; the skew form keeps it.
    for angle in (1e-9, 0.01, 30.0):
        R = Rotation.from_rotvec(np.deg2rad(angle) * np.array([0.6, 0.0, 0.8])).as_matrix()
        assert tilt_deg(R) == pytest.approx(angle, rel=1e-6)
