"""
The main job's one graph: trajectory_node's motion service, bag_recorder's split, run_case.

trajectory_node runs on simulated time here (the in-test node drives /clock), so "while a
motion plays" is a state the test holds, not a race.
"""

import json
import math
import os

import numpy as np
import pytest
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from stamped_messages import stamp_ns
from std_srvs.srv import Trigger
from test_bag_pipeline import reference_bag, setpoint, start_recorder
from test_trajectory_node import SimClock
from trajectory_msgs.msg import JointTrajectory

from twolink_dynamics.bag.completeness import COMPLETE_KEY
from twolink_dynamics.bag.reader import BagReader
from twolink_dynamics.config_paths import case_file, robot_file
from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.ros.collector import Collector
from twolink_dynamics.ros.parameter_sources import read_params_file
from twolink_dynamics.ros.server_handshake import ServerHandshake
from twolink_dynamics.tools.run_case import case_spec, CaseGraph

PARAMETERS_KEY = 'twolink_dynamics.parameters'
STEP_NS = 10_000_000


class Services:
    """Clients of one node's Trigger service and parameter service, called synchronously."""

    def __init__(self, graph, node_name, trigger):
        self.graph = graph
        node = graph.add(Node, f'{node_name}_client')
        self.trigger = node.create_client(Trigger, f'/{node_name}/{trigger}')
        self.parameters = node.create_client(SetParametersAtomically,
                                             f'/{node_name}/set_parameters_atomically')
        self.handshake = ServerHandshake(node, [node_name])

    def ready(self):
        return (self.trigger.service_is_ready() and self.parameters.service_is_ready()
                and self.handshake.done())

    def _call(self, client, request):
        future = client.call_async(request)
        assert self.graph.spin_until(future.done, 30.0), f'{client.srv_name} did not answer'
        return future.result()

    def call(self):
        """Call the Trigger service; return (success, message)."""
        answer = self._call(self.trigger, Trigger.Request())
        return answer.success, answer.message

    def set_parameters(self, **values):
        """Set parameters at once (None: delete); return (successful, reason)."""
        parameters = [Parameter(n, Parameter.Type.NOT_SET) if v is None
                      else Parameter(n, Parameter.Type.DOUBLE_ARRAY, v)
                      if isinstance(v, list) and (not v or isinstance(v[0], float))
                      else Parameter(n, value=v) for n, v in values.items()]
        result = self._call(self.parameters, SetParametersAtomically.Request(
            parameters=[p.to_parameter_msg() for p in parameters])).result
        return result.successful, result.reason


def start_motion_service(graph, *args):
    """Start trajectory_node with motion_service on sim time; return it and its helpers."""
    process = graph.start('trajectory_node', '-p', 'use_sim_time:=true',
                          '-p', 'motion_service:=true', '-p', 'case:=fig36',
                          '-p', 'wait_for_feedforward:=0', '-p', 'wait_for_subscribers:=1',
                          '-p', 'wait_for_trajectory_subscribers:=1', *args)
    collector = graph.add(Collector, {'joint_setpoints': JointState,
                                      'joint_setpoint_trajectory': JointTrajectory})
    clock = SimClock(graph)
    services = Services(graph, 'trajectory_node', 'start_motion')
    assert graph.spin_until(lambda: collector.publishers_matched(list(collector.messages))
                            and clock.publisher.get_subscription_count() >= 1
                            and services.ready(), 30.0), process.output()
    return process, collector, clock, services


def play_until(graph, clock, process, predicate):
    """Advance simulated time in 30 ms steps until ``predicate()`` (at most 60 s of it)."""
    end = clock.now_ns + 60 * 1_000_000_000
    while not predicate() and clock.now_ns < end and process.poll() is None:
        clock.advance(30_000_000)
        graph.spin_for(0.02)
    assert predicate(), process.output()


@pytest.mark.ros
def test_motion_service_plays_motions_on_request_and_refuses_bad_ones(ros_graph):
    process, collector, clock, services = start_motion_service(ros_graph)
    clock.advance(STEP_NS)
    refused = [
        ({'case': 'fig99'}, "'fig99'; known paper cases"),
        ({'start_positions': [0.0]}, 'one value per joint (2)'),
        ({'start_positions': [0.0, math.nan], 'goal_positions': [1.0, 1.0]}, 'finite'),
        ({'duration': 1.0, 'average_speed': 0.5}, "only one of 'duration'"),
        ({'excitation_file': '/nonexistent/excitation.yaml'}, "so 'case' must not be"),
        ({'excitation_file': '/nonexistent/excitation.yaml', 'case': ''}, 'cannot be read'),
        ({'excitation_file': robot_file(), 'case': ''}, 'not a Fourier trajectory'),
    ]
    for values, reason in refused:
        ok, why = services.set_parameters(**values)
        assert not ok and reason in why, (values, why)
    assert process.poll() is None, process.output()

    ok, message = services.call()
    assert ok and 'fig36' in message and '101 samples' in message, message
    play_until(ros_graph, clock, process, lambda: collector.count('joint_setpoints') > 0)
    ok, message = services.call()          # a motion is playing
    assert not ok and 'playing' in message, message
    ok, why = services.set_parameters(case='fig32', start_positions=[], goal_positions=[])
    assert not ok and 'playing' in why, why
    play_until(ros_graph, clock, process, lambda: collector.count('joint_setpoints') >= 101)
    first = [stamp_ns(m) for m in collector.messages['joint_setpoints']]

    # Idle again: the next motion, a paper case by name (empty arrays: the case's own).
    ok, why = services.set_parameters(case='fig32', start_positions=[],
                                      goal_positions=[], duration=0.0)
    assert ok, why
    ok, message = services.call()
    assert ok and '201 samples' in message, message
    play_until(ros_graph, clock, process, lambda: collector.count('joint_setpoints') >= 302)
    assert process.poll() is None, process.output()     # still serving
    ros_graph.spin_until(lambda: collector.count('joint_setpoint_trajectory') >= 302, 10.0)
    for topic in ('joint_setpoints', 'joint_setpoint_trajectory'):
        assert collector.count(topic) == 302, topic
    msgs = collector.messages['joint_setpoints']
    stamps = np.array([stamp_ns(m) for m in msgs])
    assert stamps[:101].tolist() == first
    np.testing.assert_array_equal(np.diff(stamps[:101]), STEP_NS)
    np.testing.assert_array_equal(np.diff(stamps[101:]), STEP_NS)
    assert stamps[101] - stamps[100] >= 600_000_000      # motion_gap: a new stream
    case = PAPER_CASES['fig32']
    profile = bang_bang_profile((stamps[101:] - stamps[101]) * 1e-9, case.start_positions,
                                case.goal_positions, case.duration)
    np.testing.assert_allclose([m.position for m in msgs[101:]], profile.q, atol=1e-12)


@pytest.mark.ros
def test_motion_parameters_are_fixed_without_the_service(ros_graph):
    """The default single motion: its parameters cannot change under it."""
    process = ros_graph.start('trajectory_node', '-p', 'case:=fig36',
                              '-p', 'subscriber_timeout:=600.0')
    client = ros_graph.add(Node, 'parameter_client')
    parameters = client.create_client(SetParametersAtomically,
                                      '/trajectory_node/set_parameters_atomically')
    handshake = ServerHandshake(client, ['trajectory_node'])
    assert ros_graph.spin_until(lambda: parameters.service_is_ready() and handshake.done(),
                                30.0), process.output()
    future = parameters.call_async(SetParametersAtomically.Request(
        parameters=[Parameter('case', value='fig05').to_parameter_msg()]))
    assert ros_graph.spin_until(future.done, 30.0)
    result = future.result().result
    assert not result.successful and 'read-only' in result.reason, result.reason
    assert process.poll() is None
    assert 'start_motion' not in str(client.get_service_names_and_types())


@pytest.mark.ros
def test_motion_service_refuses_hold_goal(ros_graph):
    ros_graph.assert_refuses('trajectory_node', ['-p', 'case:=fig36',
                                                 '-p', 'motion_service:=true',
                                                 '-p', 'hold_goal:=true'], 'hold_goal')


def _shared(params_file):
    return read_params_file(params_file)['/**']['ros__parameters']


def _publish(graph, publisher, first, count):
    for k in range(first, first + count):
        publisher.publish(setpoint(k))
    assert publisher.wait_for_all_acked()


def _bag(path):
    with BagReader(path) as reader:
        stamps = [stamp_ns(m.msg) for m in reader.messages()]
        return stamps, reader.custom_data


@pytest.mark.ros
def test_recorder_splits_into_a_new_bag_with_the_next_parameters(ros_graph, tmp_path):
    first_bag, next_bag = str(tmp_path / 'first'), str(tmp_path / 'next')
    process, publisher = start_recorder(ros_graph, first_bag, '-p', 'expected_samples:=5',
                                        '-p', 'case:=first', '-p', 'note:=kept')
    services = Services(ros_graph, 'bag_recorder', 'split_bag')
    assert ros_graph.spin_until(services.ready, 30.0), process.output()
    (tmp_path / 'taken').mkdir()
    (tmp_path / 'taken' / 'file').write_text('something')
    taken = str(tmp_path / 'taken')
    for output, reason in ((first_bag, 'being recorded'), (taken, 'already exists')):
        ok, why = services.set_parameters(output=output)
        assert not ok and reason in why, why
    ok, message = services.call()              # output was never changed
    assert not ok and 'being recorded' in message, message

    # Acknowledged is not yet written: the split takes what is queued before it closes.
    _publish(ros_graph, publisher, 0, 5)
    ok, why = services.set_parameters(output=next_bag, expected_samples=3, case='next',
                                      note=None)
    assert ok, why
    ok, message = services.call()
    assert ok and f'closed {first_bag} (complete: true)' in message, message
    assert next_bag in message
    _publish(ros_graph, publisher, 5, 3)
    process.send_signal(2)
    assert process.wait(30) == 0, process.output()
    stamps, custom = _bag(first_bag)
    assert stamps == [stamp_ns(setpoint(k)) for k in range(5)]
    assert custom[COMPLETE_KEY] == 'true', custom
    assert json.loads(custom[PARAMETERS_KEY]) == {'case': 'first', 'note': 'kept'}
    stamps, custom = _bag(next_bag)
    assert stamps == [stamp_ns(setpoint(k)) for k in range(5, 8)]
    assert custom[COMPLETE_KEY] == 'true', custom
    assert json.loads(custom[PARAMETERS_KEY]) == {'case': 'next'}


@pytest.mark.ros
@pytest.mark.parametrize('input_topic, executor', [('joint_states', 'single_threaded'),
                                                   ('joint_trajectory', 'events')])
def test_cases_on_one_graph_give_the_bags_of_separate_runs(input_topic, executor, domain_id,
                                                           tmp_path):
    """Each case's bag as a run of its own would write it: counts, metadata, parameters."""
    cases = ['fig36', 'fig32', 'fig28']
    specs = [case_spec(c, str(tmp_path / c)) for c in cases]
    with CaseGraph(specs, robot_file(), 100.0, input_topic, domain_id,
                   str(tmp_path / 'logs'), executor=executor) as graph:
        runs = [graph.run_next() for _ in cases]
    for case, run in zip(cases, runs):
        n = int(round(PAPER_CASES[case].duration * 100.0)) + 1
        assert run.case == case and run.expected == n
        stamps = [stamp_ns(m) for m in run.messages['feedforward_effort']]
        assert len(stamps) == len(set(stamps)) == n
        if input_topic == 'joint_states':
            # k = 0 of every case starts a stream: acceleration 0, not a difference across
            # the gap to the case before (run_case checks streams_started on /diagnostics).
            assert list(run.messages['feedforward_effort/acc'][0].effort) == [0.0, 0.0]
        with BagReader(str(tmp_path / case)) as ours, BagReader(reference_bag(case)) as ref:
            counts = {t: m.message_count for t, m in ours.topics.items()}
            assert set(counts) == set(ref.topics)
            assert all(c == n for t, c in counts.items() if t != '/diagnostics'), counts
            assert counts['/diagnostics'] >= 1
            assert ours.custom_data[COMPLETE_KEY] == 'true', ours.custom_data
            # What a recorder started for this case alone keeps: robot, case, rate, input.
            expected = {**_shared(robot_file()), **_shared(case_file(case)), 'rate': 100.0,
                        'input': input_topic}
            assert json.loads(ours.custom_data[PARAMETERS_KEY]) == expected
            assert {t: m.msgtype for t, m in ours.topics.items()} == \
                {t: m.msgtype for t, m in ref.topics.items()}
    assert os.listdir(tmp_path / 'logs')
