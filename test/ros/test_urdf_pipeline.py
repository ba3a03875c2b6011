"""
URDF arms through the ROS graph: trajectory_node and dynamics_node as processes.

The reference is the URDF model itself (checked against Pinocchio and MuJoCo in
test_model_urdf): every sample of every part the node publishes must equal the model on the
setpoint it received.
"""

import os

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState
from stamped_messages import stamp_ns
from std_msgs.msg import String
from twolink_dynamics.config_paths import case_file, robot_file
from twolink_dynamics.model.dynamics_model import PaperArmModel
from twolink_dynamics.model.fourier_trajectory import load_fourier_trajectory, PlayedExcitation
from twolink_dynamics.model.robot_params import load_robot_params
from twolink_dynamics.model.torque_split import PARTS
from twolink_dynamics.model.urdf_model import UrdfChainModel
from twolink_dynamics.nodes.dynamics_node import PART_TOPICS
from twolink_dynamics.ros.collector import Collector
from twolink_dynamics.ros.robot_model import ROBOT_DESCRIPTION_QOS
from twolink_dynamics.tools import excitation_trajectory
from urdf_references import robot_path

UR5 = robot_path('ur_description/urdf/ur5_robot.urdf')
UR5_MOTION = ('-p', 'joint_names:=[shoulder_pan_joint, shoulder_lift_joint, elbow_joint, '
              'wrist_1_joint, wrist_2_joint, wrist_3_joint]',
              '-p', 'start_positions:=[0.0, -1.2, 1.0, -0.5, 0.3, 0.0]',
              '-p', 'goal_positions:=[1.0, -0.4, 1.8, 0.5, -0.6, 1.5]',
              '-p', 'duration:=1.5', '-p', 'rate:=100.0')


def run_motion(graph, dynamics_args, trajectory_args, expected=None):
    """Run one motion through the two node processes; return the collector."""
    topics = {topic: JointState for topic in PART_TOPICS.values()}
    topics.update({'joint_setpoints': JointState, '/diagnostics': DiagnosticArray})
    collector = graph.add(Collector, topics)
    dynamics = graph.start('dynamics_node', '-p', 'wait_for_part_subscribers:=1',
                           '-p', 'diagnostics_period:=0.2', *dynamics_args)
    assert graph.spin_until(lambda: collector.publishers_matched(list(PART_TOPICS.values())),
                            60), dynamics.output()
    trajectory = graph.start('trajectory_node', '-p', 'wait_for_subscribers:=2',
                             *trajectory_args)
    assert graph.spin_until(lambda: trajectory.poll() is not None, 60), trajectory.output()
    assert trajectory.poll() == 0, trajectory.output()
    count = len(collector.messages['joint_setpoints'])
    assert graph.spin_until(lambda: all(collector.count(t) >= count
                                        for t in PART_TOPICS.values()), 20)
    graph.spin_for(0.3)
    assert expected is None or count == expected
    return collector, dynamics


def check_every_part(collector, model):
    """Every published part equals the model on the setpoint, qdd by backward difference."""
    setpoints = collector.messages['joint_setpoints']
    assert len(setpoints) > 10
    for topic in PART_TOPICS.values():
        assert [stamp_ns(m) for m in collector.messages[topic]] == [
            stamp_ns(m) for m in setpoints]
    q = np.array([m.position for m in setpoints])
    qd = np.array([m.velocity for m in setpoints])
    dt = np.diff([stamp_ns(m) for m in setpoints]) * 1e-9      # as the node: from integer ns
    qdd = np.zeros_like(qd)
    qdd[1:] = np.diff(qd, axis=0) / dt[:, None]
    expected = model.split(q, qd, qdd)
    for part in PARTS:
        got = np.array([m.effort for m in collector.messages[PART_TOPICS[part]]])
        assert list(collector.messages[PART_TOPICS[part]][0].name) == list(model.joint_names)
        np.testing.assert_allclose(got, getattr(expected, part), rtol=0, atol=1e-9,
                                   err_msg=part)
    return expected


@pytest.mark.ros
def test_ur5_every_sample_of_every_part_equals_the_model(ros_graph):
    collector, _ = run_motion(ros_graph, ['-p', f'robot_description_file:={UR5}'],
                              list(UR5_MOTION), expected=151)
    expected = check_every_part(collector, UrdfChainModel.from_urdf_file(UR5))
    assert np.max(np.abs(expected.cor)) > 0.1 and np.max(np.abs(expected.cent)) > 0.1


@pytest.mark.ros
def test_paper_arm_urdf_in_the_graph_equals_the_closed_form(ros_graph):
    """config/paper_arm.urdf with gravity (0, 0, -g) gives (2.39)/(2.40) on fig22."""
    params = load_robot_params(robot_file())
    gravity = f'gravity:=[0.0, 0.0, {-params.g!r}]'
    urdf = os.path.join(os.path.dirname(robot_file()), 'paper_arm.urdf')
    collector, _ = run_motion(ros_graph, ['-p', f'robot_description_file:={urdf}', '-p', gravity],
                              ['--params-file', case_file('fig22')], expected=601)
    check_every_part(collector, PaperArmModel(params))


@pytest.mark.ros
def test_urdf_from_a_transient_local_topic(ros_graph):
    """As robot_state_publisher publishes it: latched, before or after the node starts."""
    with open(UR5, encoding='utf-8') as stream:
        urdf = stream.read()
    source = ros_graph.add(Node, 'robot_state_publisher')
    publisher = source.create_publisher(String, 'robot_description', ROBOT_DESCRIPTION_QOS)
    publisher.publish(String(data='<robot name="broken"><link name="a"/>'))
    probe = ros_graph.add(Collector, {'/diagnostics': DiagnosticArray})
    dynamics = ros_graph.start('dynamics_node', '-p', 'diagnostics_period:=0.2',
                               '-p', 'robot_description_topic:=/robot_description')
    assert ros_graph.spin_until(lambda: '[robot_description]' in dynamics.output(), 60), \
        dynamics.output()
    assert ros_graph.spin_until(lambda: any(
        m.status[0].level == DiagnosticStatus.ERROR and 'waiting for the URDF' in
        m.status[0].message for m in probe.messages['/diagnostics']), 30)
    dynamics.stop()
    publisher.publish(String(data=urdf))
    collector, dynamics = run_motion(
        ros_graph, ['-p', 'robot_description_topic:=/robot_description'], list(UR5_MOTION),
        expected=151)
    check_every_part(collector, UrdfChainModel.from_urdf_string(urdf))
    assert dynamics.poll() is None


@pytest.mark.ros
@pytest.mark.parametrize('args, named', [
    (['-p', f'robot_description_file:={UR5}', '-p', 'joint_names:=[shoulder_pan_joint, hand]'],
     "joint 'hand' is not a movable joint"),
    (['-p', 'robot_description_file:=/nonexistent.urdf'], 'cannot read URDF file'),
    (['-p', 'robot_description:=<robot name="x"><link'], 'robot_description'),
    (['-p', f'robot_description_file:={UR5}', '-p', 'robot_description_topic:=/rd'],
     'set at most one of'),
    (['-p', 'gravity:=[0.0, 0.0, -9.81]'], "'gravity' is for a URDF robot"),
])
def test_bad_robot_descriptions_refuse_to_start(args, named, ros_graph):
    ros_graph.assert_refuses('dynamics_node', args, named)


@pytest.mark.ros
def test_a_setpoint_without_a_computed_joint_is_rejected(ros_graph):
    collector = ros_graph.add(Collector, {'feedforward_effort': JointState,
                                          '/diagnostics': DiagnosticArray})
    dynamics = ros_graph.start('dynamics_node', '-p', f'robot_description_file:={UR5}',
                               '-p', 'diagnostics_period:=0.2')
    assert ros_graph.spin_until(
        lambda: collector.publishers_matched(['feedforward_effort']), 60), dynamics.output()
    trajectory = ros_graph.start('trajectory_node', '--params-file', case_file('fig22'))
    assert ros_graph.spin_until(lambda: trajectory.poll() is not None, 60)

    def rejected():
        messages = collector.messages['/diagnostics']
        values = {kv.key: kv.value for kv in messages[-1].status[0].values} if messages else {}
        return int(values.get('rejected.missing_joint', 0))
    assert ros_graph.spin_until(lambda: rejected() == 601, 20)
    assert collector.count('feedforward_effort') == 0
    assert "message lacks joint(s) ['shoulder_pan_joint'" in dynamics.output()


UR5_MOTION_FILE = """/**:
  ros__parameters:
    joint_names: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint,
                  wrist_2_joint, wrist_3_joint]
    start_positions: [0.0, -1.2, 1.0, -0.5, 0.3, 0.0]
    goal_positions: [1.0, -0.4, 1.8, 0.5, -0.6, 1.5]
    duration: 1.5
"""


@pytest.mark.ros
def test_run_case_records_a_urdf_arms_motion(domain_id, tmp_path, capsys):
    from twolink_dynamics.bag.reader import BagReader
    from twolink_dynamics.tools import run_case
    motion = tmp_path / 'ur5_reach.yaml'
    motion.write_text(UR5_MOTION_FILE)
    code = run_case.main(['--robot-description', UR5, '--motion', str(motion),
                          '--output', str(tmp_path / 'runs'), '--domain-id', str(domain_id)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert 'ur5_reach: 151 samples per topic received' in out
    assert 'shoulder_pan_joint' in out and 'wrist_3_joint' in out
    with BagReader(str(tmp_path / 'runs' / 'ur5_reach')) as reader:
        assert reader.topics['/feedforward_effort'].message_count == 151


@pytest.mark.parametrize('text, named', [
    ('/**:\n  ros__parameters:\n    start_positions: [0.0]\n', 'goal_positions'),
    ('/**:\n  ros__parameters:\n    duration: [1\n', 'not valid YAML'),
])
def test_run_case_refuses_a_bad_motion_file(text, named, tmp_path, capsys):
    from twolink_dynamics.tools import run_case
    motion = tmp_path / 'bad.yaml'
    motion.write_text(text)
    assert run_case.main(['--robot-description', UR5, '--motion', str(motion),
                          '--no-record']) == 2
    err = capsys.readouterr().err
    assert named in err and 'Traceback' not in err


@pytest.mark.ros
def test_trajectory_node_plays_an_excitation_file(ros_graph, tmp_path):
    """excitation_trajectory's file, played twice: the samples are the series at k / rate."""
    excitation = str(tmp_path / 'excitation.yaml')
    assert excitation_trajectory.main(['--robot-description', UR5, '--output', excitation,
                                       '--period', '2', '--evaluations', '0']) == 0
    trajectory = PlayedExcitation(load_fourier_trajectory(excitation), 2)
    collector, _ = run_motion(
        ros_graph, ['-p', f'robot_description_file:={UR5}'],
        [UR5_MOTION[0], UR5_MOTION[1], '-p', f'excitation_file:={excitation}',
         '-p', 'excitation_periods:=2', '-p', 'rate:=100.0'], expected=401)
    setpoints = collector.messages['joint_setpoints']
    t = (np.array([stamp_ns(m) for m in setpoints]) - stamp_ns(setpoints[0])) * 1e-9
    np.testing.assert_allclose(t, np.arange(401) / 100.0, rtol=0, atol=1e-9)
    q, qd, _ = trajectory.evaluate(t)
    np.testing.assert_allclose([m.position for m in setpoints], q, rtol=0, atol=1e-12)
    np.testing.assert_allclose([m.velocity for m in setpoints], qd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd[[0, 200, 400]], 0.0, atol=1e-9)   # at rest at each period
    check_every_part(collector, UrdfChainModel.from_urdf_file(UR5))
