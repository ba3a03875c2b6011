"""
trajectory_node as a process: sim time, catching up late timer ticks, holding, timeouts.

The in-test node drives /clock, so time jumps are exact and the test does not depend on
the speed of the machine.
"""

from builtin_interfaces.msg import Time
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from stamped_messages import stamp_ns
from trajectory_msgs.msg import JointTrajectory

from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.ros.collector import Collector

START_NS = 1000 * 1_000_000_000


class SimClock:
    """Publishes /clock; ``advance`` moves simulated time in one jump."""

    def __init__(self, graph):
        self.node = graph.add(Node, 'sim_clock')
        self.publisher = self.node.create_publisher(
            Clock, '/clock', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.now_ns = START_NS

    def advance(self, ns):
        self.now_ns += ns
        self.publisher.publish(Clock(clock=Time(sec=self.now_ns // 1_000_000_000,
                                                nanosec=self.now_ns % 1_000_000_000)))


def start_trajectory(graph, *args):
    process = graph.start('trajectory_node', '-p', 'use_sim_time:=true',
                          '-p', 'wait_for_feedforward:=0', '-p', 'wait_for_subscribers:=1',
                          '-p', 'wait_for_trajectory_subscribers:=1', *args)
    collector = graph.add(Collector, {'joint_setpoints': JointState,
                                      'joint_setpoint_trajectory': JointTrajectory})
    clock = SimClock(graph)
    assert graph.spin_until(lambda: collector.publishers_matched(list(collector.messages))
                            and clock.publisher.get_subscription_count() >= 1, 30.0), \
        process.output()
    return process, collector, clock


@pytest.mark.ros
def test_late_ticks_are_caught_up_in_order_with_exact_stamps(ros_graph):
    """Time jumps by 50 ms (5 periods) at once: every skipped sample is still published."""
    process, collector, clock = start_trajectory(
        ros_graph, '-p', 'start_positions:=[0.0, -1.0]', '-p', 'goal_positions:=[1.0, 0.5]',
        '-p', 'duration:=1.0', '-p', 'rate:=100.0')
    while process.poll() is None and clock.now_ns < START_NS + 30 * 1_000_000_000:
        clock.advance(50_000_000)
        ros_graph.spin_for(0.02)
    assert process.wait(10) == 0, process.output()
    assert ros_graph.spin_until(lambda: collector.count('joint_setpoints') >= 101, 10.0)
    msgs = collector.messages['joint_setpoints']
    assert len(msgs) == 101
    stamps = np.array([stamp_ns(m) for m in msgs])
    assert stamps[0] > START_NS  # stamped in simulated time
    np.testing.assert_array_equal(stamps - stamps[0], np.arange(101) * 10_000_000)
    profile = bang_bang_profile((stamps - stamps[0]) * 1e-9, [0.0, -1.0], [1.0, 0.5], 1.0)
    np.testing.assert_allclose([m.position for m in msgs], profile.q, atol=1e-12)
    assert [stamp_ns(m) for m in collector.messages['joint_setpoint_trajectory']] == \
        stamps.tolist()


@pytest.mark.ros
def test_hold_goal_keeps_publishing_the_goal(ros_graph):
    process, collector, clock = start_trajectory(
        ros_graph, '-p', 'start_positions:=[0.0, 0.0]', '-p', 'goal_positions:=[0.2, 0.1]',
        '-p', 'duration:=0.1', '-p', 'rate:=100.0', '-p', 'hold_goal:=true')

    def advance_and_count():
        # The node starts only once it has matched our subscriptions itself, which can take
        # seconds of real time after we see it: keep time moving until the samples come.
        clock.advance(10_000_000)
        ros_graph.spin_for(0.02)
        return collector.count('joint_setpoints') >= 25
    assert ros_graph.spin_until(advance_and_count, 60.0), process.output()
    assert process.poll() is None  # still holding
    msgs = collector.messages['joint_setpoints']
    stamps = np.array([stamp_ns(m) for m in msgs])
    np.testing.assert_array_equal(np.diff(stamps), 10_000_000)
    for msg in msgs[11:]:
        assert list(msg.position) == [0.2, 0.1] and list(msg.velocity) == [0.0, 0.0]
    accelerations = [m.points[0].accelerations for m in
                     collector.messages['joint_setpoint_trajectory'][11:]]
    assert all(list(a) == [0.0, 0.0] for a in accelerations)


@pytest.mark.ros
def test_gives_up_when_subscribers_never_come(ros_graph):
    process = ros_graph.start('trajectory_node', '-p', 'case:=fig36',
                              '-p', 'wait_for_subscribers:=3', '-p', 'subscriber_timeout:=1.0')
    assert process.wait(30) == 1
    assert 'timed out' in process.output()


@pytest.mark.ros
def test_whole_motion_as_one_joint_trajectory(ros_graph):
    """For joint_trajectory_controller: every point with its time_from_start, stamp 0."""
    topic = '/joint_trajectory_controller/joint_trajectory'
    collector = ros_graph.add(Collector, {topic: JointTrajectory,
                                          'joint_setpoints': JointState})
    process = ros_graph.start('trajectory_node', '-p', 'case:=fig36',
                              '-p', 'wait_for_feedforward:=0', '-p', 'wait_for_subscribers:=1',
                              '-p', f'whole_trajectory_topic:={topic}')
    assert ros_graph.spin_until(lambda: process.poll() is not None, 60), process.output()
    assert process.poll() == 0, process.output()
    assert ros_graph.spin_until(lambda: collector.count(topic) == 1, 10)
    trajectory = collector.messages[topic][0]
    assert stamp_ns(trajectory) == 0 and list(trajectory.joint_names) == ['joint1', 'joint2']
    assert len(trajectory.points) == 101
    t = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                  for p in trajectory.points])
    np.testing.assert_allclose(t, np.arange(101) / 100.0, rtol=0, atol=1e-12)
    case = PAPER_CASES['fig36']
    exact = bang_bang_profile(t, case.start_positions, case.goal_positions, case.duration)
    for field, values in (('positions', exact.q), ('velocities', exact.qd),
                          ('accelerations', exact.qdd)):
        got = np.array([getattr(p, field) for p in trajectory.points])
        np.testing.assert_allclose(got, values, rtol=0, atol=1e-12, err_msg=field)
    # The streamed setpoints are the same motion.
    ros_graph.spin_for(0.3)
    streamed = np.array([m.position for m in collector.messages['joint_setpoints']])
    np.testing.assert_allclose(streamed, exact.q, rtol=0, atol=1e-12)
