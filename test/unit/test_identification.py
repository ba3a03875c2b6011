"""
Identification of the base parameters on data with known truth.

The torques come from torque_split with a tip payload (itself checked against Pinocchio)
plus friction, not from the regressor, so the regressor's arrangement is checked too.
"""

import numpy as np
import pytest

from twolink_dynamics.analysis.identification import (base_parameters, fit,
                                                      IdentificationError, identified_robot)
from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split

TRUE = RobotParams(m1=1.0, m2=1.0, d1=1.0, a2=1.0, payload_mass=0.2)
FRICTION = {'fv1': 0.3, 'fv2': 0.2, 'fc1': 0.05, 'fc2': 0.08}


def exciting_motion(n=4000, joint1_moves=True):
    t = np.linspace(0.0, 20.0, n)
    w = np.array([0.7, 1.3, 2.1])
    q1 = (np.sin(w[0] * t) + 0.4 * np.sin(w[2] * t + 0.3)) * joint1_moves
    q2 = -0.5 + 0.8 * np.sin(w[1] * t + 0.5) + 0.3 * np.sin(w[2] * t)
    qd1 = (w[0] * np.cos(w[0] * t) + 0.4 * w[2] * np.cos(w[2] * t + 0.3)) * joint1_moves
    qd2 = 0.8 * w[1] * np.cos(w[1] * t + 0.5) + 0.3 * w[2] * np.cos(w[2] * t)
    qdd1 = (-w[0] ** 2 * np.sin(w[0] * t)
            - 0.4 * w[2] ** 2 * np.sin(w[2] * t + 0.3)) * joint1_moves
    qdd2 = -0.8 * w[1] ** 2 * np.sin(w[1] * t + 0.5) - 0.3 * w[2] ** 2 * np.sin(w[2] * t)
    return (np.stack([q1, q2], -1), np.stack([qd1, qd2], -1), np.stack([qdd1, qdd2], -1))


def measured_torque(q, qd, qdd, rng=None, noise=0.0):
    tau = torque_split(TRUE, q, qd, qdd).total
    tau = tau + np.stack([FRICTION['fv1'] * qd[:, 0] + FRICTION['fc1'] * np.sign(qd[:, 0]),
                          FRICTION['fv2'] * qd[:, 1] + FRICTION['fc2'] * np.sign(qd[:, 1])],
                         -1)
    if noise:
        tau = tau + rng.normal(0.0, noise, tau.shape)
    return tau


def test_exact_data_recovers_every_parameter():
    q, qd, qdd = exciting_motion()
    result = fit(q, qd, qdd, measured_torque(q, qd, qdd), prior=RobotParams())
    truth = {**base_parameters(TRUE), **FRICTION}
    for name, value in truth.items():
        assert result.estimates[name] == pytest.approx(value, rel=1e-9), name
    assert result.not_excited == ()
    assert np.all(result.rms_residual_after < 1e-9)
    assert np.all(result.rms_residual_before > 0.05)   # the nominal model lacks the payload
    robot = identified_robot(RobotParams(), result)
    assert robot.payload_mass == pytest.approx(0.2, rel=1e-9)
    assert robot.m2 == pytest.approx(1.0, rel=1e-9)
    np.testing.assert_allclose(torque_split(robot, q, qd, qdd).total,
                               torque_split(TRUE, q, qd, qdd).total, atol=1e-9)


def test_noisy_data_gives_honest_standard_errors():
    rng = np.random.default_rng(4)
    q, qd, qdd = exciting_motion()
    result = fit(q, qd, qdd, measured_torque(q, qd, qdd, rng, noise=0.02))
    truth = {**base_parameters(TRUE), **FRICTION}
    for name, value in truth.items():
        error = abs(result.estimates[name] - value)
        assert error < 5 * result.std_errors[name], (name, error, result.std_errors[name])
    assert result.condition_number < 1e3


def test_joint_one_at_rest_is_reported_as_not_excited():
    q, qd, qdd = exciting_motion(joint1_moves=False)
    result = fit(q, qd, qdd, measured_torque(q, qd, qdd))
    assert set(result.not_excited) == {'I1', 'fv1', 'fc1'}
    assert 'I1' not in result.estimates
    assert result.estimates['B'] == pytest.approx(base_parameters(TRUE)['B'], rel=1e-9)


def test_bad_shapes_and_too_few_samples():
    q, qd, qdd = exciting_motion(n=3)
    with pytest.raises(IdentificationError, match='samples cannot identify'):
        fit(q, qd, qdd, measured_torque(q, qd, qdd))
    with pytest.raises(IdentificationError, match='must be'):
        fit(q[:, :1], qd, qdd, np.zeros((3, 2)))
