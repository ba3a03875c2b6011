"""The start rule of trajectory_node's motions, on graph snapshots (no ROS needed)."""

import pytest

from twolink_dynamics.ros.start_gate import GraphView, StartGate, TopicView, UNKNOWN_NODE

STATES, TRAJECTORY, FEEDFORWARD = '/joint_setpoints', '/joint_setpoint_trajectory', \
    '/feedforward_effort'
DEFAULT = StartGate(1, {'states': 0, 'trajectory': 0})


def view(states=(), trajectory=(), feedforward=(), matched=None, whole=None):
    """Return a graph: each setpoint topic's subscriber nodes, the feedforward's publishers."""
    matched = matched or {}
    return GraphView(
        {'states': TopicView(STATES, tuple(states), matched.get('states', len(states))),
         'trajectory': TopicView(TRAJECTORY, tuple(trajectory),
                                 matched.get('trajectory', len(trajectory)))},
        FEEDFORWARD, tuple(feedforward), whole)


def test_an_echo_alone_is_not_the_chain_and_the_reason_names_it():
    check = DEFAULT.check(view(states=['/echo']))
    assert not check.ready
    assert check.text() == ('0 of 1 feedforward node(s): no node publishes /feedforward_effort '
                            '(start dynamics_node; subscribers of the setpoints: /echo)')


def test_a_dynamics_node_still_waiting_for_its_listeners_is_named():
    check = DEFAULT.check(view(states=['/echo'], feedforward=['/dynamics_node']))
    assert not check.ready
    assert '/dynamics_node publish(es) /feedforward_effort but do(es) not subscribe' in \
        check.text()
    assert 'wait_for_subscribers' in check.text()


@pytest.mark.parametrize('topic', ['states', 'trajectory'])
def test_the_chain_on_either_setpoint_topic_with_every_subscription_matched(topic):
    graph = view(**{topic: ['/echo', '/dynamics_node']}, feedforward=['/dynamics_node'])
    check = DEFAULT.check(graph)
    assert check.ready and check.chain_nodes == ('/dynamics_node',) and check.text() == ''


def test_the_chain_seen_but_not_every_subscription_matched_waits():
    """One match (the echo's) does not mean the dynamics node's: wait for all seen."""
    graph = view(states=['/echo', '/dynamics_node'], feedforward=['/dynamics_node'],
                 matched={'states': 1})
    check = DEFAULT.check(graph)
    assert not check.ready
    assert check.text() == ('/dynamics_node listen(s), but 1 of the 2 subscription(s) of '
                            '/joint_setpoints on the graph matched yet')


def test_endpoints_of_nodes_not_yet_known_make_no_chain():
    """Until rmw knows an endpoint's node it names it _NODE_NAME_UNKNOWN_: no chain on it."""
    unknown = f'/{UNKNOWN_NODE}'
    check = DEFAULT.check(view(states=[unknown], feedforward=[unknown]))
    assert not check.ready and check.chain_nodes == ()


def test_a_node_that_publishes_the_feedforward_elsewhere_is_not_the_chain():
    """A bag_player replaying /feedforward_effort listens to nothing of ours."""
    check = DEFAULT.check(view(states=['/echo'], feedforward=['/bag_player']))
    assert not check.ready


def test_two_chain_nodes_wanted():
    gate = StartGate(2, {'states': 0, 'trajectory': 0})
    one = view(states=['/dynamics_node'], feedforward=['/dynamics_node'])
    assert gate.check(one).text().startswith('1 of 2 feedforward node(s) (/dynamics_node)')
    two = view(states=['/dynamics_node'], trajectory=['/other/dynamics_node'],
               feedforward=['/dynamics_node', '/other/dynamics_node'])
    assert gate.check(two).ready


def test_without_the_chain_the_plain_counts_still_work():
    """wait_for_feedforward:=0 with wait_for_subscribers:=1: a recorder alone."""
    gate = StartGate(0, {'states': 1, 'trajectory': 0})
    assert gate.waits()
    assert not gate.check(view()).ready
    assert gate.check(view()).text() == '0 of 1 subscription(s) of /joint_setpoints matched'
    assert gate.check(view(states=['/bag_recorder'])).ready
    assert not StartGate(0, {'states': 0, 'trajectory': 0}).waits()


def test_the_counts_and_the_chain_must_both_hold():
    gate = StartGate(1, {'states': 2, 'trajectory': 0})
    chain = view(states=['/dynamics_node'], feedforward=['/dynamics_node'])
    assert gate.check(chain).text() == '1 of 2 subscription(s) of /joint_setpoints matched'
    both = view(states=['/dynamics_node', '/bag_recorder'], feedforward=['/dynamics_node'])
    assert gate.check(both).ready


def test_the_whole_trajectory_topic_needs_a_subscriber():
    chain = {'states': ['/dynamics_node'], 'feedforward': ['/dynamics_node']}
    nobody = view(**chain, whole=TopicView('/planned', (), 0))
    assert DEFAULT.check(nobody).text() == 'no subscriber of /planned'
    assert DEFAULT.check(view(**chain, whole=TopicView('/planned', ('/jtc',), 1))).ready


def test_what_it_waits_for_is_said_in_one_line():
    text = StartGate(1, {'states': 1, 'trajectory': 0}).describe(view())
    assert text.startswith('1 node(s) that subscribe to /joint_setpoints or '
                           '/joint_setpoint_trajectory and publish /feedforward_effort')
    assert text.endswith('1 matched subscription(s) of /joint_setpoints')
