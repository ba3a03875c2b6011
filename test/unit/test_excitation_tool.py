"""excitation_trajectory: the coefficient file, the setpoint bag, and its refusals."""

import numpy as np

from twolink_dynamics.analysis.excitation import FourierTrajectory
from twolink_dynamics.bag.reader import BagReader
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
