"""
The relays of the latency benchmarks: subscribe to joint_setpoints, republish each JointState.

The baseline (``drain:=true``, the default) receives the way dynamics_node does: the same
QoS, the same executor, and with the SingleThreadedExecutor the same draining (the callback
republishes its message, then hands up to dynamics_node's DRAIN_LIMIT already-queued
messages to ``handle_queued``, dynamics_node's own call, which republishes each; with the
EventsExecutor one message per callback, as dynamics_node). It does nothing else, so it is
the floor of the node's latency.
``drain:=false`` is the naive relay, one message per executor callback whatever the executor:
a labelled reference only, since it falls behind at 1 kHz where the node keeps up.
"""

from rclpy.node import Node
from sensor_msgs.msg import JointState

from twolink_dynamics.nodes.dynamics_node import DRAIN_LIMIT
from twolink_dynamics.ros.node_main import EXECUTORS, run_node
from twolink_dynamics.ros.params import declare
from twolink_dynamics.ros.qos import STREAM_QOS
from twolink_dynamics.ros.queued import handle_queued


class RelayNode(Node):
    """Republish joint_setpoints on feedforward_effort, with dynamics_node's receive path."""

    NODE_NAME = 'bench_relay'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.executor_kind = declare(self, 'executor', 'single_threaded',
                                     f'executor to spin with: one of {EXECUTORS}')
        self.drain = declare(self, 'drain', True,
                             'take the queued messages in each callback, as dynamics_node')
        self.publisher = self.create_publisher(JointState, 'feedforward_effort', STREAM_QOS)
        self._republish = lambda msg, _info: self.publisher.publish(msg)
        drains = self.drain and self.executor_kind != 'events'
        self.subscription = self.create_subscription(
            JointState, 'joint_setpoints', self.on_input if drains else self.publisher.publish,
            STREAM_QOS)

    def on_input(self, msg, info):
        """Republish ``msg``, then the ones already queued behind it (at most DRAIN_LIMIT)."""
        self._republish(msg, info)
        handle_queued(self.subscription, self._republish, DRAIN_LIMIT)


def main(args=None):
    return run_node(RelayNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
