"""Bare relay: subscribes to joint_setpoints and republishes each JointState, nothing else."""

from rclpy.node import Node
from sensor_msgs.msg import JointState

from twolink_dynamics.ros.node_main import EXECUTORS, run_node
from twolink_dynamics.ros.params import declare
from twolink_dynamics.ros.qos import STREAM_QOS


class RelayNode(Node):
    """The baseline of the latency benchmark: same QoS and executor as dynamics_node."""

    NODE_NAME = 'bench_relay'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.executor_kind = declare(self, 'executor', 'single_threaded',
                                     f'executor to spin with: one of {EXECUTORS}')
        self.publisher = self.create_publisher(JointState, 'feedforward_effort', STREAM_QOS)
        self.subscription = self.create_subscription(
            JointState, 'joint_setpoints', self.publisher.publish, STREAM_QOS)


def main(args=None):
    return run_node(RelayNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
