"""excitation_trajectory: the coefficient file, the setpoint bag, and its refusals."""

import numpy as np
import pytest

from twolink_dynamics.analysis.excitation import FourierTrajectory
from twolink_dynamics.bag.reader import BagReader
from twolink_dynamics.model.fourier_trajectory import load_fourier_trajectory, PlayedExcitation
from twolink_dynamics.model.urdf_model import UrdfChainModel
from twolink_dynamics.tools.excitation_trajectory import main
from urdf_references import robot_path
import yaml

UR5 = robot_path('ur_description/urdf/ur5_robot.urdf')


def test_writes_a_trajectory_within_the_limits_and_a_playable_bag(tmp_path, capsys):
    out, bag = str(tmp_path / 'excitation.yaml'), str(tmp_path / 'setpoints')
    assert main(['--robot-description', UR5, '--output', out, '--bag', bag, '--rate', '50',
                 '--evaluations', '0', '--velocity-fraction', '0.4']) == 0
    assert 'condition number' in capsys.readouterr().out
    with open(out, encoding='utf-8') as stream:
        trajectory = FourierTrajectory.from_dict(yaml.safe_load(stream))
    model = UrdfChainModel.from_urdf_file(UR5)
    with BagReader(bag) as reader:
        states = [m.msg for m in reader.messages(['joint_setpoints'])]
        points = [m.msg.points[0] for m in reader.messages(['joint_setpoint_trajectory'])]
    assert len(states) == len(points) == 501                    # 10 s at 50 Hz, both ends
    q = np.array([s.position for s in states])
    qd = np.array([s.velocity for s in states])
    q_ref, qd_ref, qdd_ref = trajectory.evaluate(np.arange(501) / 50.0)
    np.testing.assert_allclose(q, q_ref, atol=1e-12)
    np.testing.assert_allclose([p.accelerations for p in points], qdd_ref, atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    assert np.all(np.abs(qd) <= 0.4 * np.array(model.velocity_limits) * (1 + 1e-6))
    lower, upper = np.array(model.position_limits).T
    assert np.all((q >= lower) & (q <= upper))


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    out = str(tmp_path / 'x.yaml')
    for bad in (['--robot-description', str(tmp_path / 'missing.urdf'), '--output', out],
                ['--robot-description', UR5, '--output', out, '--center', '0'],
                ['--robot-description', UR5, '--output', out, '--velocity-fraction', '2']):
        assert main(bad) == 2
        err = capsys.readouterr().err
        assert err.startswith('excitation_trajectory: ') and 'Traceback' not in err


def test_the_played_excitation_is_the_series_then_rest_at_its_end(tmp_path):
    out = str(tmp_path / 'excitation.yaml')
    assert main(['--robot-description', UR5, '--output', out, '--evaluations', '0',
                 '--period', '4']) == 0
    trajectory = load_fourier_trajectory(out)
    played = PlayedExcitation(trajectory, periods=3)
    assert played.duration == 12.0
    t = np.linspace(0.0, 12.0, 1201)
    for mine, reference in zip(played.evaluate(t), trajectory.evaluate(t)):
        np.testing.assert_allclose(mine, reference, rtol=0, atol=1e-12)
    q, qd, qdd = played.evaluate([12.0, 12.5, 100.0])
    np.testing.assert_allclose(q, [played.goal] * 3, atol=1e-12)
    assert np.all(qd == 0.0) and np.all(qdd == 0.0)
    np.testing.assert_allclose(played.start, played.goal, atol=1e-9)    # periodic, at rest
    # Numerical derivatives of q agree with the series' exact ones.
    h = 1e-5
    q_plus, q_minus = played.evaluate([1.3 + h])[0], played.evaluate([1.3 - h])[0]
    np.testing.assert_allclose((q_plus - q_minus) / (2 * h), played.evaluate([1.3])[1],
                               rtol=1e-6, atol=1e-8)


def test_a_broken_excitation_file_is_one_clear_error(tmp_path):
    cases = {'missing.yaml': None, 'not_yaml.yaml': 'a: [', 'list.yaml': '- 1\n- 2\n',
             'short.yaml': 'joint_names: [a, b]\nperiod: 1.0\nq0: [0.0]\na: [[0.0]]\n'
                           'b: [[0.0]]\n',
             'nan.yaml': 'joint_names: [a]\nperiod: 1.0\nq0: [.nan]\na: [[0.0, 0.0]]\n'
                         'b: [[0.0, 0.0]]\n',
             'period.yaml': 'joint_names: [a]\nperiod: 0.0\nq0: [0.0]\na: [[0.0, 0.0]]\n'
                            'b: [[0.0, 0.0]]\n'}
    for name, text in cases.items():
        path = tmp_path / name
        if text is not None:
            path.write_text(text)
        with pytest.raises(ValueError) as error:
            load_fourier_trajectory(str(path))
        assert '\n' not in str(error.value) and str(path) in str(error.value), name
