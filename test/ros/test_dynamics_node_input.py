"""
dynamics_node on bad and unusual input: specific errors, diagnostics counts, no crash.

Each test starts a real dynamics_node process and talks to it over its topics.
"""

import math
import signal

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split_one
from twolink_dynamics.nodes.dynamics_node import PART_TOPICS
from twolink_dynamics.ros.collector import Collector
from twolink_dynamics.ros.qos import STREAM_QOS

ROBOT = RobotParams()
Q = (0.3, -0.4)


def stamp(seconds):
    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def joint_state(t, names=('joint1', 'joint2'), position=Q, velocity=(0.1, 0.2)):
    msg = JointState()
    msg.header.stamp = stamp(t)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg


class Harness:
    """A dynamics_node process, a setpoint publisher and a collector on one graph."""

    def __init__(self, graph, *ros_args, topics=None):
        self.graph = graph
        # The node subscribes to its input only once its own writers have matched the
        # collector's readers, so no output is lost to a reader it does not know yet.
        self.process = graph.start('dynamics_node', '-p', 'diagnostics_period:=0.2',
                                   '-p', 'error_log_period:=0.0', '-p', 'wait_for_subscribers:=1',
                                   '-p', 'wait_for_part_subscribers:=1', *ros_args)
        self.source = graph.add(Node, 'setpoint_source')
        self.state_pub = self.source.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
        self.traj_pub = self.source.create_publisher(
            JointTrajectory, 'joint_setpoint_trajectory', STREAM_QOS)
        topics = topics or {}
        topics.update({topic: JointState for topic in PART_TOPICS.values()})
        topics['/diagnostics'] = DiagnosticArray
        self.collector = graph.add(Collector, topics)
        trajectory_input = 'input:=joint_trajectory' in ros_args
        publisher = self.traj_pub if trajectory_input else self.state_pub
        assert graph.spin_until(
            lambda: self.collector.publishers_matched(
                [t for t in topics if t != '/diagnostics'])
            and publisher.get_subscription_count() >= 1, 30.0), self.process.output()

    def send(self, *messages):
        for msg in messages:
            (self.traj_pub if isinstance(msg, JointTrajectory) else self.state_pub).publish(msg)

    def effort(self, topic='feedforward_effort'):
        return [list(m.effort) for m in self.collector.messages[topic]]

    def diagnostics(self):
        """Return the latest diagnostics values of the node as a dict of ints/floats."""
        if not self.collector.messages['/diagnostics']:
            return {}
        status = self.collector.messages['/diagnostics'][-1].status[0]
        return {kv.key: float(kv.value) for kv in status.values}

    def wait_diagnostics(self, **expected):
        ok = self.graph.spin_until(
            lambda: all(self.diagnostics().get(k) == v for k, v in expected.items()), 20.0)
        assert ok, f'diagnostics {self.diagnostics()} never showed {expected}'

    def wait_effort(self, count):
        assert self.graph.spin_until(lambda: len(self.effort()) >= count, 20.0), self.effort()
        self.graph.spin_for(0.3)
        assert len(self.effort()) == count, self.effort()


def expected_total(q, qd, qdd):
    return list(torque_split_one(ROBOT, q, qd, qdd)[-1])


BAD_STATES = {
    'missing_joint': joint_state(1.005, names=('joint1', 'elbow')),
    'length_mismatch': joint_state(1.005, position=(0.1,)),
    'missing_velocity': joint_state(1.005, velocity=()),
    'missing_position': joint_state(1.005, position=()),
    'duplicate_name': joint_state(1.005, names=('joint1', 'joint1')),
    'non_finite': joint_state(1.005, velocity=(math.nan, 0.2)),
    'repeated_stamp': joint_state(1.0),
}


@pytest.mark.ros
@pytest.mark.parametrize('reason', sorted(BAD_STATES))
def test_bad_joint_state_is_rejected_and_counted(reason, ros_graph):
    harness = Harness(ros_graph)
    harness.send(joint_state(1.0), BAD_STATES[reason], joint_state(1.01, velocity=(0.2, 0.1)))
    harness.wait_effort(2)
    harness.wait_diagnostics(accepted=2, rejected=1, **{f'rejected.{reason}': 1})
    # The good sample after the bad one is computed from the previous good one.
    np.testing.assert_allclose(harness.effort()[1],
                               expected_total(Q, (0.2, 0.1), (10.0, -10.0)), atol=1e-9)
    assert f'[{reason}]' in harness.process.output()
    assert harness.process.poll() is None


@pytest.mark.ros
@pytest.mark.parametrize('executor', ['single_threaded', 'events'])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_each_executor_computes_and_ends_cleanly_on_a_signal(executor, sig, ros_graph):
    """Both executors deliver from another process, compute, and exit 0 on SIGINT/SIGTERM."""
    harness = Harness(ros_graph, '-p', f'executor:={executor}')
    harness.send(joint_state(1.0), joint_state(1.01, velocity=(0.2, 0.1)))
    harness.wait_effort(2)
    np.testing.assert_allclose(harness.effort()[0], expected_total(Q, (0.1, 0.2), (0, 0)),
                               atol=1e-12)
    np.testing.assert_allclose(harness.effort()[1],
                               expected_total(Q, (0.2, 0.1), (10.0, -10.0)), atol=1e-9)
    harness.process.send_signal(sig)
    assert harness.process.wait(10) == 0, harness.process.output()
    assert 'Traceback' not in harness.process.output()


@pytest.mark.ros
def test_input_waits_until_every_output_is_matched(ros_graph):
    """With wait_for_(part_)subscribers the input opens only once all outputs have readers."""
    process = ros_graph.start('dynamics_node', '-p', 'diagnostics_period:=0.2',
                              '-p', 'wait_for_subscribers:=1',
                              '-p', 'wait_for_part_subscribers:=1')
    source = ros_graph.add(Node, 'setpoint_source')
    publisher = source.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
    total_only = ros_graph.add(Collector, {'feedforward_effort': JointState,
                                           '/diagnostics': DiagnosticArray})
    # Reports keep coming while it waits, and the input stays closed: no part has a reader.
    assert ros_graph.spin_until(lambda: len(total_only.messages['/diagnostics']) >= 5, 30.0)
    assert 'waiting for subscribers' in total_only.messages['/diagnostics'][-1].status[0].message
    assert publisher.get_subscription_count() == 0
    parts = ros_graph.add(Collector, {t: JointState for t in PART_TOPICS.values()
                                      if t != 'feedforward_effort'})
    assert ros_graph.spin_until(lambda: publisher.get_subscription_count() >= 1, 30.0), \
        process.output()
    publisher.publish(joint_state(1.0))
    assert ros_graph.spin_until(lambda: all(parts.count(t) == 1 for t in parts.messages)
                                and total_only.count('feedforward_effort') == 1, 20.0)
    np.testing.assert_allclose(total_only.messages['feedforward_effort'][0].effort,
                               expected_total(Q, (0.1, 0.2), (0, 0)), atol=1e-12)


@pytest.mark.ros
def test_infinite_and_huge_values(ros_graph):
    harness = Harness(ros_graph)
    harness.send(joint_state(1.0), joint_state(1.001, position=(0.0, math.inf)),
                 joint_state(1.002, velocity=(1e300, 1e300)), joint_state(1.003))
    harness.wait_effort(2)
    harness.wait_diagnostics(accepted=2, **{'rejected.non_finite': 1,
                                            'rejected.non_finite_result': 1})
    assert harness.process.poll() is None


@pytest.mark.ros
def test_errors_are_rate_limited(ros_graph):
    harness = Harness(ros_graph)
    harness.process.stop()
    # One setpoint publisher at a time: the node refuses input with two.
    harness.source.destroy_publisher(harness.state_pub)
    harness.source.destroy_publisher(harness.traj_pub)
    harness = Harness(ros_graph, '-p', 'error_log_period:=60.0')
    harness.send(*[joint_state(1.0 + i, names=('a', 'b')) for i in range(20)])
    harness.wait_diagnostics(**{'rejected.missing_joint': 20})
    assert harness.process.output().count('[missing_joint]') == 1


@pytest.mark.ros
def test_joint_order_and_extra_joints(ros_graph):
    harness = Harness(ros_graph)
    harness.send(joint_state(1.0, names=('gripper', 'joint2', 'joint1'),
                             position=(9.0, Q[1], Q[0]), velocity=(9.0, 0.2, 0.1)))
    harness.wait_effort(1)
    np.testing.assert_allclose(harness.effort()[0], expected_total(Q, (0.1, 0.2), (0, 0)),
                               atol=1e-12)


@pytest.mark.ros
def test_backward_stamp_and_gap_start_new_streams(ros_graph):
    harness = Harness(ros_graph, '-p', 'max_gap:=0.5')
    harness.send(joint_state(2.0), joint_state(2.01, velocity=(0.3, 0.2)),
                 joint_state(1.0, velocity=(0.5, 0.5)),          # replay restarted
                 joint_state(1.7, velocity=(0.9, 0.9)))          # gap of 0.7 s > max_gap
    harness.wait_effort(4)
    harness.wait_diagnostics(accepted=4, rejected=0, streams_started=3)
    acc = harness.effort('feedforward_effort/acc')
    assert acc[0] == [0.0, 0.0] and acc[2] == [0.0, 0.0] and acc[3] == [0.0, 0.0]
    assert acc[1][0] != 0.0
    assert harness.process.poll() is None


@pytest.mark.ros
def test_float64_multiarray_command_output(ros_graph):
    harness = Harness(ros_graph, '-p', 'effort_command_topic:=effort_controller/commands',
                      topics={'effort_controller/commands': Float64MultiArray})
    harness.send(joint_state(1.0), joint_state(1.01, velocity=(0.2, 0.3)))
    assert ros_graph.spin_until(
        lambda: harness.collector.count('effort_controller/commands') == 2)
    commands = [list(m.data) for m in harness.collector.messages['effort_controller/commands']]
    harness.wait_effort(2)
    assert commands == harness.effort()
    np.testing.assert_allclose(commands[1], expected_total(Q, (0.2, 0.3), (10.0, 10.0)),
                               atol=1e-9)


@pytest.mark.ros
def test_joint_trajectory_feedforward_output(ros_graph):
    harness = Harness(ros_graph, '-p', 'trajectory_output_topic:=feedforward_trajectory',
                      topics={'feedforward_trajectory': JointTrajectory})
    harness.send(joint_state(1.0, names=('joint2', 'joint1'), position=(Q[1], Q[0]),
                             velocity=(0.2, 0.1)),
                 joint_state(1.01, names=('joint2', 'joint1'), position=(Q[1], Q[0]),
                             velocity=(0.3, 0.2)))
    assert ros_graph.spin_until(lambda: harness.collector.count('feedforward_trajectory') == 2)
    harness.wait_effort(2)
    for msg, effort in zip(harness.collector.messages['feedforward_trajectory'],
                           harness.effort()):
        assert list(msg.joint_names) == ['joint1', 'joint2'] and len(msg.points) == 1
        assert list(msg.points[0].effort) == effort
        assert list(msg.points[0].positions) == list(Q)
    last = harness.collector.messages['feedforward_trajectory'][1]
    np.testing.assert_allclose(last.points[0].velocities, [0.2, 0.3])
    np.testing.assert_allclose(last.points[0].accelerations, [10.0, 10.0], atol=1e-9)
    np.testing.assert_allclose(last.points[0].effort,
                               expected_total(Q, (0.2, 0.3), (10.0, 10.0)), atol=1e-9)


def trajectory(t, points):
    msg = JointTrajectory()
    msg.header.stamp = stamp(t)
    msg.joint_names = ['joint1', 'joint2']
    msg.points = points
    return msg


@pytest.mark.ros
def test_trajectory_input_uses_exact_accelerations_and_rejects_bad_points(ros_graph):
    harness = Harness(ros_graph, '-p', 'input:=joint_trajectory')
    good = JointTrajectoryPoint(positions=list(Q), velocities=[0.1, 0.2],
                                accelerations=[0.5, -0.25])
    no_acc = JointTrajectoryPoint(positions=list(Q), velocities=[0.1, 0.2])
    harness.send(trajectory(1.0, [good]), trajectory(1.01, []), trajectory(1.02, [good, good]),
                 trajectory(1.03, [no_acc]), trajectory(1.04, [good]))
    harness.wait_effort(2)
    harness.wait_diagnostics(accepted=2, rejected=3, **{'rejected.bad_point_count': 2,
                                                        'rejected.missing_acceleration': 1})
    for effort in harness.effort():
        np.testing.assert_allclose(effort, expected_total(Q, (0.1, 0.2), (0.5, -0.25)),
                                   atol=1e-12)


@pytest.mark.ros
@pytest.mark.parametrize('node, args, named', [
    ('dynamics_node', ['-p', 'm1:=-1.0'], "'m1'"),
    ('dynamics_node', ['-p', 'a2:=0.0'], "'a2'"),
    ('dynamics_node', ['-p', 'input:=wrench'], "'input'"),
    ('dynamics_node', ['-p', 'joint_names:=[a]'], "'joint_names'"),
    ('trajectory_node', ['-p', 'case:=fig99'], 'fig99'),
    ('trajectory_node', ['-p', 'rate:=0.0'], "'rate'"),
    ('trajectory_node', ['-p', 'case:=fig22', '-p', 'duration:=3.0',
                         '-p', 'average_speed:=1.0'], "'duration'"),
    ('trajectory_node', [], "'case'"),
])
def test_bad_parameters_are_refused_at_start(node, args, named, ros_graph):
    ros_graph.assert_refuses(node, args, named)


@pytest.mark.ros
def test_nonphysical_inertia_is_refused_unless_allowed(ros_graph):
    output = ros_graph.assert_refuses('dynamics_node', ['-p', 'link1_axial_inertia:=-0.5'],
                                      'not positive semidefinite')
    assert 'allow_nonphysical_inertia' in output
    harness = Harness(ros_graph, '-p', 'm2:=-1.0', '-p', 'allow_nonphysical_inertia:=true')
    assert 'describe no physical body' in harness.process.output()
    harness.send(joint_state(1.0))
    harness.wait_effort(1)
    expected = torque_split_one(RobotParams.nonphysical(m2=-1.0), Q, (0.1, 0.2), (0, 0))[-1]
    np.testing.assert_allclose(harness.effort()[0], expected, atol=1e-12)
    assert expected[1] < 0  # a negative mass really was used
