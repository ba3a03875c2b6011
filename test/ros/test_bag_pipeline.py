"""
bag_recorder and bag_player as real processes: nothing lost, clean ends, repair, replay.

The bags are read back with our reader and with the independent ``mcap`` + ``mcap_ros2``
readers.
"""

import json
import os
import signal

from builtin_interfaces.msg import Time
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from stamped_messages import stamp_ns

from twolink_dynamics.bag.reader import BagReader
from twolink_dynamics.bag.repair import repair_bag
from twolink_dynamics.config_paths import robot_file
from twolink_dynamics.model.robot_params import load_robot_params
from twolink_dynamics.model.torque_split import torque_split
from twolink_dynamics.ros.collector import Collector
from twolink_dynamics.ros.qos import STREAM_QOS
from twolink_dynamics.tools import bag_tools
from twolink_dynamics.tools.run_case import run_case

DATA_TOPICS = ['joint_setpoints', 'joint_setpoint_trajectory', 'feedforward_effort',
               'feedforward_effort/acc', 'feedforward_effort/cent', 'feedforward_effort/cor',
               'feedforward_effort/grv']
REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
REFERENCE_BAGS = os.path.join(REPO_ROOT,
                              'bags')


def mcap_messages(bag):
    """Decode every message of a bag's MCAP file with the mcap_ros2 reader (independent)."""
    files = [f for f in os.listdir(bag) if f.endswith('.mcap')]
    assert len(files) == 1, files
    out = {}
    with open(os.path.join(bag, files[0]), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic.lstrip('/'), []).append(decoded)
    return out


@pytest.mark.ros
@pytest.mark.parametrize('case, rate', [('fig22', 100.0), ('fig36', 1000.0)])
def test_run_records_every_message(case, rate, domain_id, tmp_path):
    bag = str(tmp_path / case)
    run = run_case(case, robot_file(), rate, 'joint_states', domain_id, str(tmp_path / 'log'),
                   bag=bag)
    with BagReader(bag) as reader:
        counts = {n.lstrip('/'): t.message_count for n, t in reader.topics.items()}
        for topic in DATA_TOPICS:
            assert counts[topic] == run.expected, (topic, counts)
        params = json.loads(reader.custom_data['twolink_dynamics.parameters'])
        assert params['case'] == case and params['m1'] == 1.0 and params['rate'] == rate
        qos = reader.topics['/feedforward_effort'].offered_qos_profiles
        assert qos and 'reliab' in str(qos[0]).lower()
        ours = [m.msg.effort.tolist() for m in reader.messages(['/feedforward_effort'])]
    assert reader.storage == 'mcap' and reader.version == 9
    independent = mcap_messages(bag)
    theirs = [list(m.effort) for m in independent['feedforward_effort']]
    received = [list(m.effort) for m in run.messages['feedforward_effort']]
    assert ours == theirs == received


def start_recorder(graph, bag, *args):
    process = graph.start('bag_recorder', '-p', f'output:={bag}',
                          '-p', 'topics:=[joint_setpoints]', *args)
    source = graph.add(Node, 'source')
    publisher = source.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
    assert graph.spin_until(lambda: publisher.get_subscription_count() >= 1, 30.0), \
        process.output()
    return process, publisher


def setpoint(k):
    msg = JointState(name=['joint1', 'joint2'], position=[0.001 * k, 0.0], velocity=[0.0, 0.0])
    msg.header.stamp = Time(sec=k // 1000, nanosec=(k % 1000) * 1_000_000)
    return msg


@pytest.mark.ros
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_recorder_closes_the_bag_on_signal(sig, ros_graph, tmp_path):
    bag = str(tmp_path / 'bag')
    process, publisher = start_recorder(ros_graph, bag)
    for k in range(50):
        publisher.publish(setpoint(k))
    assert publisher.wait_for_all_acked()
    process.send_signal(sig)
    assert process.wait(20) == 0, process.output()
    with BagReader(bag) as reader:
        assert reader.topics['/joint_setpoints'].message_count == 50
        assert [stamp_ns(m.msg) for m in reader.messages()] == \
            [stamp_ns(setpoint(k)) for k in range(50)]


@pytest.mark.ros
def test_a_second_signal_ends_the_recorder_drain(ros_graph, tmp_path):
    """A publisher that goes on never lets the drain go quiet: a second SIGINT ends it."""
    bag = str(tmp_path / 'bag')
    process, publisher = start_recorder(ros_graph, bag)
    sent = 0

    def publish(count):
        nonlocal sent
        for _ in range(count):
            publisher.publish(setpoint(sent))
            sent += 1
            ros_graph.spin_for(0.005)
    publish(100)
    assert publisher.wait_for_all_acked()
    process.send_signal(signal.SIGINT)
    while 'stopping: taking what has arrived' not in process.output() and sent < 20_000:
        publish(1)                        # still publishing while the recorder drains
    process.send_signal(signal.SIGINT)
    while process.poll() is None and sent < 20_000:
        publish(1)
    assert process.wait(30) == 0, process.output()
    assert 'a second signal: closing' in process.output(), process.output()
    with BagReader(bag) as reader:        # closed as usual: no repair needed
        stamps = [stamp_ns(m.msg) for m in reader.messages()]
    assert stamps == [stamp_ns(setpoint(k)) for k in range(len(stamps))]
    assert 100 <= len(stamps) <= sent


@pytest.mark.ros
def test_recorder_killed_then_repaired(ros_graph, tmp_path):
    """After SIGKILL at most about a second (flush_period 0.5 s) of messages is lost."""
    bag = str(tmp_path / 'bag')
    process, publisher = start_recorder(ros_graph, bag, '-p', 'flush_period:=0.5')
    rate = 200
    for k in range(3 * rate):
        publisher.publish(setpoint(k))
        ros_graph.spin_for(1.0 / rate)
    assert publisher.wait_for_all_acked()
    process.send_signal(signal.SIGKILL)
    process.wait(10)
    report = repair_bag(bag)
    with BagReader(bag) as reader:
        stamps = [stamp_ns(m.msg) for m in reader.messages()]
    assert report.counts['/joint_setpoints'] == len(stamps)
    assert stamps == [stamp_ns(setpoint(k)) for k in range(len(stamps))]  # a prefix, in order
    assert len(stamps) >= 3 * rate - rate * 1.0, f'{len(stamps)} of {3 * rate} recovered'
    assert len(mcap_messages(bag)['joint_setpoints']) == len(stamps)


@pytest.mark.ros
def test_recorder_refuses_an_existing_bag_and_a_bad_path(ros_graph, tmp_path):
    bag = str(tmp_path / 'bag')
    process, publisher = start_recorder(ros_graph, bag)
    publisher.publish(setpoint(0))
    assert publisher.wait_for_all_acked()
    process.stop()
    ros_graph.assert_refuses('bag_recorder', ['-p', f'output:={bag}'], bag)
    with BagReader(bag) as reader:
        assert reader.message_count == 1  # untouched
    replaced = ros_graph.start('bag_recorder', '-p', f'output:={bag}', '-p', 'overwrite:=true')
    assert ros_graph.spin_until(lambda: 'recording' in replaced.output(), 30.0)
    replaced.stop()
    (tmp_path / 'file').write_text('not a folder')
    ros_graph.assert_refuses('bag_recorder', ['-p', f'output:={tmp_path / "file" / "bag"}'],
                             str(tmp_path / 'file'))


def reference_bag(case):
    path = os.path.join(REFERENCE_BAGS, case)
    assert os.path.isdir(path), f'reference bag {path} is missing'
    return path


def bag_efforts(bag, topic):
    with BagReader(bag) as reader:
        return {stamp_ns(m.msg): m.msg.effort.tolist() for m in reader.messages([topic])}


@pytest.mark.ros
def test_replaying_a_reference_bag_reproduces_its_feedforward(ros_graph):
    bag = reference_bag('fig22')
    dynamics = ros_graph.start('dynamics_node', '--params-file', robot_file(),
                               '-p', 'wait_for_subscribers:=1')
    collector = ros_graph.add(Collector, {'feedforward_effort': JointState})
    assert ros_graph.spin_until(lambda: collector.publishers_matched(['feedforward_effort']),
                                30.0), dynamics.output()
    player = ros_graph.start('bag_player', '-p', f'bag:={bag}', '-p', 'rate:=4.0',
                             '-p', 'topics:=[joint_setpoints]', '-p', 'wait_for_subscribers:=1')
    recorded = bag_efforts(bag, '/feedforward_effort')
    assert ros_graph.spin_until(lambda: collector.count('feedforward_effort') >= len(recorded)
                                or player.poll() not in (None, 0), 60.0)
    assert player.wait(30) == 0, player.output()
    replayed = {stamp_ns(m): list(m.effort) for m in collector.messages['feedforward_effort']}
    assert replayed.keys() == recorded.keys()
    difference = max(np.max(np.abs(np.subtract(replayed[k], recorded[k]))) for k in recorded)
    assert difference <= 1e-9


@pytest.mark.ros
def test_player_offset_subset_clock_and_loop(ros_graph):
    bag = reference_bag('fig36')
    collector = ros_graph.add(Collector, {'joint_setpoints': JointState, '/clock': Clock})
    with BagReader(bag) as reader:
        all_stamps = [(m.timestamp_ns, stamp_ns(m.msg))
                      for m in reader.messages(['/joint_setpoints'])]
        start_ns = reader.start_ns
    # The offset counts from the bag's first message (on any topic), as ros2 bag play's.
    offset_ns = all_stamps[0][0] - start_ns + 500_000_000
    player = ros_graph.start('bag_player', '-p', f'bag:={bag}',
                             '-p', f'start_offset:={offset_ns * 1e-9!r}',
                             '-p', 'topics:=[joint_setpoints]', '-p', 'clock:=true',
                             '-p', 'wait_for_subscribers:=1')
    assert player.wait(60) == 0, player.output()
    expected = [s for t, s in all_stamps if t >= start_ns + int(offset_ns * 1e-9 * 1e9)]
    assert ros_graph.spin_until(lambda: collector.count('joint_setpoints') >= len(expected))
    ros_graph.spin_for(0.3)
    assert 0 < len(expected) < len(all_stamps)
    assert [stamp_ns(m) for m in collector.messages['joint_setpoints']] == expected
    clocks = [c.clock.sec * 1_000_000_000 + c.clock.nanosec
              for c in collector.messages['/clock']]
    assert clocks and clocks[-1] == all_stamps[-1][0] and clocks == sorted(clocks)
    collector.clear()
    looping = ros_graph.start('bag_player', '-p', f'bag:={bag}', '-p', 'loop:=true',
                              '-p', 'rate:=10.0', '-p', 'topics:=[joint_setpoints]',
                              '-p', 'wait_for_subscribers:=1')
    assert ros_graph.spin_until(
        lambda: collector.count('joint_setpoints') > 2 * len(all_stamps), 60.0)
    assert looping.poll() is None
    looping.stop()


@pytest.mark.ros
def test_compare_a_fresh_run_with_the_reference(domain_id, tmp_path, capsys):
    fresh = str(tmp_path / 'fig36')
    run_case('fig36', robot_file(), 100.0, 'joint_states', domain_id, str(tmp_path / 'log'),
             bag=fresh)
    assert bag_tools.main(['compare', fresh, reference_bag('fig36'),
                           '--tolerance', '1e-9']) == 0
    out = capsys.readouterr().out
    assert 'feedforward_effort' in out


@pytest.mark.parametrize('case', ['fig05', 'fig10', 'fig13', 'fig16', 'fig19', 'fig22',
                                  'fig26', 'fig28', 'fig32', 'fig36'])
def test_reference_bag_matches_the_closed_form(case):
    """Every committed bag: counts, and every effort sample against (2.39)/(2.40)."""
    bag = reference_bag(case)
    robot = load_robot_params(robot_file())
    independent = mcap_messages(bag)
    with BagReader(bag) as reader:
        ours = {}
        for m in reader.messages():
            ours.setdefault(m.topic.lstrip('/'), []).append(m.msg)
        params = json.loads(reader.custom_data['twolink_dynamics.parameters'])
    assert params['case'] == case and params['rate'] == 100.0
    setpoints = independent['joint_setpoints']
    n = len(setpoints)
    for topic in DATA_TOPICS:
        assert len(independent[topic]) == len(ours[topic]) == n, topic
    stamps = np.array([stamp_ns(m) for m in setpoints])
    t = (stamps - stamps[0]) * 1e-9
    q = np.array([m.position for m in setpoints])
    qd = np.array([m.velocity for m in setpoints])
    qdd = np.vstack([np.zeros(2), np.diff(qd, axis=0) / np.diff(t)[:, None]])
    expected = torque_split(robot, q, qd, qdd)
    for part in ('acc', 'cent', 'cor', 'grv', 'total'):
        topic = 'feedforward_effort' if part == 'total' else f'feedforward_effort/{part}'
        mcap_effort = np.array([m.effort for m in independent[topic]])
        our_effort = np.array([m.effort.tolist() for m in ours[topic]])
        assert [stamp_ns(m) for m in independent[topic]] == stamps.tolist()
        np.testing.assert_array_equal(mcap_effort, our_effort)
        np.testing.assert_allclose(mcap_effort, getattr(expected, part), rtol=0, atol=1e-9)
