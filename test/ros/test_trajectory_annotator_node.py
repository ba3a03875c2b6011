"""
trajectory_annotator as a process: real trajectories in, JTC's topic and the parts out.

The test's subscriber on /joint_trajectory_controller/joint_trajectory uses JTC's own QoS
(rclcpp::SystemDefaultsQoS, ros2_controllers jazzy 4.42.1 joint_trajectory_controller.cpp);
efforts are checked against the closed form (2.39)/(2.40) and, for a UR5, against Pinocchio
on its URDF; bad trajectories are counted on /diagnostics and nothing is published.
"""

import math

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
from rclpy.node import Node
from rclpy.qos import qos_profile_system_default
from stamped_messages import stamp_ns
from test_trajectory_annotation import smooth_motion, ur5_reference
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split
from twolink_dynamics.model.urdf_model import UrdfChainModel
from twolink_dynamics.nodes.trajectory_annotator import TRAJECTORY_QOS
from twolink_dynamics.ros.collector import Collector
from urdf_references import robot_path

JTC_TOPIC = '/joint_trajectory_controller/joint_trajectory'
PART_TOPICS = {part: f'/trajectory_annotator/{part}' for part in ('acc', 'cent', 'cor', 'grv')}
INPUT = '/planned_trajectory'
ROBOT = RobotParams()
UR5 = robot_path('ur_description/urdf/ur5_robot.urdf')


def trajectory(names, times, q, qd=None, qdd=None):
    """Return a JointTrajectory (stamp 0) with the given points; None leaves a field empty."""
    msg = JointTrajectory(joint_names=list(names))
    for k, t in enumerate(times):
        ns = int(round(t * 1e9))
        point = JointTrajectoryPoint(positions=[float(v) for v in q[k]],
                                     time_from_start=Duration(sec=ns // 10 ** 9,
                                                              nanosec=ns % 10 ** 9))
        if qd is not None:
            point.velocities = [float(v) for v in qd[k]]
        if qdd is not None:
            point.accelerations = [float(v) for v in qdd[k]]
        msg.points.append(point)
    return msg


def min_jerk(t, duration, start, goal):
    """Return q, qd, qdd of a minimum-jerk move, at rest at both ends."""
    s = np.asarray(t)[:, None] / duration
    travel = np.asarray(goal) - np.asarray(start)
    return (start + travel * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5),
            travel / duration * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4),
            travel / duration ** 2 * (60 * s - 180 * s ** 2 + 120 * s ** 3))


def fields(msg, name):
    """Return one field of every point of a JointTrajectory as an (N, n) array."""
    return np.array([list(getattr(p, name)) for p in msg.points])


def times_of(msg):
    return np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                     for p in msg.points])


def closed_form(msg, part='total'):
    """Return the paper arm's part at each point of a message, from its own q, qd, qdd."""
    index = [list(msg.joint_names).index(name) for name in ('joint1', 'joint2')]
    back = np.argsort(index)
    q, qd, qdd = (fields(msg, f)[:, index]
                  for f in ('positions', 'velocities', 'accelerations'))
    return getattr(torque_split(ROBOT, q, qd, qdd), part)[:, back]


class Annotator:
    """A trajectory_annotator process, a planner publisher and a JTC-like subscriber."""

    def __init__(self, graph, *ros_args, output=JTC_TOPIC):
        self.graph = graph
        self.output = output
        self.process = graph.start('trajectory_annotator', '-p', 'diagnostics_period:=0.2',
                                   '-p', 'error_log_period:=0.0', *ros_args)
        self.jtc = graph.add(Collector, {JTC_TOPIC: JointTrajectory}, name='jtc_like',
                             qos=qos_profile_system_default)
        self.collector = graph.add(Collector, {**{t: JointTrajectory
                                                  for t in PART_TOPICS.values()},
                                               '/diagnostics': DiagnosticArray})
        self.planner = graph.add(Node, 'planner')
        self.publisher = self.planner.create_publisher(JointTrajectory, INPUT, TRAJECTORY_QOS)
        wanted = 1 if output == JTC_TOPIC else 0
        assert graph.spin_until(
            lambda: self.publisher.get_subscription_count() >= 1
            and self.collector.publishers_matched(list(PART_TOPICS.values()))
            and self.diagnostics().get('output_subscribers') == wanted
            and self.diagnostics().get('part_subscribers', 0) >= 1, 30), self.process.output()

    def status(self):
        messages = self.collector.messages['/diagnostics']
        return messages[-1].status[0] if messages else None

    def diagnostics(self):
        """Return the latest diagnostics values (numbers as floats)."""
        status = self.status()
        if status is None:
            return {}
        values = {}
        for kv in status.values:
            try:
                values[kv.key] = float(kv.value)
            except ValueError:
                values[kv.key] = kv.value
        return values

    def wait_diagnostics(self, **expected):
        ok = self.graph.spin_until(
            lambda: all(self.diagnostics().get(k) == v for k, v in expected.items()), 20)
        assert ok, f'diagnostics {self.diagnostics()} never showed {expected}'

    def outputs(self):
        return self.jtc.messages[JTC_TOPIC]

    def wait_outputs(self, count):
        assert self.graph.spin_until(lambda: len(self.outputs()) >= count
                                     and all(self.collector.count(t) >= count
                                             for t in PART_TOPICS.values()), 20), \
            self.process.output()
        self.graph.spin_for(0.3)
        assert len(self.outputs()) == count


def check_parts(annotator, index):
    """Check the part trajectories of output ``index``: its points, parts sum to TOTAL."""
    output = annotator.outputs()[index]
    total = fields(output, 'effort')
    parts = {}
    for part, topic in PART_TOPICS.items():
        msg = annotator.collector.messages[topic][index]
        assert list(msg.joint_names) == list(output.joint_names)
        for name in ('positions', 'velocities', 'accelerations'):
            assert_array_equal(fields(msg, name), fields(output, name))
        assert_array_equal(times_of(msg), times_of(output))
        parts[part] = fields(msg, 'effort')
    assert_allclose(sum(parts.values()), total, rtol=0, atol=1e-12)
    return parts


@pytest.mark.ros
def test_a_paper_run_from_trajectory_node_reaches_jtc_with_the_feedforward(ros_graph):
    annotator = Annotator(ros_graph)
    case = PAPER_CASES['fig36']
    source = ros_graph.start('trajectory_node', '-p', 'case:=fig36', '-p',
                             'wait_for_feedforward:=0', '-p',
                             f'whole_trajectory_topic:={INPUT}')
    annotator.wait_outputs(1)
    assert source.wait(60) == 0, source.output()
    output = annotator.outputs()[0]
    assert stamp_ns(output) == 0 and list(output.joint_names) == ['joint1', 'joint2']
    t = times_of(output)
    assert_allclose(t, np.arange(101) / 100.0, rtol=0, atol=1e-12)
    exact = bang_bang_profile(t, case.start_positions, case.goal_positions, case.duration)
    assert_allclose(fields(output, 'positions'), exact.q, rtol=0, atol=1e-12)
    assert_allclose(fields(output, 'velocities'), exact.qd, rtol=0, atol=1e-12)
    # The profile's accelerations, but the last point rests: JTC holds it with its effort.
    assert_allclose(fields(output, 'accelerations')[:-1], exact.qdd[:-1], rtol=0, atol=1e-12)
    assert_array_equal(fields(output, 'accelerations')[-1], 0.0)
    effort = fields(output, 'effort')
    assert_allclose(effort, closed_form(output), rtol=0, atol=1e-12)
    assert_allclose(effort[-1], torque_split(ROBOT, exact.q[-1], [0, 0], [0, 0]).grv,
                    rtol=0, atol=1e-12)
    parts = check_parts(annotator, 0)
    for part in PART_TOPICS:
        assert_allclose(parts[part], closed_form(output, part), rtol=0, atol=1e-12)
    annotator.wait_diagnostics(accepted=1, rejected=0, **{'last.points_out': 101})
    bound = annotator.diagnostics()['last.effort_error_bound']
    assert 1.0 < bound < 1.4     # the ACC step at T/2 (bench/JTC_EFFORT_BOUND.md)
    assert 'linear effort within' in annotator.process.output()


def bad_trajectories():
    """One trajectory per reason, each sent by the second publisher."""
    t = [0.0, 0.5, 1.0]
    q = [[0.0, 0.1], [0.2, 0.3], [0.4, 0.5]]
    v = [[0.0, 0.0], [0.1, 0.1], [0.0, 0.0]]
    nan = [[0.0, 0.1], [math.nan, 0.3], [0.4, 0.5]]
    mixed = trajectory(['joint1', 'joint2'], t, q, v)
    mixed.points[1].velocities = [0.1]
    no_positions = trajectory(['joint1', 'joint2'], t, [[], [], []], v)
    backwards = trajectory(['joint1', 'joint2'], [0.0, 0.5, 0.4], q, v)
    return {
        'unknown_joint': trajectory(['joint1', 'elbow'], t, q, v),
        'missing_joint': trajectory(['joint1'], t, [[0.0], [0.1], [0.2]]),
        'non_increasing_time': backwards,
        'mixed_lengths': mixed,
        'non_finite': trajectory(['joint1', 'joint2'], t, nan, v),
        'no_positions': no_positions,
        'empty_trajectory': JointTrajectory(joint_names=['joint1', 'joint2']),
        'accelerations_without_velocities': trajectory(['joint1', 'joint2'], t, q, None, v),
    }


@pytest.mark.ros
def test_garbage_from_a_second_publisher_is_refused_and_counted(ros_graph):
    annotator = Annotator(ros_graph)
    t = np.linspace(0.0, 1.0, 11)
    q, qd, qdd = smooth_motion(t)
    annotator.publisher.publish(trajectory(['joint1', 'joint2'], t, q, qd, qdd))
    annotator.wait_outputs(1)
    intruder = ros_graph.add(Node, 'garbage_source')
    garbage = intruder.create_publisher(JointTrajectory, INPUT, TRAJECTORY_QOS)
    assert ros_graph.spin_until(lambda: garbage.get_subscription_count() >= 1
                                and annotator.diagnostics().get('publishers') == 2, 20)
    bad = bad_trajectories()
    for msg in bad.values():
        garbage.publish(msg)
    annotator.wait_diagnostics(accepted=1, rejected=len(bad),
                               **{f'rejected.{reason}': 1 for reason in bad})
    assert annotator.status().level == DiagnosticStatus.WARN
    assert '2 publishers on /planned_trajectory' in annotator.status().message
    ros_graph.spin_for(0.3)
    assert len(annotator.outputs()) == 1
    assert all(annotator.collector.count(topic) == 1 for topic in PART_TOPICS.values())
    log = annotator.process.output()
    for reason in bad:
        lines = [line for line in log.splitlines() if f'[{reason}]' in line]
        assert len(lines) == 1 and 'nothing published' in lines[0], (reason, log)
    assert 'Traceback' not in log
    # The planner goes on, now with its joints the other way round: JTC takes any order.
    annotator.publisher.publish(trajectory(['joint2', 'joint1'], t, q[:, ::-1], qd[:, ::-1],
                                           qdd[:, ::-1]))
    annotator.wait_outputs(2)
    second = annotator.outputs()[1]
    assert list(second.joint_names) == ['joint2', 'joint1']
    assert_allclose(fields(second, 'effort'), fields(annotator.outputs()[0], 'effort')[:, ::-1],
                    rtol=0, atol=1e-12)
    assert_allclose(fields(second, 'effort'), closed_form(second), rtol=0, atol=1e-12)
    check_parts(annotator, 1)


@pytest.mark.ros
def test_resample_period_and_max_effort_error(ros_graph):
    annotator = Annotator(ros_graph, '-p', 'resample_period:=0.05',
                          '-p', 'max_effort_error:=0.05')
    # A smooth planner trajectory, points 0.25 s apart: resampled and within the limit
    # (0.07 N m on its own points).
    t = np.linspace(0.0, 2.0, 9)
    annotator.publisher.publish(trajectory(['joint1', 'joint2'], t,
                                           *min_jerk(t, 2.0, [0.2, -0.5], [1.0, 0.4])))
    annotator.wait_outputs(1)
    output = annotator.outputs()[0]
    assert_allclose(times_of(output), np.arange(41) * 0.05, rtol=0, atol=1e-9)
    assert_allclose(fields(output, 'effort'), closed_form(output), rtol=0, atol=1e-12)
    annotator.wait_diagnostics(**{'last.points_in': 9, 'last.points_out': 41})
    assert annotator.diagnostics()['last.effort_error_bound'] < 0.005
    # A bang-bang run: the step at T/2 is about 1.25 N m, over the limit.
    case = PAPER_CASES['fig36']
    tb = np.arange(101) / 100.0
    motion = bang_bang_profile(tb, case.start_positions, case.goal_positions, case.duration)
    annotator.publisher.publish(trajectory(['joint1', 'joint2'], tb, *motion))
    annotator.wait_diagnostics(accepted=1, **{'rejected.effort_error_bound': 1})
    ros_graph.spin_for(0.3)
    assert len(annotator.outputs()) == 1
    assert 'more than max_effort_error 0.05 N m' in annotator.process.output()


@pytest.mark.ros
def test_a_urdf_arm_in_the_graph_equals_pinocchio(ros_graph):
    model = UrdfChainModel.from_urdf_file(UR5)
    order = list(model.joint_names)[::-1]
    annotator = Annotator(ros_graph, '-p', f'robot_description_file:={UR5}')
    t = np.linspace(0.0, 1.0, 6)
    q, qd, qdd = smooth_motion(t, n=6, seed=11)
    annotator.publisher.publish(trajectory(order, t, q, qd, qdd))
    annotator.wait_outputs(1)
    output = annotator.outputs()[0]
    assert list(output.joint_names) == order
    total, acc, grv = ur5_reference(order, fields(output, 'positions'),
                                    fields(output, 'velocities'),
                                    fields(output, 'accelerations'))
    assert_allclose(fields(output, 'effort'), total, rtol=0, atol=1e-9)
    parts = check_parts(annotator, 0)
    assert_allclose(parts['acc'], acc, rtol=0, atol=1e-9)
    assert_allclose(parts['grv'], grv, rtol=0, atol=1e-9)


@pytest.mark.ros
def test_without_a_controller_nothing_is_published_and_it_says_so(ros_graph):
    annotator = Annotator(ros_graph, '-p', 'output_topic:=/nobody/joint_trajectory',
                          output='/nobody/joint_trajectory')
    t = np.linspace(0.0, 1.0, 5)
    annotator.publisher.publish(trajectory(['joint1', 'joint2'], t, *smooth_motion(t)))
    annotator.wait_diagnostics(accepted=0, **{'rejected.no_output_subscriber': 1})
    assert annotator.collector.count(PART_TOPICS['acc']) == 0
    assert 'no subscriber on /nobody/joint_trajectory' in annotator.status().message
    assert '[no_output_subscriber]' in annotator.process.output()


@pytest.mark.ros
@pytest.mark.parametrize('args,named', [
    (['-p', 'resample_period:=-0.1'], 'resample_period'),
    (['-p', 'resample_period:=0.00001'], 'resample_period'),
    (['-p', 'max_effort_error:=-1.0'], 'max_effort_error'),
    (['-p', "input_topic:=''"], 'input_topic'),
    (['-p', 'robot_description_file:=/no/such.urdf'], '/no/such.urdf'),
], ids=['negative-period', 'tiny-period', 'negative-bound', 'empty-topic', 'missing-urdf'])
def test_a_wrong_parameter_refuses_to_start_with_one_line(args, named, ros_graph):
    ros_graph.assert_refuses('trajectory_annotator', args, named)
