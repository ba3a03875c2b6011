"""
When trajectory_node may start a motion: the feedforward chain listens (plain Python).

A subscriber count says nothing about *who* listens: ``ros2 topic echo``, PlotJuggler or a
recorder on the setpoints make the count 1 before any dynamics node is up, and the motion
would then start with nobody computing its feedforward.  The rule here looks at the graph
instead:

- a *chain node* is a node that subscribes to one of the setpoint topics and publishes the
  feedforward topic (dynamics_node does both, and subscribes to its input only once its own
  outputs have their listeners, so its subscription means "the rest of the chain is up");
- on every setpoint topic a chain node subscribes to, every compatible subscription seen on
  the graph is matched by the publisher (DDS matches each pair of endpoints separately: one
  match does not mean the chain node's);
- the plain counts of ``wait_for_subscribers`` and ``wait_for_trajectory_subscribers`` still
  hold (for graphs without a dynamics node, e.g. a recorder alone).

:class:`StartGate` decides from a :class:`GraphView`, a snapshot that the node reads from
rclpy's graph API (:func:`read_graph_view`), and says in words what is missing.
"""

from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple


@dataclass(frozen=True)
class TopicView:
    """One topic the node publishes: the nodes of its subscriptions and the matched count."""

    topic: str
    #: Fully qualified names of the nodes whose subscriptions the graph shows (one per
    #: subscription, QoS-compatible with the publisher).
    subscriber_nodes: Tuple[str, ...]
    #: The publisher's matched subscription count.
    matched: int


@dataclass(frozen=True)
class GraphView:
    """What the gate needs of the graph, read at one moment."""

    #: Each setpoint topic (joint_setpoints, joint_setpoint_trajectory), by role name.
    setpoints: Dict[str, TopicView]
    feedforward_topic: str
    #: Fully qualified names of the nodes that publish the feedforward topic.
    feedforward_publishers: Tuple[str, ...]
    #: The whole-trajectory topic, if the node publishes one.
    whole_trajectory: Optional[TopicView] = None


@dataclass(frozen=True)
class StartCheck:
    """The gate's verdict: ready or not, the chain nodes found and what is missing."""

    ready: bool
    chain_nodes: Tuple[str, ...]
    missing: Tuple[str, ...]

    def text(self) -> str:
        """Say what is missing in one line ('' when ready)."""
        return '; '.join(self.missing)


#: The node name rmw gives an endpoint whose node it does not know yet (its graph learns the
#: endpoints and their nodes separately): such an endpoint belongs to no chain node yet.
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'


def _names(nodes: Sequence[str]) -> str:
    return ', '.join(sorted(set(nodes))) if nodes else 'none'


@dataclass(frozen=True)
class StartGate:
    """
    The start rule of a motion.

    ``feedforward_nodes``: how many chain nodes must listen (0: none, the plain counts only).
    ``subscribers``: role name -> the matched subscriptions that topic must have at least.
    """

    feedforward_nodes: int
    subscribers: Dict[str, int]

    def waits(self) -> bool:
        """Tell whether the gate waits for anything at all."""
        return bool(self.feedforward_nodes or any(self.subscribers.values()))

    def describe(self, view: GraphView) -> str:
        """Say what the gate waits for, for the log."""
        wanted = []
        if self.feedforward_nodes:
            topics = ' or '.join(t.topic for t in view.setpoints.values())
            wanted.append(f'{self.feedforward_nodes} node(s) that subscribe to {topics} and '
                          f'publish {view.feedforward_topic} (the feedforward chain: '
                          'dynamics_node), every subscription of their setpoint topic '
                          'matched')
        wanted += [f'{n} matched subscription(s) of {view.setpoints[role].topic}'
                   for role, n in self.subscribers.items() if n]
        if view.whole_trajectory is not None:
            wanted.append(f'a subscriber of {view.whole_trajectory.topic}')
        return ', '.join(wanted) if wanted else 'nothing'

    def check(self, view: GraphView) -> StartCheck:
        """Return whether a motion may start on ``view``, and what is missing if not."""
        missing = []
        for role, wanted in self.subscribers.items():
            topic = view.setpoints[role]
            if topic.matched < wanted:
                missing.append(f'{topic.matched} of {wanted} subscription(s) of '
                               f'{topic.topic} matched')
        if view.whole_trajectory is not None and view.whole_trajectory.matched < 1:
            missing.append(f'no subscriber of {view.whole_trajectory.topic}')
        chain = ()
        if self.feedforward_nodes:
            chain, chain_missing = self._check_chain(view)
            missing += chain_missing
        return StartCheck(not missing, chain, tuple(missing))

    def _check_chain(self, view: GraphView):
        publishers = {n for n in view.feedforward_publishers if UNKNOWN_NODE not in n}
        listening = {role: tuple(n for n in topic.subscriber_nodes if n in publishers)
                     for role, topic in view.setpoints.items()}
        chain = tuple(sorted({n for nodes in listening.values() for n in nodes}))
        topics = ' or '.join(t.topic for t in view.setpoints.values())
        if len(chain) < self.feedforward_nodes:
            found = f'{len(chain)} of {self.feedforward_nodes} feedforward node(s)'
            if chain:
                found += f' ({_names(chain)})'
            if not publishers:
                return chain, (f'{found}: no node publishes {view.feedforward_topic} (start '
                               'dynamics_node; subscribers of the setpoints: '
                               + _names([n for t in view.setpoints.values()
                                         for n in t.subscriber_nodes]) + ')',)
            idle = sorted(publishers - set(chain))
            return chain, (f'{found}: {_names(idle)} publish(es) {view.feedforward_topic} but '
                           f'do(es) not subscribe to {topics} yet (dynamics_node subscribes '
                           'to its input only once its outputs have their listeners: see its '
                           'wait_for_subscribers)',)
        unmatched = []
        for role, nodes in listening.items():
            topic = view.setpoints[role]
            seen = len(topic.subscriber_nodes)
            if nodes and topic.matched < seen:
                unmatched.append(f'{topic.matched} of the {seen} subscription(s) of '
                                 f'{topic.topic} on the graph matched yet')
        return chain, tuple(f'{_names(chain)} listen(s), but {text}' for text in unmatched)


def fully_qualified(namespace: str, name: str) -> str:
    """Return ``/ns/name`` from a graph entry's namespace and name."""
    return f'{namespace.rstrip("/")}/{name}'


def can_match(publisher_qos, subscription_qos) -> bool:
    """
    Tell whether a subscription's reliability and durability let it match the publisher.

    (rclpy's ``qos_check_compatible`` reports an infinite deadline and lease read from the
    graph as set, so every pair would be an error.)
    """
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    return not ((publisher_qos.reliability == ReliabilityPolicy.BEST_EFFORT
                 and subscription_qos.reliability == ReliabilityPolicy.RELIABLE)
                or (publisher_qos.durability == DurabilityPolicy.VOLATILE
                    and subscription_qos.durability == DurabilityPolicy.TRANSIENT_LOCAL))


def read_graph_view(node, publishers: Dict[str, object], feedforward_topic: str,
                    whole_trajectory_publisher=None) -> GraphView:
    """
    Read a :class:`GraphView` from ``node``'s graph (rclpy's graph API).

    ``publishers``: role name -> the node's setpoint publisher.  Subscriptions whose QoS can
    never match the publisher's are left out: they would never be matched.
    """
    def topic_view(publisher):
        nodes = tuple(
            fully_qualified(info.node_namespace, info.node_name)
            for info in node.get_subscriptions_info_by_topic(publisher.topic_name)
            if can_match(publisher.qos_profile, info.qos_profile))
        return TopicView(publisher.topic_name, nodes, publisher.get_subscription_count())
    feedforward = tuple(fully_qualified(info.node_namespace, info.node_name)
                        for info in node.get_publishers_info_by_topic(feedforward_topic))
    return GraphView(
        {role: topic_view(p) for role, p in publishers.items()}, feedforward_topic,
        feedforward,
        None if whole_trajectory_publisher is None else topic_view(whole_trajectory_publisher))
