"""
rosbag2 (ROS 2 Jazzy) bags without ROS: write, read and repair them.

``BagWriter`` writes (``add_topic``, then ``write`` raw CDR bytes, ``flush`` from a timer),
``BagReader`` / ``read_messages`` read, ``repair_bag`` makes a crashed recording readable,
``completeness`` / ``partial_line`` say whether a recording holds the whole run.  The command
line is ``twolink_dynamics.tools.bag_tools``; comparing bags is ``analysis.bag_comparison``.
"""

from .completeness import completeness, partial_line
from .reader import BagMessage, BagReader, BagTopic, read_messages
from .repair import repair_bag, RepairReport
from .typestore import (
    BagError, CdrDecodeError, decode_cdr, encode_cdr, fastcdr_estimated_size,
    jazzy_typestore, message_class, message_definition,
)
from .writer import BagWriter, qos_profiles_yaml

__all__ = [
    'BagError', 'BagMessage', 'BagReader', 'BagTopic', 'BagWriter', 'CdrDecodeError',
    'RepairReport', 'completeness', 'decode_cdr', 'encode_cdr', 'fastcdr_estimated_size',
    'jazzy_typestore', 'message_class', 'message_definition', 'partial_line',
    'qos_profiles_yaml', 'read_messages', 'repair_bag',
]
