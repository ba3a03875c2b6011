"""
rosbag2 (ROS 2 Jazzy) bag I/O without ROS: write, read, repair and compare bags.

Writing::

    from twolink_dynamics.bag import BagWriter, qos_profiles_yaml, to_custom_data

    with BagWriter('runs/fig05', custom_data=to_custom_data(params)) as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState', qos_profiles_yaml())
        bag.write('/joint_states', stamp_ns, raw_cdr)  # bytes from rclpy or encode_cdr
        bag.flush()                                     # e.g. from a 0.5 s timer

Reading::

    for topic, msgtype, stamp_ns, msg in read_messages('runs/fig05'):
        ...

After a crash: ``repair_bag(path)``; to check a replay: ``compare_bags(a, b)``; whether a
recording holds the whole run: ``completeness(custom_data)`` / ``partial_line``.  The
command line front end is ``twolink_dynamics.tools.bag_tools``.  No module of this package
imports rclpy.
"""

from .compare import compare_bags, exceeds, format_comparison
from .completeness import completeness, partial_line
from .reader import bag_summary, BagMessage, BagReader, BagTopic, open_bag, read_messages
from .repair import repair_bag, RepairReport
from .typestore import (
    BagError, CdrDecodeError, decode_cdr, encode_cdr, fastcdr_estimated_size,
    jazzy_typestore, message_class, message_definition,
)
from .writer import BagWriter, qos_profiles_yaml, to_custom_data

__all__ = [
    'BagError',
    'BagMessage',
    'BagReader',
    'BagTopic',
    'BagWriter',
    'CdrDecodeError',
    'RepairReport',
    'bag_summary',
    'compare_bags',
    'completeness',
    'decode_cdr',
    'encode_cdr',
    'exceeds',
    'fastcdr_estimated_size',
    'format_comparison',
    'jazzy_typestore',
    'message_class',
    'message_definition',
    'open_bag',
    'partial_line',
    'qos_profiles_yaml',
    'read_messages',
    'repair_bag',
    'to_custom_data',
]
