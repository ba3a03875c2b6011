"""
Identification on recordings of the simulated arm (MuJoCo) with known friction and payload.

The arm tracks an exciting motion with PD + feedforward of the nominal model; the recording
is written as /joint_states (position, velocity, effort) the way ros2 bag record would.
"""

from measured_bags import write_joint_states_bag
import numpy as np
import pytest

from twolink_dynamics.analysis.identification import base_parameters, fit
from twolink_dynamics.analysis.measured import accelerations, load_joint_states
from twolink_dynamics.model.robot_params import load_robot_params, RobotParams
from twolink_dynamics.model.torque_split import torque_split_one
from twolink_dynamics.sim.mujoco_model import SimArm, SimOptions, simulate
from twolink_dynamics.tools import compare_measured

NOMINAL = RobotParams()
PAYLOAD = 0.2
FRICTION = {'fv1': 0.3, 'fv2': 0.2, 'fc1': 0.2, 'fc2': 0.3}
TRUTH = {**base_parameters(RobotParams(payload_mass=PAYLOAD)), **FRICTION}
W = np.array([0.7, 1.3, 2.1])


def reference(t):
    q = np.array([np.sin(W[0] * t) + 0.4 * np.sin(W[2] * t),
                  -0.4 + 0.8 * np.sin(W[1] * t) + 0.3 * np.sin(W[2] * t)])
    qd = np.array([W[0] * np.cos(W[0] * t) + 0.4 * W[2] * np.cos(W[2] * t),
                   0.8 * W[1] * np.cos(W[1] * t) + 0.3 * W[2] * np.cos(W[2] * t)])
    qdd = np.array([-W[0] ** 2 * np.sin(W[0] * t) - 0.4 * W[2] ** 2 * np.sin(W[2] * t),
                    -0.8 * W[1] ** 2 * np.sin(W[1] * t) - 0.3 * W[2] ** 2 * np.sin(W[2] * t)])
    return q, qd, qdd


def record(path, velocity_noise, seconds=15.0):
    """Simulate at 4 kHz, record /joint_states at 1 kHz with measurement noise."""
    options = SimOptions(viscous_friction=(FRICTION['fv1'], FRICTION['fv2']),
                         coulomb_friction=(FRICTION['fc1'], FRICTION['fc2']),
                         extra_payload_mass=PAYLOAD, friction_model='explicit',
                         timestep=0.00025)
    q0, qd0, _ = reference(0.0)
    arm = SimArm(NOMINAL, options, q0=q0, qd0=qd0)

    def control(t, q, qd):
        q_ref, qd_ref, qdd_ref = reference(t)
        feedforward = np.array(torque_split_one(NOMINAL, q_ref, qd_ref, qdd_ref)[-1])
        return feedforward + 40.0 * (q_ref - q) + 8.0 * (qd_ref - qd), feedforward

    result = simulate(arm, seconds, control, lambda t: reference(t)[:2])
    every = slice(None, None, 4)
    rng = np.random.default_rng(7)
    q = result.q[every] + rng.normal(0.0, 0.1 * velocity_noise, result.q[every].shape)
    qd = result.qd[every] + rng.normal(0.0, velocity_noise, result.qd[every].shape)
    write_joint_states_bag(path, result.t[every], q, qd, result.effort[every])


@pytest.mark.parametrize('velocity_noise, tolerance, residual_factor',
                         [(0.0, 1e-3, 0.05), (0.002, 0.02, 0.2)])
def test_fit_recovers_friction_and_payload(velocity_noise, tolerance, residual_factor,
                                           tmp_path, capsys):
    bag = str(tmp_path / 'sim_arm')
    record(bag, velocity_noise)
    data = load_joint_states(bag)
    qd, qdd = accelerations(data, 'savgol', 41, 3)
    result = fit(data.q, qd, qdd, data.effort, prior=NOMINAL, min_speed=0.05)
    for name, value in TRUTH.items():
        assert result.estimates[name] == pytest.approx(value, rel=tolerance), name
    # The identified model cuts the residual: noise-free below 5 % (what is left sits at the
    # velocity reversals); with noise, the noise of the differentiated velocity remains.
    assert np.all(result.rms_residual_after < residual_factor * result.rms_residual_before)

    out = str(tmp_path / 'identified.yaml')
    assert compare_measured.main([bag, '--identify', out]) == 0
    text = capsys.readouterr().out
    assert 'condition number' in text and 'fc2' in text
    identified = load_robot_params(out)
    assert identified.payload_mass == pytest.approx(PAYLOAD, rel=10 * tolerance)
    assert identified.m2 == pytest.approx(NOMINAL.m2, rel=tolerance)
    assert identified.i1 == pytest.approx(NOMINAL.i1, rel=tolerance)
