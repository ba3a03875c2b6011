"""
rosbag2 (ROS 2 Jazzy) bags without ROS: write, read, repair and compare them.

``BagWriter`` writes (``add_topic``, then ``write`` raw CDR bytes, ``flush`` from a timer),
``read_messages`` / ``BagReader`` read, ``repair_bag`` makes a crashed recording readable,
``compare_bags`` checks a replay, ``completeness`` / ``partial_line`` say whether a recording
holds the whole run.  The command line is ``twolink_dynamics.tools.bag_tools``.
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
    'BagError', 'BagMessage', 'BagReader', 'BagTopic', 'BagWriter', 'CdrDecodeError',
    'RepairReport', 'bag_summary', 'compare_bags', 'completeness', 'decode_cdr', 'encode_cdr',
    'exceeds', 'fastcdr_estimated_size', 'format_comparison', 'jazzy_typestore',
    'message_class', 'message_definition', 'open_bag', 'partial_line', 'qos_profiles_yaml',
    'read_messages', 'repair_bag', 'to_custom_data',
]
