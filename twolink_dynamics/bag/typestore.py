"""
ROS 2 Jazzy message types, and CDR decoding that accepts the bytes rclpy (Fast CDR) makes.

Everything here works without ROS: the message definitions come from the Jazzy typestore of
``rosbags`` (``Stores.ROS2_JAZZY``), and messages are rosbags message objects (dataclasses
whose float arrays are ``numpy`` arrays).

Why a tolerant decoder: rclpy's ``serialize_message`` (rmw_fastrtps ``rmw_serialize``) sizes
the buffer with the type support's *estimated* serialized size, and that estimate
(``get_serialized_size_*`` of ``rosidl_typesupport_fastrtps_c``) adds the alignment padding
of the element type before every sequence even when the sequence is empty, while Fast CDR
itself writes no padding for an empty sequence.  So after an empty sequence of 8-byte
elements (``float64[]``, ``int64[]``, ``uint64[]``) the estimate usually runs 4 bytes
ahead of the data, and the buffer ends in that many bytes that were never written (their
content is whatever was in memory): 8 for an effort-only ``sensor_msgs/msg/JointState``
(empty ``position`` and ``velocity``), 12 for a trajectory point with positions only.
The data before them is laid out exactly as rosbags expects; rosbags' ``deserialize_cdr``
only rejects the message because more than 3 bytes are left over.

:func:`decode_cdr` decodes with rosbags' generated deserializer for the type and then checks
the length itself: it accepts the exact length, up to 3 bytes of 4-byte padding, and
anything up to the Fast CDR size estimate (computed by :func:`fastcdr_estimated_size` from
the decoded message and the typestore's field definitions) plus 3 bytes.  A wrong type or
garbage still fails, either in the deserializer or in this check.
"""

import functools
import struct

from rosbags.interfaces import Nodetype
from rosbags.serde import SerdeError
from rosbags.typesys import get_types_from_idl, get_types_from_msg, get_typestore, Stores
from rosbags.typesys.base import TypesysError

__all__ = [
    'BagError',
    'CdrDecodeError',
    'decode_cdr',
    'encode_cdr',
    'fastcdr_estimated_size',
    'has_type',
    'jazzy_typestore',
    'message_class',
    'message_definition',
    'new_jazzy_typestore',
    'register_message_definition',
]

#: Size in bytes of the primitive CDR types (as ``sizeof`` in the C type support).
_PRIMITIVE_SIZE = {
    'bool': 1, 'byte': 1, 'char': 1, 'int8': 1, 'uint8': 1,
    'int16': 2, 'uint16': 2, 'int32': 4, 'uint32': 4, 'float32': 4,
    'int64': 8, 'uint64': 8, 'float64': 8, 'float128': 16,
}

#: The two CDR encapsulations ROS 2 uses: plain CDR big endian and little endian.
_ENCAPSULATIONS = {b'\x00\x00': False, b'\x00\x01': True}

#: Surplus bytes after the content that any CDR stream may carry (padding to 4 bytes).
_PADDING_SLACK = 3

_SEPARATOR = '=' * 80 + '\n'


class BagError(Exception):
    """Any error of the bag layer: a clear one-line message that names the bag or file."""


class CdrDecodeError(BagError):
    """Serialized bytes that cannot be a message of the given type."""


def new_jazzy_typestore():
    """Return a fresh (unshared) rosbags typestore with every ROS 2 Jazzy message type."""
    return get_typestore(Stores.ROS2_JAZZY)


@functools.lru_cache(maxsize=None)
def jazzy_typestore():
    """Return the shared rosbags typestore of ROS 2 Jazzy (do not register types into it)."""
    return new_jazzy_typestore()


def has_type(msgtype, typestore=None):
    """Tell whether ``msgtype`` (e.g. ``'sensor_msgs/msg/JointState'``) is known."""
    store = typestore or jazzy_typestore()
    return msgtype in store.fielddefs


def message_class(msgtype, typestore=None):
    """Return the rosbags message class of ``msgtype``, e.g. to build a message to encode."""
    store = typestore or jazzy_typestore()
    try:
        return store.types[msgtype]
    except KeyError:
        raise BagError(f'unknown message type {msgtype!r}') from None


def message_definition(msgtype, typestore=None):
    """
    Return ``(ros2msg_text, rihs01_hash)`` of ``msgtype`` as rosbag2 stores them.

    The text is the concatenated ``.msg`` definition with its dependencies (the MCAP
    ``ros2msg`` schema encoding); the hash is the ``RIHS01_...`` type description hash that
    rosbag2 Jazzy puts in ``metadata.yaml`` as ``type_description_hash``.
    """
    store = typestore or jazzy_typestore()
    if msgtype not in store.fielddefs:
        raise BagError(f'unknown message type {msgtype!r}')
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text, store.hash_rihs01(msgtype)


def register_message_definition(typestore, msgtype, text, encoding='ros2msg'):
    """
    Add ``msgtype`` and its dependencies from a bag's schema text to ``typestore``.

    ``encoding`` is the MCAP schema encoding (``'ros2msg'`` or ``'ros2idl'``).  Types the
    store knows already are left alone.  Raises :class:`BagError` if the text cannot be parsed.
    """
    if msgtype in typestore.fielddefs:
        return
    try:
        if encoding == 'ros2msg':
            types = get_types_from_msg(text, msgtype)
        elif encoding == 'ros2idl':
            types = {}
            parts = text.split(_SEPARATOR)[1:] if text.startswith(_SEPARATOR) else [text]
            for part in parts:
                body = part.split('\n', 1)[1] if part.startswith('IDL: ') else part
                types.update(get_types_from_idl(body))
        else:
            raise BagError(f'unsupported message definition encoding {encoding!r} for '
                           f'{msgtype!r}')
        typestore.register({k: v for k, v in types.items() if k not in typestore.fielddefs})
    except (TypesysError, ValueError, KeyError) as exc:
        raise BagError(f'cannot parse the message definition of {msgtype!r}: {exc}') from None


def encode_cdr(msg, msgtype=None, typestore=None):
    """
    Serialize a rosbags message object to little-endian CDR bytes (with encapsulation).

    ``msgtype`` defaults to the message's own ``__msgtype__``.  The bytes are exactly as long
    as their content (rclpy's ``deserialize_message`` and every ROS 2 tool accept them).
    """
    store = typestore or jazzy_typestore()
    msgtype = msgtype or msg.__msgtype__
    try:
        return bytes(store.serialize_cdr(msg, msgtype))
    except (SerdeError, TypesysError, KeyError, AttributeError, TypeError, ValueError) as exc:
        raise BagError(f'cannot serialize a {msgtype!r} message: {exc}') from None


def decode_cdr(raw, msgtype, typestore=None, check_size=True):
    """
    Decode CDR bytes (with their 4-byte encapsulation header) into a rosbags message.

    Accepts the bytes rclpy / Fast CDR produce for messages with empty ``float64[]`` and
    other 8-byte sequences (see the module docstring), which rosbags' own
    ``deserialize_cdr`` rejects.  With ``check_size`` (the default) the length of ``raw``
    must lie between the decoded content and the Fast CDR size estimate plus 3 bytes;
    anything longer raises :class:`CdrDecodeError`, as does undecodable content.
    """
    store = typestore or jazzy_typestore()
    data = memoryview(raw)
    little_endian = _ENCAPSULATIONS.get(bytes(data[:2]))
    if len(data) < 4 or little_endian is None:
        raise CdrDecodeError(f'not a CDR {msgtype} message: unsupported encapsulation header '
                             f'{bytes(data[:4]).hex()!r}')
    try:
        msgdef = store.get_msgdef(msgtype)
    except (TypesysError, KeyError):
        raise CdrDecodeError(f'unknown message type {msgtype!r}') from None
    func = msgdef.deserialize_cdr_le if little_endian else msgdef.deserialize_cdr_be
    try:
        message, pos = func(data[4:], 0, msgdef.cls, store)
    except (SerdeError, IndexError, UnicodeDecodeError, ValueError, TypeError,
            struct.error) as exc:
        raise CdrDecodeError(f'cannot decode {len(data)} bytes as {msgtype}: {exc}') from None
    surplus = len(data) - 4 - pos
    if surplus < 0:
        raise CdrDecodeError(f'{msgtype} message truncated: {len(data)} bytes, content needs '
                             f'{pos + 4}')
    if check_size and surplus > _PADDING_SLACK:
        estimate = fastcdr_estimated_size(message, msgtype, store)
        if len(data) > estimate + _PADDING_SLACK:
            raise CdrDecodeError(
                f'{msgtype} message has {surplus} bytes after its content ({len(data)} bytes, '
                f'content {pos + 4}, Fast CDR estimate {estimate}): wrong type or corrupt data')
    return message


def fastcdr_estimated_size(msg, msgtype=None, typestore=None):
    """
    Return the serialized length rclpy / rmw_fastrtps report for ``msg`` (header included).

    This is ``4 + get_serialized_size_<type>(msg, 0)`` of ``rosidl_typesupport_fastrtps_c``:
    like the real CDR size, except that the alignment of a sequence's element type is counted
    even when the sequence is empty.
    """
    store = typestore or jazzy_typestore()
    return 4 + _estimate_struct(store, msgtype or msg.__msgtype__, msg, 0)


def _align(pos, size):
    """Return the padding Fast CDR inserts at ``pos`` before an item of ``size`` bytes."""
    return (size - pos % size) % size if size > 1 else 0


def _estimate_struct(store, typename, msg, pos):
    """Advance ``pos`` over the fields of ``msg`` as the Fast CDR size estimate does."""
    for name, desc in store.fielddefs[typename][1]:
        pos = _estimate_field(store, desc, getattr(msg, name), pos)
    return pos


def _estimate_field(store, desc, value, pos):
    """Advance ``pos`` over one field (or one array/sequence element) of type ``desc``."""
    kind, spec = desc
    if kind == Nodetype.NAME:
        return _estimate_struct(store, spec, value, pos)
    if kind == Nodetype.BASE:
        if spec[0] == 'string':
            return pos + _align(pos, 4) + 4 + len(value.encode()) + 1
        size = _PRIMITIVE_SIZE[spec[0]]
        return pos + _align(pos, size) + size
    subdesc, length = spec
    if kind == Nodetype.SEQUENCE:
        pos += _align(pos, 4) + 4
        length = len(value)
    if subdesc[0] == Nodetype.BASE and subdesc[1][0] != 'string':
        size = _PRIMITIVE_SIZE[subdesc[1][0]]
        return pos + _align(pos, size) + length * size
    for item in value:
        pos = _estimate_field(store, subdesc, item, pos)
    return pos
