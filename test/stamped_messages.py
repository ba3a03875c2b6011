"""Test helper: rclpy JointState messages built from an integer-ns stamp, and stamps back."""

from sensor_msgs.msg import JointState

from twolink_dynamics.ros.stamps import ns_to_time, stamp_to_ns


def stamp_ns(msg) -> int:
    """Return a message's header stamp as integer nanoseconds."""
    return stamp_to_ns(msg.header.stamp)


def joint_state(stamp_ns, position=(), velocity=(), effort=(), names=('joint1', 'joint2')):
    """Return a JointState stamped ``stamp_ns`` [ns] with the given fields."""
    msg = JointState(name=list(names), position=[float(v) for v in position],
                     velocity=[float(v) for v in velocity], effort=[float(v) for v in effort])
    msg.header.stamp = ns_to_time(stamp_ns)
    return msg
