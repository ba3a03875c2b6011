"""
Bench-only sketch of the optimisation proposed for dynamics_node.compute_and_publish.

Two changes, measured in-process by ``python bench/optimised_dynamics.py``: publish TOTAL
(``feedforward_effort``) first, before the four diagnostic parts, and reuse one JointState
per topic (``publish`` serializes at once, so a message can be refilled afterwards) instead
of building five new messages per sample.
"""

import time

import rclpy
from sensor_msgs.msg import JointState

from twolink_dynamics.model.setpoint_stream import Rejected
from twolink_dynamics.model.torque_split import torque_split_one
from twolink_dynamics.nodes.dynamics_node import DynamicsNode

ORDER = (4, 0, 1, 2, 3)                     # total first, then acc, cent, cor, grv
NAMES = ('total', 'acc', 'cent', 'cor', 'grv')


class OptimisedDynamicsNode(DynamicsNode):
    """DynamicsNode with the proposed compute_and_publish (extra outputs left out)."""

    def __init__(self):
        super().__init__()
        self._messages = []
        for _ in NAMES:
            msg = JointState()
            msg.name = self.joint_names
            self._messages.append(msg)
        self._publishers = [self.publishers_by_part[n] for n in NAMES]

    def compute_and_publish(self, sample, header):
        parts = torque_split_one(self.robot, sample.q, sample.qd, sample.qdd)
        total = parts[-1]
        if not (abs(total[0]) < float('inf') and abs(total[1]) < float('inf')):
            self.reject(Rejected('non_finite_result', 'torque is not finite'),
                        sample.stamp_ns)
            return
        self.stream.accept(sample)
        self.accepted += 1
        if sample.new_stream:
            self.streams_started += 1
        for index, msg, publisher in zip(ORDER, self._messages, self._publishers):
            msg.header = header
            msg.effort = parts[index]
            publisher.publish(msg)


def _messages(n):
    out = []
    for k in range(n):
        m = JointState()
        m.name = ['joint1', 'joint2']
        m.position = [0.1, 0.2]
        m.velocity = [0.01 * k, 0.2]
        m.header.stamp.sec = k // 1000
        m.header.stamp.nanosec = (k % 1000) * 1_000_000 + 1
        out.append(m)
    return out


def measure(n=5000, repeat=5, params_file=None):
    """Per-callback time of on_joint_state, stock and optimised, alternating (min of runs)."""
    args = ['--ros-args']
    if params_file:
        args += ['--params-file', params_file]
    rclpy.init(args=args)
    try:
        nodes = {'stock': DynamicsNode(), 'optimised': OptimisedDynamicsNode()}
        times = {name: [] for name in nodes}
        for _ in range(repeat):
            for name, node in nodes.items():
                node.stream.reset()
                msgs = _messages(n)
                start = time.perf_counter()
                for m in msgs:
                    node.on_joint_state(m, {'publication_sequence_number': 0})
                times[name].append((time.perf_counter() - start) / n)
        for node in nodes.values():
            node.destroy_node()
        return {name: min(t) for name, t in times.items()}
    finally:
        rclpy.shutdown()


if __name__ == '__main__':
    import os
    from twolink_dynamics.config_paths import config_dir
    print(measure(params_file=os.path.join(config_dir(), 'paper_robot.yaml')))
