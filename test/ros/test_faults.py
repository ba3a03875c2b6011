"""
Faults: node processes killed mid-run.

- dynamics_node SIGKILLed during a motion and started again: the trajectory node keeps
  publishing, and the new dynamics node computes the samples it gets correctly, from the
  first one of its stream (acceleration 0) on, with nothing lost after the restart.
- trajectory_node SIGKILLed mid-motion: dynamics_node and bag_recorder keep running, and
  the recorder, stopped with SIGINT, leaves a complete bag of what was received.
"""

import signal

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from stamped_messages import stamp_ns

from twolink_dynamics.bag.reader import BagReader
from twolink_dynamics.config_paths import case_file, robot_file
from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import load_robot_params
from twolink_dynamics.model.torque_split import torque_split_one
from twolink_dynamics.nodes.dynamics_node import PART_TOPICS
from twolink_dynamics.ros.collector import Collector

ROBOT = load_robot_params(robot_file())
FIG22 = PAPER_CASES['fig22']
RATE = 100.0
PERIOD_NS = 10_000_000
FF_TOPICS = list(PART_TOPICS.values())
# Each dynamics node opens its input only once its writers know the collector's readers.
#: At most this many of the last samples may be in flight when a writer is killed.
IN_FLIGHT = 50
WAIT_FOR_COLLECTOR = ('-p', 'wait_for_subscribers:=1', '-p', 'wait_for_part_subscribers:=1')


def recorder_subscribed(node, topics):
    return all(any(info.node_name == 'bag_recorder'
                   for info in node.get_subscriptions_info_by_topic(t)) for t in topics)


def runs(stamps):
    """Split stamps into runs of consecutive samples (one period apart)."""
    pieces = [[stamps[0]]] if stamps else []
    for previous, stamp in zip(stamps, stamps[1:]):
        if stamp - previous == PERIOD_NS:
            pieces[-1].append(stamp)
        else:
            pieces.append([stamp])
    return pieces


def check_stream(ff, acc, setpoints, start_ns, duration):
    """Check one dynamics node's outputs: qdd = 0 first, then backward differences."""
    by_stamp = {stamp_ns(m): m for m in setpoints}
    t = np.array([(stamp_ns(m) - start_ns) * 1e-9 for m in ff])
    motion = bang_bang_profile(t, FIG22.start_positions, FIG22.goal_positions, duration)
    previous = None
    for k, (out, out_acc) in enumerate(zip(ff, acc)):
        assert stamp_ns(out) == stamp_ns(out_acc)
        setpoint = by_stamp[stamp_ns(out)]
        q, qd = list(setpoint.position), list(setpoint.velocity)
        if previous is None:
            qdd = [0.0, 0.0]
            assert list(out_acc.effort) == [0.0, 0.0]
            closed_form = torque_split_one(ROBOT, motion.q[k], motion.qd[k], (0.0, 0.0))
        else:
            dt = (stamp_ns(setpoint) - stamp_ns(previous)) * 1e-9
            qdd = [(v - v0) / dt for v, v0 in zip(qd, previous.velocity)]
            closed_form = torque_split_one(ROBOT, motion.q[k], motion.qd[k], motion.qdd[k])
        np.testing.assert_allclose(out.effort, torque_split_one(ROBOT, q, qd, qdd)[-1],
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(out.effort, closed_form[-1], rtol=0, atol=1e-9)
        previous = setpoint


@pytest.mark.ros
def test_dynamics_node_killed_and_restarted_resumes(ros_graph):
    duration = 20.0
    first = ros_graph.start('dynamics_node', '--params-file', robot_file(), *WAIT_FOR_COLLECTOR)
    collector = ros_graph.add(Collector, {'joint_setpoints': JointState,
                                          **{t: JointState for t in FF_TOPICS}})
    assert ros_graph.spin_until(lambda: collector.publishers_matched(FF_TOPICS), 30.0), \
        first.output()
    trajectory = ros_graph.start('trajectory_node', '--params-file', case_file('fig22'),
                                 '-p', f'duration:={duration}', '-p', f'rate:={RATE}',
                                 '-p', 'wait_for_subscribers:=2')
    assert ros_graph.spin_until(lambda: collector.count('feedforward_effort') >= 300, 30.0)
    first.send_signal(signal.SIGKILL)
    assert first.wait(10) == -signal.SIGKILL
    sent_at_kill = collector.count('joint_setpoints')
    second = ros_graph.start('dynamics_node', '--params-file', robot_file(), *WAIT_FOR_COLLECTOR)
    before = collector.count('feedforward_effort')
    # The new node is matched once its first output arrives.
    assert ros_graph.spin_until(lambda: collector.count('feedforward_effort') > before + 5,
                                40.0), second.output()
    # The trajectory node went on publishing while no dynamics node was running.
    assert trajectory.poll() is None
    assert ros_graph.spin_until(lambda: trajectory.poll() is not None, duration + 40.0)
    assert trajectory.poll() == 0, trajectory.output()
    expected = int(duration * RATE) + 1
    assert ros_graph.spin_until(lambda: collector.count('joint_setpoints') == expected, 10.0)
    setpoints = collector.messages['joint_setpoints']
    stamps = [stamp_ns(m) for m in setpoints]
    assert len(runs(stamps)) == 1  # every sample, in order, one period apart
    assert collector.count('joint_setpoints') > sent_at_kill
    # Wait for the new node's output of the last setpoint on every topic. (Which message
    # is the new node's first is read from the stamps, not from a count taken at the
    # restart: this process may still have been receiving the first node's outputs then.)
    assert ros_graph.spin_until(
        lambda: all(collector.count(t) and stamp_ns(collector.messages[t][-1]) == stamps[-1]
                    for t in FF_TOPICS), 10.0)
    ros_graph.spin_for(0.3)

    pieces = {topic: runs([stamp_ns(m) for m in collector.messages[topic]])
              for topic in FF_TOPICS}
    tail = pieces['feedforward_effort'][-1]
    for topic, piece in pieces.items():
        # one run from each dynamics node, with the outage between them
        assert len(piece) == 2, (topic, [(p[0], len(p)) for p in piece])
        assert piece[0][0] == stamps[0], topic          # the first node had every sample
        # Everything published after the restart reaches the new node's outputs.
        assert piece[1] == stamps[stamps.index(piece[1][0]):] == tail, topic
    lost = len(stamps) - len(pieces['feedforward_effort'][0]) - len(tail)
    assert lost > 0  # the samples published while no dynamics node ran
    n_first = len(pieces['feedforward_effort'][0])
    n_first_acc = len(pieces['feedforward_effort/acc'][0])
    ff = collector.messages['feedforward_effort']
    acc = collector.messages['feedforward_effort/acc']
    check_stream(ff[:min(n_first, n_first_acc)], acc[:min(n_first, n_first_acc)], setpoints,
                 stamps[0], duration)
    check_stream(ff[n_first:], acc[n_first_acc:], setpoints, stamps[0], duration)
    assert second.poll() is None and 'Traceback' not in second.output()
    print(f'outage: {lost} of {len(stamps)} samples had no dynamics node; '
          f'{len(tail)} computed after the restart')


@pytest.mark.ros
def test_trajectory_node_killed_mid_motion_leaves_a_clean_bag(ros_graph, tmp_path):
    bag = str(tmp_path / 'killed_trajectory')
    recorder = ros_graph.start('bag_recorder', '-p', f'output:={bag}',
                               '--params-file', robot_file(), '--params-file', case_file('fig22'))
    dynamics = ros_graph.start('dynamics_node', '--params-file', robot_file(),
                               '-p', 'diagnostics_period:=0.2', '-p', 'wait_for_subscribers:=2',
                               '-p', 'wait_for_part_subscribers:=1')
    collector = ros_graph.add(Collector, {'joint_setpoints': JointState,
                                          'feedforward_effort': JointState,
                                          '/diagnostics': DiagnosticArray})
    assert ros_graph.spin_until(
        lambda: collector.publishers_matched(['feedforward_effort'])
        and recorder_subscribed(collector, ['feedforward_effort', '/diagnostics']), 30.0), \
        recorder.output() + dynamics.output()
    trajectory = ros_graph.start('trajectory_node', '--params-file', case_file('fig22'),
                                 '-p', f'rate:={RATE}', '-p', 'wait_for_subscribers:=3',
                                 '-p', 'wait_for_trajectory_subscribers:=1')
    assert ros_graph.spin_until(lambda: collector.count('joint_setpoints') >= 150, 30.0)
    trajectory.send_signal(signal.SIGKILL)
    assert trajectory.wait(10) == -signal.SIGKILL
    ros_graph.spin_for(0.5)
    sent = collector.count('joint_setpoints')
    assert 150 <= sent < int(FIG22.duration * RATE) + 1  # really killed mid-motion

    def accepted():
        if not collector.messages['/diagnostics']:
            return -1
        status = collector.messages['/diagnostics'][-1].status[0]
        values = {kv.key: kv.value for kv in status.values}
        return int(values['accepted'])
    # A sample the killed writer had sent to some readers but not yet to the others is lost
    # to those: each reader may lack a few of the last samples, never one in the middle.
    assert ros_graph.spin_until(lambda: collector.count('feedforward_effort') == accepted()
                                >= sent - IN_FLIGHT, 30.0), \
        (sent, collector.count('feedforward_effort'), accepted())
    ros_graph.spin_for(1.0)  # both keep running without their source
    assert dynamics.poll() is None and recorder.poll() is None
    assert collector.count('joint_setpoints') == sent
    computed = collector.count('feedforward_effort')
    assert accepted() == computed  # nothing more came, nothing was held back
    assert recorder.stop() == 0, recorder.output()
    assert dynamics.poll() is None

    with BagReader(bag) as reader:
        counts = {name.lstrip('/'): t.message_count for name, t in reader.topics.items()}
        stamps = {}
        for message in reader.messages(['/joint_setpoints', '/feedforward_effort']):
            stamp = message.msg.header.stamp
            stamps.setdefault(message.topic.lstrip('/'), []).append(
                stamp.sec * 1_000_000_000 + stamp.nanosec)
    received = [stamp_ns(m) for m in collector.messages['joint_setpoints']]
    computed_stamps = [stamp_ns(m) for m in collector.messages['feedforward_effort']]
    recorded = sorted(stamps['joint_setpoints'])
    for got in (received, computed_stamps, recorded):
        # each: every sample from the first on, one period apart, only the last few missing
        assert got[0] == received[0] and runs(got) == [got], got
        assert len(got) >= sent - IN_FLIGHT
    for part in PART_TOPICS.values():
        assert counts[part] == computed, (part, counts)  # the recorder missed none of them
    assert sorted(stamps['feedforward_effort']) == computed_stamps
    assert 'Traceback' not in dynamics.output() + recorder.output()
