"""Publisher of the recorder and player benchmarks (``-p role:=publisher``)."""

import time

from bench.peers import wait_to_start, write_result
import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from twolink_dynamics.ros.qos import STREAM_QOS


def main():
    """Publish JointState on ``topics`` round robin at ``rate`` msg/s in total for ``count``."""
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node('bench_publisher')
    defaults = {'role': 'publisher', 'topics': ['bench/t0'], 'rate': 1000.0, 'count': 1000,
                'go_file': '', 'out_file': '', 'timeout': 60.0, 'subscribers': 1}
    p = {name: node.declare_parameter(name, value).value for name, value in defaults.items()}
    publishers = [node.create_publisher(JointState, t, STREAM_QOS) for t in p['topics']]
    result = {'sent': 0, 'started': False}
    try:
        if not wait_to_start(publishers, p['subscribers'], p['go_file'], p['timeout']):
            return 1
        result['started'] = True
        msg = JointState()
        msg.name = ['joint1', 'joint2']
        msg.position = [0.1, 0.2]
        msg.velocity = [0.3, 0.4]
        n_pub = len(publishers)
        start = time.monotonic()
        tick = 0.001
        sent = 0
        count = p['count']
        while sent < count:
            now = time.monotonic()
            due = min(count, int((now - start) * p['rate']) + 1)
            while sent < due:
                stamp = time.time_ns()
                msg.header.stamp.sec = stamp // 1_000_000_000
                msg.header.stamp.nanosec = stamp % 1_000_000_000
                publishers[sent % n_pub].publish(msg)
                sent += 1
            time.sleep(tick)
        result['elapsed_s'] = time.monotonic() - start
        result['sent'] = sent
        result['all_acked'] = all(bool(pub.wait_for_all_acked(
            rclpy.duration.Duration(seconds=10.0))) for pub in publishers)
        return 0
    finally:
        write_result(p['out_file'], result)
        node.destroy_node()
        rclpy.shutdown()


if __name__ == '__main__':
    raise SystemExit(main())
