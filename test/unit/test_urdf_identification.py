"""
Identification of a URDF chain: base parameters, friction, the written URDF, the excitation.

The references are independent of the regressor: Pinocchio's RNEA through UrdfChainModel's
own O(n) recursion, a MuJoCo simulation of the arm (its own URDF parser) with friction and
a payload the model does not know, and the closed loop of closed_loop_study.
"""

import numpy as np
import pinocchio as pin
import pytest

from twolink_dynamics.analysis.excitation import check_within, sample
from twolink_dynamics.analysis.urdf_identification import (base_parameter_set, fit_urdf,
                                                           identified_urdf, predicted_torques,
                                                           random_states, regressor)
from twolink_dynamics.model.urdf_audit import audit_urdf
from twolink_dynamics.model.urdf_model import UrdfChainModel
from twolink_dynamics.sim.identification_experiment import (
    CLOSED_LOOP_MOTION, closed_loop_rms, COULOMB, excitation, generic_arm_text,
    identify_recording, messy_bag, MIN_SPEED, one_period, PAYLOAD_LINK, PAYLOAD_MASS,
    PAYLOAD_OFFSET, SENSOR_NOISE, SIGNIFICANT_SHARE, simulate_excitation, true_parameters,
    VISCOUS,
)
from twolink_dynamics.tools import closed_loop_study, compare_measured
from urdf_references import robot_path


@pytest.fixture(scope='module')
def arm():
    text = generic_arm_text()
    model = UrdfChainModel.from_urdf_string(text)
    return text, model, base_parameter_set(model)


def test_base_parameters_of_the_ur5_reproduce_its_torques():
    model = UrdfChainModel.from_urdf_file(robot_path('ur_description/urdf/ur5_robot.urdf'))
    base = base_parameter_set(model)
    assert len(base.names) == 36           # the UR5's 36 base parameters (60 standard)
    assert 'Izz[shoulder_link]' in base.names and 'm[shoulder_link]' in base.unidentifiable
    q, qd, qdd = random_states(model, 40, seed=11)
    y = regressor(model, q, qd, qdd)
    total = model.split(q, qd, qdd).total
    np.testing.assert_allclose(y @ base.theta_nominal, total, atol=1e-10)
    np.testing.assert_allclose(y[..., base.independent] @ base.nominal, total, atol=1e-10)
    assert base.combination_text(0).startswith('Izz[shoulder_link] + ')


def test_exact_torques_give_back_every_parameter_and_the_urdf_reproduces_them(arm, tmp_path):
    text, model, base = arm
    found = excitation(model, base)
    assert found.condition_number < 100.0
    assert check_within(found.trajectory, model) == []
    t, q, qd, qdd = sample(found.trajectory, 200.0)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)     # starts and ends at rest
    theta = true_parameters(model, base)
    truth = base.combination @ theta
    tau = regressor(model, q, qd, qdd) @ theta + VISCOUS * qd + COULOMB * np.sign(qd)
    result = fit_urdf(model, base, q, qd, qdd, tau)
    np.testing.assert_allclose(result.base_vector(), truth, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(result.friction('fv'), VISCOUS, rtol=1e-8)
    np.testing.assert_allclose(result.friction('fc'), COULOMB, rtol=1e-8)
    assert result.not_excited == ()

    written = identified_urdf(text, model, result)
    assert audit_urdf(written).ok
    identified = UrdfChainModel.from_urdf_string(written)
    states = random_states(model, 50, seed=2)
    np.testing.assert_allclose(identified.split(*states).total,
                               predicted_torques(model, result, *states, friction=False),
                               atol=1e-9)
    parsed = pin.buildModelFromXML(written)      # friction in <dynamics damping friction>
    np.testing.assert_allclose(parsed.damping, VISCOUS, rtol=1e-8)
    np.testing.assert_allclose(parsed.friction, COULOMB, rtol=1e-8)


def test_a_joint_at_rest_leaves_its_parameters_unexcited(arm):
    text, model, base = arm
    t, q, qd, qdd = sample(excitation(model, base).trajectory, 100.0)
    q[:, 0], qd[:, 0], qdd[:, 0] = 0.3, 0.0, 0.0
    tau = regressor(model, q, qd, qdd) @ base.theta_nominal
    result = fit_urdf(model, base, q, qd, qdd, tau)
    assert {'Izz[shoulder_link]', 'fv_shoulder_pan_joint',
            'fc_shoulder_pan_joint'} <= set(result.not_excited)
    written = UrdfChainModel.from_urdf_string(identified_urdf(text, model, result))
    states = random_states(model, 20, seed=3)
    np.testing.assert_allclose(written.split(*states).total, model.split(*states).total,
                               atol=1e-9)


@pytest.fixture(scope='module')
def recording(arm):
    return simulate_excitation(arm[0], periods=3)       # the 10 s excitation, three times


@pytest.mark.parametrize('noise, window, tolerance', [(None, 41, 1e-3),
                                                      (SENSOR_NOISE, 101, 0.02)])
def test_simulated_recording_gives_back_the_base_parameters_and_friction(
        noise, window, tolerance, arm, recording, tmp_path):
    """30 s at 1 kHz: within 0.1 % without sensor noise, within 2 % with it (issue 12)."""
    text, model, base = arm
    fitted = identify_recording(str(tmp_path / 'ur5'), model, base, recording, noise, window)
    result, errors = fitted.result, fitted.relative_errors
    significant = fitted.shares >= SIGNIFICANT_SHARE
    assert significant.sum() == 10
    named = dict(zip(np.array(base.names)[significant], errors[significant]))
    assert errors[significant].max() < tolerance, named
    np.testing.assert_allclose(result.friction('fv'), VISCOUS, rtol=tolerance)
    np.testing.assert_allclose(result.friction('fc'), COULOMB, rtol=tolerance)
    if noise is None:
        # Shoulder and elbow carry the payload: the fit removes >95 % of the nominal residual
        # (what is left sits where the joints are slower than MIN_SPEED).
        assert np.all(result.rms_residual_after[1:3] < 0.05 * result.rms_residual_before[1:3])


def test_compare_measured_identifies_a_messy_recording_and_the_urdf_tracks_better(
        arm, recording, tmp_path, capsys):
    text, model, base = arm
    nominal = tmp_path / 'arm.urdf'
    nominal.write_text(text)
    bag = str(tmp_path / 'messy')
    messy_bag(bag, one_period(recording), model, np.random.default_rng(5))
    out = tmp_path / 'identified.urdf'
    report = tmp_path / 'identification.md'
    assert compare_measured.main([bag, '--robot-description', str(nominal), '--window', '61',
                                  '--polyorder', '4', '--min-speed', str(MIN_SPEED),
                                  '--identify', str(out), '--report', str(report)]) == 0
    printed = capsys.readouterr().out
    assert 'non-uniform' in printed and 'gripper_joint' in printed
    assert 'derivatives of the positions' in printed and 'condition number' in printed
    assert report.read_text().startswith('# Identification results')
    identified = UrdfChainModel.from_urdf_file(str(out))
    assert audit_urdf(str(out)).ok

    # The feedforward of the identified URDF against the nominal one, on the arm with the
    # payload and friction, with closed_loop_study's controller and a bang-bang motion.
    errors = closed_loop_rms(text, model, identified)
    assert np.sqrt(np.sum(errors['identified'] ** 2)) < np.sqrt(np.sum(errors['nominal'] ** 2))
    assert np.all(errors['identified'][1:3] < 0.6 * errors['nominal'][1:3])   # the payload

    # The same through closed_loop_study --feedforward-description (its plant: MuJoCo's own
    # joint friction), the identified URDF's feedforward against the nominal one.
    motion = CLOSED_LOOP_MOTION
    inertia = np.diag(model.mass_matrix(motion.start))
    words = ['--robot-description', str(nominal), '--feedforward-description', str(out),
             '--start', *map(str, motion.start), '--goal', *map(str, motion.goal),
             '--duration', str(motion.duration), '--kp', *map(str, 100.0 * inertia),
             '--kd', *map(str, 20.0 * inertia), '--viscous', *map(str, VISCOUS),
             '--coulomb', *map(str, COULOMB), '--payload-mass', str(PAYLOAD_MASS),
             '--payload-link', PAYLOAD_LINK, '--payload-offset', *map(str, PAYLOAD_OFFSET)]
    assert closed_loop_study.main(words) == 0
    printed = capsys.readouterr().out
    compared = printed[printed.index('The feedforward of identified.urdf'):].splitlines()
    rows = [line.split('|')[2:4] for line in compared if line.startswith('| ')
            and line.split('|')[1].strip() in model.joint_names]
    own, given = np.array(rows, dtype=float).T
    assert len(own) == 6 and np.sum(given ** 2) < np.sum(own ** 2)
    assert np.all(given[1:3] < 0.6 * own[1:3])      # shoulder and elbow carry the payload
