"""Test helper: write /joint_states recordings as ``ros2 bag record`` would (rclpy bytes)."""

from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from twolink_dynamics.analysis.measured import write_joint_states
from twolink_dynamics.sim.identification_experiment import RECORDING_START_NS as START_NS


def rclpy_bytes(msg):
    """Serialize a rosbags JointState with rclpy: Fast CDR's bytes, trailing padding and all."""
    out = JointState(name=list(msg.name), position=msg.position.tolist(),
                     velocity=msg.velocity.tolist(), effort=msg.effort.tolist())
    out.header.stamp = Time(sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec)
    return serialize_message(out)


def write_joint_states_bag(path, t, q, qd, effort, topic='/joint_states',
                           names=('joint1', 'joint2'), fields=('position', 'velocity', 'effort')):
    """Write one JointState per sample in rclpy's bytes; header stamp = bag time = START_NS + t."""
    write_joint_states(path, t, q, qd, effort, names, fields, topic, START_NS, rclpy_bytes)
