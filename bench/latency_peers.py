"""
Sender and receiver processes of the latency benchmark.

``python -m bench.latency_peers --ros-args -p role:=sender -p count:=N ...`` publishes
JointState setpoints on ``joint_setpoints`` with the header stamp set to the wall clock
(``time.time_ns()``) just before each publish. ``-p role:=receiver`` subscribes to
``feedforward_effort`` and stores, per message, the stamp and ``time.time_ns()`` at the start
of its callback; latency = receive time - stamp (both processes on one machine).
"""

import math
import signal
import sys
import time

from bench.peers import wait_to_start, write_result
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from twolink_dynamics.ros.qos import STREAM_QOS


def _params(node, **defaults):
    return {name: node.declare_parameter(name, value).value
            for name, value in defaults.items()}


def sender():
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node('bench_sender')
    p = _params(node, role='sender', count=1000, rate=1000.0, go_file='', out_file='',
                timeout=60.0, schedule_file='')
    publisher = node.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
    result = {'sent': 0, 'started': False}
    try:
        if not wait_to_start([publisher], 1, p['go_file'], p['timeout']):
            return 1
        result['started'] = True
        msg = JointState()
        msg.name = ['joint1', 'joint2']
        period = 1.0 / p['rate']
        offsets = (np.load(p['schedule_file']) * 1e-9 if p['schedule_file']
                   else np.arange(p['count']) * period)
        start = time.monotonic()
        late = 0
        for k in range(p['count']):
            due = start + offsets[k]
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                late += 1
            t = k * period
            msg.position = [math.sin(t), math.cos(t)]
            msg.velocity = [math.cos(t), -math.sin(t)]
            now = time.time_ns()
            msg.header.stamp.sec = now // 1_000_000_000
            msg.header.stamp.nanosec = now % 1_000_000_000
            publisher.publish(msg)
            result['sent'] += 1
        result['elapsed_s'] = time.monotonic() - start
        result['late_ticks'] = late
        result['all_acked'] = bool(publisher.wait_for_all_acked(
            rclpy.duration.Duration(seconds=5.0)))
        return 0
    finally:
        write_result(p['out_file'], result)
        node.destroy_node()
        rclpy.shutdown()


def receiver():
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    node = Node('bench_receiver')
    p = _params(node, role='receiver', count=1000, ready_file='', out_file='', timeout=120.0)
    stamps = []
    received = []

    def on_message(msg):
        received.append(time.time_ns())
        stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    subscription = node.create_subscription(
        JointState, 'feedforward_effort', on_message, STREAM_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        deadline = time.monotonic() + p['timeout']
        ready = False
        while not stop and len(received) < p['count'] and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if not ready and subscription.get_publisher_count() >= 1:
                ready = True
                with open(p['ready_file'], 'w') as stream:
                    stream.write('ready\n')
        return 0
    finally:
        np.savez(p['out_file'], stamps=np.array(stamps, dtype=np.int64),
                 received=np.array(received, dtype=np.int64))
        node.destroy_node()
        rclpy.shutdown()


def main():
    """Run the role given as ``-p role:=sender`` or ``-p role:=receiver``."""
    if 'role:=sender' in sys.argv:
        return sender()
    if 'role:=receiver' in sys.argv:
        return receiver()
    print('usage: python -m bench.latency_peers --ros-args -p role:=sender|receiver ...',
          file=sys.stderr)
    return 2


if __name__ == '__main__':
    raise SystemExit(main())
