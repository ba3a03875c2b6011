"""
ROS 2 Jazzy message types from rosbags' typestore, and a CDR decoder for rclpy's bytes.

rclpy (rmw_fastrtps) sizes a serialized message with Fast CDR's *estimate*, which counts the
alignment of a sequence's element type even when the sequence is empty.  After an empty
``float64[]`` the buffer therefore ends in 4 to 12 bytes never written (8 for an effort-only
``sensor_msgs/msg/JointState``), and rosbags' ``deserialize_cdr`` rejects it.
:func:`decode_cdr` decodes with rosbags' deserializer and accepts up to that estimate
(:func:`fastcdr_estimated_size`) plus 3 bytes of padding; a wrong type or garbage still fails.
"""

import functools
import struct
from typing import Any, Optional

from rosbags.interfaces import Nodetype
from rosbags.serde import SerdeError
from rosbags.typesys import get_typestore, Stores
from rosbags.typesys.base import TypesysError
from rosbags.typesys.store import Typestore

__all__ = ['BagError', 'CdrDecodeError', 'decode_cdr', 'encode_cdr', 'fastcdr_estimated_size',
           'jazzy_typestore', 'message_class', 'message_definition']

#: Size in bytes of the primitive CDR types (as ``sizeof`` in the C type support).
_PRIMITIVE_SIZE = {'bool': 1, 'byte': 1, 'char': 1, 'int8': 1, 'uint8': 1, 'int16': 2, 'uint16': 2,
                   'int32': 4, 'uint32': 4, 'float32': 4, 'int64': 8, 'uint64': 8, 'float64': 8,
                   'float128': 16}

#: CDR encapsulation header -> little endian (plain CDR, the two ROS 2 uses).
_ENCAPSULATIONS = {b'\x00\x00': False, b'\x00\x01': True}

#: Surplus bytes after the content that any CDR stream may carry (padding to 4 bytes).
_PADDING_SLACK = 3


class BagError(Exception):
    """Any error of the bag layer: a clear one-line message that names the bag or file."""


class CdrDecodeError(BagError):
    """Serialized bytes that cannot be a message of the given type."""


@functools.lru_cache(maxsize=None)
def jazzy_typestore() -> Typestore:
    """Return the shared rosbags typestore of ROS 2 Jazzy (do not register types into it)."""
    return get_typestore(Stores.ROS2_JAZZY)


def message_class(msgtype: str, typestore: Optional[Typestore] = None) -> type:
    """Return the rosbags message class of ``msgtype``, e.g. to build a message to encode."""
    try:
        return (typestore or jazzy_typestore()).types[msgtype]
    except KeyError:
        raise BagError(f'unknown message type {msgtype!r}') from None


def message_definition(msgtype: str, typestore: Optional[Typestore] = None) -> tuple[str, str]:
    """Return ``(ros2msg_text, rihs01_hash)`` of ``msgtype`` as rosbag2 stores them."""
    store = typestore or jazzy_typestore()
    if msgtype not in store.fielddefs:
        raise BagError(f'unknown message type {msgtype!r}')
    return store.generate_msgdef(msgtype, ros_version=2)[0], store.hash_rihs01(msgtype)


def encode_cdr(msg: Any, msgtype: Optional[str] = None,
               typestore: Optional[Typestore] = None) -> bytes:
    """Serialize a rosbags message to little-endian CDR bytes, exactly as long as needed."""
    msgtype = msgtype or msg.__msgtype__
    try:
        return bytes((typestore or jazzy_typestore()).serialize_cdr(msg, msgtype))
    except (SerdeError, TypesysError, KeyError, AttributeError, TypeError, ValueError) as exc:
        raise BagError(f'cannot serialize a {msgtype!r} message: {exc}') from None


def decode_cdr(raw: bytes, msgtype: str, typestore: Optional[Typestore] = None) -> Any:
    """
    Decode CDR bytes (with their 4-byte encapsulation header) into a rosbags message.

    Bytes beyond the Fast CDR size estimate plus 3 raise :class:`CdrDecodeError`, as does
    undecodable content.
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
    if surplus > _PADDING_SLACK:
        estimate = fastcdr_estimated_size(message, msgtype, store)
        if len(data) > estimate + _PADDING_SLACK:
            raise CdrDecodeError(
                f'{msgtype} message has {surplus} bytes after its content ({len(data)} bytes, '
                f'content {pos + 4}, Fast CDR estimate {estimate}): wrong type or corrupt data')
    return message


def fastcdr_estimated_size(msg: Any, msgtype: Optional[str] = None,
                           typestore: Optional[Typestore] = None) -> int:
    """Return the length rclpy reports for ``msg``: ``4 + get_serialized_size_<type>``."""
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
        size = _PRIMITIVE_SIZE[subdesc[1][0]]  # aligned even when empty: the estimate's quirk
        return pos + _align(pos, size) + length * size
    for item in value:
        pos = _estimate_field(store, subdesc, item, pos)
    return pos
