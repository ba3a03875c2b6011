"""Test helper: write /joint_states recordings as ``ros2 bag record`` would (rclpy bytes)."""

from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from twolink_dynamics.bag.writer import BagWriter, qos_profiles_yaml

START_NS = 1_700_000_000 * 1_000_000_000


def write_joint_states_bag(path, t, q, qd, effort, topic='/joint_states',
                           names=('joint1', 'joint2'), fields=('position', 'velocity', 'effort')):
    """Write one JointState per sample; header stamp = bag time = START_NS + t."""
    with BagWriter(path, overwrite=True) as writer:
        writer.add_topic(topic, 'sensor_msgs/msg/JointState',
                         qos_profiles_yaml(history='unknown', depth=0))
        for k in range(len(t)):
            stamp_ns = START_NS + int(round(t[k] * 1e9))
            msg = JointState(name=list(names))
            msg.header.stamp = Time(sec=stamp_ns // 1_000_000_000,
                                    nanosec=stamp_ns % 1_000_000_000)
            values = {'position': q[k], 'velocity': qd[k], 'effort': effort[k]}
            for field in fields:
                setattr(msg, field, [float(v) for v in values[field]])
            writer.write(topic, stamp_ns, serialize_message(msg))
