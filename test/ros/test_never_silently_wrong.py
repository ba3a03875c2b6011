"""
dynamics_node is never silently wrong: two publishers, lost input, late joins, limits.

Every test starts a real dynamics_node process and exchanges real messages with it.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from stamped_messages import stamp_ns
from test_dynamics_node_input import expected_total, Harness, joint_state

from twolink_dynamics.config_paths import case_file, robot_file
from twolink_dynamics.model.bang_bang_profile import sample_count
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.nodes.dynamics_node import PART_TOPICS
from twolink_dynamics.ros.collector import Collector
from twolink_dynamics.ros.qos import STREAM_QOS

PERIOD = 0.01


def stream(first, count, scale=1.0, t0=1.0):
    """Setpoints k = first..first+count-1 of a smooth motion, PERIOD apart from ``t0``."""
    return [joint_state(t0 + k * PERIOD, position=(0.3 + 0.001 * k, -0.4),
                        velocity=(scale * (0.1 + 0.01 * k), scale * (0.2 - 0.02 * k)))
            for k in range(first, first + count)]


def check_single_stream_outputs(outputs, setpoints):
    """
    Each output is the model on one setpoint, differenced against the output before it.

    A stream's first output (the one before it is not PERIOD earlier) has qdd = 0, as the
    node starts a new stream there.
    """
    by_stamp = {stamp_ns(m): m for m in setpoints}
    period_ns = int(round(PERIOD * 1e9))
    previous_stamp = None
    for out in outputs:
        setpoint = by_stamp[stamp_ns(out)]
        previous = (by_stamp[previous_stamp]
                    if previous_stamp == stamp_ns(out) - period_ns else None)
        qdd = (0.0, 0.0) if previous is None else tuple(
            (v - v0) / PERIOD for v, v0 in zip(setpoint.velocity, previous.velocity))
        np.testing.assert_allclose(list(out.effort), expected_total(
            setpoint.position, setpoint.velocity, qdd), rtol=0, atol=1e-9)
        previous_stamp = stamp_ns(out)


def latest_status(harness):
    return harness.collector.messages['/diagnostics'][-1].status[0]


@pytest.mark.ros
def test_second_publisher_stops_the_output_until_one_is_left(ros_graph):
    harness = Harness(ros_graph)
    first = stream(0, 20)
    harness.send(*first)
    harness.wait_effort(20)
    intruder = ros_graph.add(Node, 'second_setpoint_source')
    intruder_pub = intruder.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
    assert ros_graph.spin_until(lambda: harness.diagnostics().get('publishers') == 2
                                and latest_status(harness).level == DiagnosticStatus.ERROR)
    message = latest_status(harness).message
    assert 'setpoint_source' in message and 'second_setpoint_source' in message, message
    # Interleaved samples of both: no output may be computed from them.
    ours, theirs = stream(20, 30), stream(20, 30, scale=7.0, t0=1.003)
    for a, b in zip(ours, theirs):
        harness.send(a)
        intruder_pub.publish(b)
    harness.wait_diagnostics(**{'rejected.multiple_publishers': 60})
    assert len(harness.effort()) == 20
    assert '[multiple_publishers]' in harness.process.output()
    ros_graph.nodes.remove(intruder)
    ros_graph.executor.remove_node(intruder)
    intruder.destroy_node()
    assert ros_graph.spin_until(lambda: harness.diagnostics().get('publishers') == 1
                                and latest_status(harness).level != DiagnosticStatus.ERROR)
    resumed = stream(50, 10)
    harness.send(*resumed)
    harness.wait_effort(30)
    outputs = harness.collector.messages['feedforward_effort']
    check_single_stream_outputs(outputs, first + resumed)
    # The first sample after the conflict starts a new stream: acceleration 0.
    assert list(harness.collector.messages['feedforward_effort/acc'][20].effort) == [0.0, 0.0]
    assert harness.diagnostics()['missed'] == 0


@pytest.mark.ros
def test_two_trajectory_nodes_never_give_a_mixed_feedforward(ros_graph):
    """The issue's case: a second trajectory_node on the same joint_setpoints."""
    topics = {topic: JointState for topic in PART_TOPICS.values()}
    topics.update({'joint_setpoints': JointState, '/diagnostics': DiagnosticArray})
    collector = ros_graph.add(Collector, topics)
    dynamics = ros_graph.start('dynamics_node', '--params-file', robot_file(),
                               '-p', 'diagnostics_period:=0.2')
    assert ros_graph.spin_until(
        lambda: collector.publishers_matched(['feedforward_effort']), 30), dynamics.output()
    args = ('--params-file', case_file('fig22'), '-p', 'wait_for_subscribers:=2')
    first = ros_graph.start('trajectory_node', *args)
    assert ros_graph.spin_until(lambda: collector.count('feedforward_effort') >= 50, 30)
    second = ros_graph.start('trajectory_node', *args)
    assert ros_graph.spin_until(lambda: first.poll() is not None and second.poll() is not None,
                                60), first.output() + second.output()
    ros_graph.spin_for(1.0)
    outputs = collector.messages['feedforward_effort']
    check_single_stream_outputs(outputs, collector.messages['joint_setpoints'])
    statuses = [m.status[0] for m in collector.messages['/diagnostics']]
    assert any(s.level == DiagnosticStatus.ERROR and s.message.startswith('2 publishers')
               for s in statuses)
    assert len(outputs) < 2 * (sample_count(PAPER_CASES['fig22'].duration, 100.0) + 1)


#: Listeners of the setpoints that are not the feedforward chain, as users have them up:
#: ``ros2 topic echo`` (reliable, depth 10) and a plotter (best effort).
FOREIGN_LISTENERS = (QoSProfile(depth=10),
                     QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
#: The duration [s] of the start-order tests' fig22 motion.
SHORT_FIG22 = 2.0


@pytest.mark.ros
@pytest.mark.parametrize('dynamics_first', [True, False],
                         ids=['dynamics-first', 'trajectory-first'])
@pytest.mark.parametrize('foreign', [1, 2], ids=['one-echo', 'two-echoes'])
def test_default_start_order_loses_nothing(dynamics_first, foreign, ros_graph):
    """
    Only the params files, either order, foreign listeners already up: every sample from k = 0.

    The issue's scenario: ``ros2 topic echo /joint_setpoints`` is up, trajectory_node starts,
    dynamics_node only later. The motion must wait for dynamics_node, not for the echo.
    """
    echoes = [ros_graph.add(Collector, {'joint_setpoints': JointState}, name=f'echo_{i}',
                            qos=qos) for i, qos in enumerate(FOREIGN_LISTENERS[:foreign])]
    collector = ros_graph.add(Collector, {'feedforward_effort': JointState})
    # fig22 in 2 s instead of 6 s: the start is what is tested, and a shorter motion plays
    # in a third of the wall-clock time; every waiting parameter keeps its default.
    expected = sample_count(SHORT_FIG22, 100.0) + 1

    def start_dynamics():
        return ros_graph.start('dynamics_node', '--params-file', robot_file(),
                               '--params-file', case_file('fig22'))

    def start_trajectory():
        return ros_graph.start('trajectory_node', '--params-file', robot_file(),
                               '--params-file', case_file('fig22'),
                               '-p', f'duration:={SHORT_FIG22}')
    if dynamics_first:
        # As in two terminals: dynamics_node is up (its log says so) before the second starts.
        dynamics = start_dynamics()
        assert ros_graph.spin_until(lambda: 'feedforward' in dynamics.output()
                                    and collector.publishers_matched(['feedforward_effort']),
                                    30), dynamics.output()
        trajectory = start_trajectory()
    else:
        trajectory = start_trajectory()
        # The echoes hear trajectory_node (a subscriber count of `foreign` is reached) before
        # dynamics_node even starts.
        assert ros_graph.spin_until(
            lambda: 'waiting up to' in trajectory.output()
            and all(e.publishers_matched(['joint_setpoints']) for e in echoes), 30), \
            trajectory.output()
        dynamics = start_dynamics()
    assert ros_graph.spin_until(lambda: trajectory.poll() is not None, 60), trajectory.output()
    assert trajectory.poll() == 0, trajectory.output()
    assert 'feedforward chain /dynamics_node listening' in trajectory.output()
    assert ros_graph.spin_until(lambda: collector.count('feedforward_effort') >= expected, 10), \
        trajectory.output() + dynamics.output()
    ros_graph.spin_for(0.5)
    # N + 1 stamps one period apart: all of k = 0..N (the node publishes no more). The echoes
    # are not waited for: one that the node had not discovered yet may miss the first ones.
    stamps = [stamp_ns(m) for m in collector.messages['feedforward_effort']]
    assert len(stamps) == expected
    assert np.all(np.diff(stamps) == 10_000_000)


@pytest.mark.ros
def test_without_the_chain_the_motion_is_not_played_and_the_log_says_why(ros_graph):
    """Only an echo listens: the motion never starts, and the timeout names what is missing."""
    echo = ros_graph.add(Collector, {'joint_setpoints': JointState}, name='echo')
    trajectory = ros_graph.start('trajectory_node', '-p', 'case:=fig36',
                                 '-p', 'subscriber_timeout:=6.0')
    assert ros_graph.spin_until(lambda: trajectory.poll() is not None, 30), trajectory.output()
    assert trajectory.poll() == 1
    output = trajectory.output()
    assert 'no node publishes /feedforward_effort (start dynamics_node' in output, output
    assert '/echo' in output, output
    assert echo.count('joint_setpoints') == 0


@pytest.mark.ros
def test_a_late_join_is_flagged_with_the_samples_missed(ros_graph):
    source = ros_graph.add(Node, 'early_source')
    publisher = source.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
    for msg in stream(0, 30):
        publisher.publish(msg)          # nobody listens yet: these 30 are gone
    collector = ros_graph.add(Collector, {'feedforward_effort': JointState,
                                          '/diagnostics': DiagnosticArray})
    dynamics = ros_graph.start('dynamics_node', '-p', 'diagnostics_period:=0.2')
    assert ros_graph.spin_until(lambda: publisher.get_subscription_count() == 1, 30)
    for msg in stream(30, 10):
        publisher.publish(msg)
    assert ros_graph.spin_until(lambda: collector.count('feedforward_effort') == 10, 20)

    def status():
        messages = collector.messages['/diagnostics']
        return messages[-1].status[0] if messages else None
    assert ros_graph.spin_until(lambda: status() is not None and {
        kv.key: kv.value for kv in status().values}.get('missed.before_join') == '30', 20)
    values = {kv.key: kv.value for kv in status().values}
    assert values['late_joins'] == '1' and values['missed'] == '30'
    assert status().level == DiagnosticStatus.WARN
    assert 'joined 1 stream(s) late' in status().message
    assert '[joined_late]' in dynamics.output() and 'first 30 sample(s)' in dynamics.output()


@pytest.mark.ros
def test_stamp_gaps_count_as_missed(ros_graph):
    harness = Harness(ros_graph)
    samples = stream(0, 10) + stream(13, 10)        # k = 10, 11, 12 never sent
    harness.send(*samples)
    harness.wait_effort(20)
    harness.wait_diagnostics(**{'missed.stamp_gaps': 3, 'missed': 3, 'rejected': 0})
    assert latest_status(harness).level == DiagnosticStatus.WARN


@pytest.mark.ros
def test_flooded_input_reports_exactly_what_it_missed(ros_graph):
    """20000 setpoints at once: computed + reported missed = sent, nothing silent."""
    harness = Harness(ros_graph)
    sent = 20000
    for msg in stream(0, sent, t0=1.0):
        harness.state_pub.publish(msg)
    assert ros_graph.spin_until(
        lambda: harness.diagnostics().get('accepted', 0) + harness.diagnostics().get(
            'missed', 0) >= sent, 120), harness.diagnostics()
    ros_graph.spin_for(1.0)
    values = harness.diagnostics()
    assert values['accepted'] + values['missed'] == sent, values
    assert values['rejected'] == 0
    assert values['missed.sequence_gaps'] == values['missed'], values
    if values['missed']:
        assert latest_status(harness).level == DiagnosticStatus.WARN


@pytest.mark.ros
def test_acceleration_and_effort_limits_reject_and_count(ros_graph):
    harness = Harness(ros_graph, '-p', 'max_acceleration:=[50.0, 50.0]',
                      '-p', 'effort_limits:=[.inf, 6.0]')
    ok = joint_state(1.0, position=(0.3, 0.4))            # GRV2 = 0.5 g cos 0.4 = 4.52
    spike = joint_state(1.01, position=(0.3, 0.4), velocity=(0.1, 1.2))   # 100 rad/s^2
    low = joint_state(1.02, position=(0.3, 0.4), velocity=(0.1, 0.4))     # TOTAL2 = 7.85
    after = joint_state(1.03, position=(0.3, 0.4), velocity=(0.1, 0.25))  # TOTAL2 = 5.08
    harness.send(ok, spike, low, after)
    harness.wait_effort(2)
    harness.wait_diagnostics(accepted=2, rejected=2, **{'rejected.acceleration_limit': 1,
                                                        'rejected.effort_limit': 1})
    # The sample after the rejected ones differences against the last accepted one.
    np.testing.assert_allclose(harness.effort()[1], expected_total(
        (0.3, 0.4), (0.1, 0.25), (0.0, 0.05 / 0.03)), atol=1e-9)
    output = harness.process.output()
    assert '[acceleration_limit]' in output and 'joint2 |100' in output
    assert '[effort_limit]' in output


@pytest.mark.ros
@pytest.mark.parametrize('limit', ['[1.0, 2.0, 3.0]', '[0.0]', '[-1.0, 2.0]'])
def test_bad_limits_refuse_to_start(limit, ros_graph):
    ros_graph.assert_refuses('dynamics_node', ['-p', f'effort_limits:={limit}'],
                             'effort_limits')


@pytest.mark.ros
def test_a_second_dynamics_node_is_an_error_on_diagnostics(ros_graph):
    """Two dynamics nodes on one graph: a controller would get every sample twice."""
    collector = ros_graph.add(Collector, {'feedforward_effort': JointState,
                                          '/diagnostics': DiagnosticArray})
    first = ros_graph.start('dynamics_node', '-p', 'diagnostics_period:=0.2')
    second = ros_graph.start('dynamics_node', '-p', 'diagnostics_period:=0.2')

    def errors():
        return [m.status[0] for m in collector.messages['/diagnostics']
                if m.status[0].level == DiagnosticStatus.ERROR
                and '2 publishers on /feedforward_effort' in m.status[0].message]
    assert ros_graph.spin_until(lambda: len({s.hardware_id for s in errors()}) == 1
                                and len(errors()) >= 2, 60), first.output() + second.output()
    assert '[feedforward_publishers]' in first.output() + second.output()
    second.stop()
    count = len(collector.messages['/diagnostics'])
    assert ros_graph.spin_until(
        lambda: len(collector.messages['/diagnostics']) > count + 3
        and collector.messages['/diagnostics'][-1].status[0].level == DiagnosticStatus.OK, 30)
