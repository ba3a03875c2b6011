"""
annotate_trajectory: the YAML of ros2 topic echo in, the same form out, one line on errors.

The input is written from a real trajectory_msgs/JointTrajectory field by field, as
``ros2 topic echo`` prints it (block style, ``---`` after the message); the output is set
back into a real message field by field, as ``ros2 topic pub`` does, so every key must be a
field of the message with a value rclpy accepts.
"""

import subprocess
import sys

from builtin_interfaces.msg import Duration
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
from test_trajectory_annotation import smooth_motion, UR5, ur5_reference
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from twolink_dynamics.model.dynamics_model import PaperArmModel
from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split
from twolink_dynamics.model.trajectory_annotation import annotate, trajectory_arrays
from twolink_dynamics.tools.annotate_trajectory import main
import yaml

ROBOT = RobotParams()


def to_plain(msg):
    """Convert a ROS message to plain values field by field (ros2 topic echo's layout)."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {name: to_plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or hasattr(msg, 'tolist'):
        return [to_plain(v) for v in (msg.tolist() if hasattr(msg, 'tolist') else msg)]
    return msg


def set_fields(msg, values):
    """Set a ROS message from plain values field by field, refusing unknown keys."""
    types = msg.get_fields_and_field_types()
    for name, value in values.items():
        assert name in types, f'{name!r} is not a field of {type(msg).__name__}'
        current = getattr(msg, name)
        if hasattr(current, 'get_fields_and_field_types'):
            set_fields(current, value)
        elif types[name].startswith('sequence<trajectory_msgs/'):
            items = []
            for item in value:
                point = JointTrajectoryPoint()
                set_fields(point, item)
                items.append(point)
            setattr(msg, name, items)
        else:
            setattr(msg, name, value)
    return msg


def echo_text(names, times, q, qd=None, qdd=None, stamp=(0, 0)):
    """Return the YAML ros2 topic echo --once prints for such a JointTrajectory."""
    msg = JointTrajectory(joint_names=list(names))
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = 'base_link'
    for k, t in enumerate(times):
        ns = int(round(t * 1e9))
        point = JointTrajectoryPoint(positions=list(q[k]), time_from_start=Duration(
            sec=ns // 10 ** 9, nanosec=ns % 10 ** 9))
        if qd is not None:
            point.velocities = list(qd[k])
        if qdd is not None:
            point.accelerations = list(qdd[k])
        msg.points.append(point)
    return yaml.dump(to_plain(msg), sort_keys=False, default_flow_style=False) + '---\n'


def run(tmp_path, text, *options):
    source = tmp_path / 'in.yaml'
    source.write_text(text)
    target = tmp_path / 'out.yaml'
    code = main([str(source), '--output', str(target), *options])
    return code, (target.read_text() if target.exists() else None)


def test_round_trip_through_the_message_type(tmp_path, capsys):
    t = np.linspace(0.0, 1.5, 7)
    q, qd, _ = smooth_motion(t)
    q, qd = q[:, ::-1], qd[:, ::-1]
    code, text = run(tmp_path, echo_text(['joint2', 'joint1'], t, q, qd, stamp=(5, 7)))
    assert code == 0, capsys.readouterr().err
    report = capsys.readouterr().out
    assert '7 points (7 in)' in report and 'at most joint2' in report
    msg = set_fields(JointTrajectory(), yaml.safe_load(text))
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (5, 7)
    assert msg.header.frame_id == 'base_link' and list(msg.joint_names) == ['joint2', 'joint1']
    expected = annotate(trajectory_arrays(['joint2', 'joint1'], np.round(t * 1e9), q.tolist(),
                                          qd.tolist(), [[]] * 7, ('joint1', 'joint2')),
                        PaperArmModel(ROBOT))
    got = {f: np.array([list(getattr(p, f)) for p in msg.points])
           for f in ('positions', 'velocities', 'accelerations', 'effort')}
    assert_array_equal(got['positions'], q)
    assert_array_equal(got['accelerations'], expected.accelerations)
    assert_array_equal(got['effort'], expected.parts['total'])
    # Independent: the closed form at each point's own q, qd, qdd (the motion does not rest).
    reference = torque_split(ROBOT, q[:, ::-1], qd[:, ::-1], got['accelerations'][:, ::-1])
    assert_allclose(got['effort'], reference.total[:, ::-1], rtol=0, atol=1e-12)
    # The output is itself a valid input, and annotating it again changes nothing.
    again = tmp_path / 'again.yaml'
    assert main([str(tmp_path / 'out.yaml'), '--output', str(again)]) == 0
    assert again.read_text() == text


def test_resample_and_a_urdf_arm(tmp_path, capsys):
    names = ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
             'wrist_2_joint', 'wrist_3_joint']
    t = np.linspace(0.0, 1.0, 5)
    q, qd, qdd = smooth_motion(t, n=6, seed=2)
    code, text = run(tmp_path, echo_text(names, t, q, qd, qdd), '--robot-description', UR5,
                     '--resample-period', '0.1')
    assert code == 0, capsys.readouterr().err
    msg = set_fields(JointTrajectory(), yaml.safe_load(text))
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
    assert_allclose(times, np.arange(11) * 0.1, rtol=0, atol=1e-9)
    got = {f: np.array([list(getattr(p, f)) for p in msg.points])
           for f in ('positions', 'velocities', 'accelerations', 'effort')}
    total = ur5_reference(names, got['positions'], got['velocities'], got['accelerations'])[0]
    assert_allclose(got['effort'], total, rtol=0, atol=1e-9)


def test_stdout_gets_the_yaml_and_stderr_the_report(tmp_path):
    t = np.linspace(0.0, 1.0, 3)
    source = tmp_path / 'in.yaml'
    source.write_text(echo_text(['joint1', 'joint2'], t, *smooth_motion(t)[:2]))
    result = subprocess.run([sys.executable, '-m', 'twolink_dynamics.tools.annotate_trajectory',
                             str(source)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert len(yaml.safe_load(result.stdout)['points']) == 3
    assert 'linear effort between the points' in result.stderr


GOOD = echo_text(['joint1', 'joint2'], [0.0, 1.0], [[0.0, 0.0], [0.1, 0.2]])
BROKEN = {
    'not-yaml': ('points: [unclosed', 'not YAML'),
    'two-messages': (GOOD + GOOD, 'found 2 YAML documents'),
    'no-points': ('joint_names: [joint1, joint2]\n', 'needs joint_names and points'),
    'unknown-key': (GOOD.replace('joint_names:', 'joint_name:\n- a\njoint_names:'),
                    "unknown key(s) ['joint_name']"),
    'text-position': (GOOD.replace('- 0.1', '- abc'), 'points[1].positions must be a list'),
    'nanosec': (GOOD.replace('nanosec: 0', 'nanosec: 2000000000'), 'nanosec must be'),
    'truncated': (GOOD.replace('- positions:', "- '...'\n- positions:", 1),
                  'ros2 topic echo truncated'),
    'nan': (GOOD.replace('- 0.1', '- .nan'), '[non_finite]'),
    'unknown-joint': (GOOD.replace('- joint2', '- elbow'), '[unknown_joint]'),
    'backwards': (GOOD.replace('sec: 1', 'sec: 0'), '[non_increasing_time]'),
}


@pytest.mark.parametrize('name', list(BROKEN))
def test_a_broken_file_is_one_line_and_exit_2(name, tmp_path, capsys):
    text, named = BROKEN[name]
    code, output = run(tmp_path, text)
    err = capsys.readouterr().err
    assert code == 2 and output is None
    assert named in err and len(err.strip().splitlines()) == 1, err


def test_no_traceback_from_the_command_line(tmp_path):
    for args in (['/no/such/file.yaml'], [str(tmp_path), '--resample-period', 'x'],
                 ['-', '--robot-description', '/no/such.urdf']):
        result = subprocess.run(
            [sys.executable, '-m', 'twolink_dynamics.tools.annotate_trajectory', *args],
            input=GOOD, capture_output=True, text=True, timeout=120)
        assert result.returncode == 2, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1 and 'Traceback' not in \
            result.stderr, result.stderr


def test_max_effort_error_exits_1(tmp_path, capsys):
    t = np.linspace(0.0, 1.0, 3)
    code, output = run(tmp_path, echo_text(['joint1', 'joint2'], t, *smooth_motion(t)),
                       '--max-effort-error', '1e-9')
    assert code == 1 and output is None
    assert '[effort_error_bound]' in capsys.readouterr().err
