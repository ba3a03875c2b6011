"""
Read rosbag2 bags (MCAP or sqlite3; any metadata version rosbags reads) without ROS.

Messages come out in bag time order, decoded with :func:`~.typestore.decode_cdr`, which
also accepts the Fast CDR bytes of messages with empty ``float64[]`` arrays that real
``ros2 bag record`` recordings contain and that rosbags' own deserializer rejects.  Types not
in the Jazzy typestore are taken from the message definitions stored in the bag.

Every problem (missing path, a folder that is not a bag, an interrupted recording, a corrupt
file, undecodable message) raises :class:`~.typestore.BagError` with a one-line message.
"""

from pathlib import Path
from typing import NamedTuple

from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.metadata import dump_qos_v9
import yaml

from .typestore import (
    BagError, decode_cdr, has_type, jazzy_typestore, new_jazzy_typestore,
    register_message_definition,
)

__all__ = ['BagMessage', 'BagReader', 'BagTopic', 'bag_summary', 'open_bag', 'read_messages']

_STORAGE_BY_SUFFIX = {'.mcap': 'mcap', '.db3': 'sqlite3'}
_DEFINITION_ENCODINGS = {MessageDefinitionFormat.MSG: 'ros2msg',
                         MessageDefinitionFormat.IDL: 'ros2idl'}
_INTERRUPTED_HINTS = ('magic', 'footer', 'summary', 'empty', 'truncated', 'unexpected end')


class BagTopic(NamedTuple):
    """One topic of a bag."""

    name: str
    msgtype: str
    message_count: int
    offered_qos_profiles: list
    type_description_hash: str


class BagMessage(NamedTuple):
    """One message: ``(topic, msgtype, timestamp_ns, msg)`` with ``msg`` a rosbags object."""

    topic: str
    msgtype: str
    timestamp_ns: int
    msg: object


class BagReader:
    """
    An open bag; use as a context manager or call :meth:`close`.

    ``path`` is a bag directory (with ``metadata.yaml``) or a single ``.mcap`` / ``.db3``
    file.  Attributes: ``path``, ``storage`` (``'mcap'`` or ``'sqlite3'``), ``topics``
    (name -> :class:`BagTopic`), ``message_count``, ``start_ns`` / ``end_ns`` (first and
    last message timestamp, 0 for an empty bag), ``duration_ns``, ``custom_data`` (dict),
    ``version`` (metadata version, ``None`` for a bare file) and ``ros_distro``.
    """

    def __init__(self, path, typestore=None):
        self.path = Path(path)
        self.storage, self.version = _check_bag_path(self.path)
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except Exception as exc:
            raise BagError(_read_error(self.path, exc)) from None
        try:
            self._load_info(typestore)
        except BagError:
            self.close()
            raise

    def _load_info(self, typestore):
        reader = self._reader
        self.message_count = reader.message_count
        if self.message_count:
            self.start_ns = reader.start_time
            self.end_ns = reader.end_time - 1
        else:
            self.start_ns = self.end_ns = 0
        self.duration_ns = self.end_ns - self.start_ns
        meta = reader.storage.metadata
        self.custom_data = dict(meta.custom or {})
        self.ros_distro = meta.ros_distro
        self.topics = {}
        for name, info in sorted(reader.topics.items()):
            conn = info.connections[0]
            self.topics[name] = BagTopic(
                name, info.msgtype or conn.msgtype, info.msgcount,
                dump_qos_v9(conn.ext.offered_qos_profiles), conn.digest)
        store = typestore or jazzy_typestore()
        missing = {c.msgtype: c for c in reader.connections if not has_type(c.msgtype, store)}
        if missing:
            store = new_jazzy_typestore() if typestore is None else typestore
            for msgtype, conn in sorted(missing.items()):
                encoding = _DEFINITION_ENCODINGS.get(conn.msgdef.format)
                if encoding is None:
                    raise BagError(f'bag {self.path}: type {msgtype} is neither a ROS 2 Jazzy '
                                   f'type nor defined in the bag')
                register_message_definition(store, msgtype, conn.msgdef.data, encoding)
        self.typestore = store

    def raw_messages(self, topics=None):
        """
        Yield ``(topic, msgtype, timestamp_ns, raw_cdr)`` in bag time order.

        ``topics`` (an iterable of names, or one name) restricts the output; naming a topic
        the bag does not have raises :class:`BagError`.
        """
        connections = self._connections(topics)
        try:
            for conn, timestamp, data in self._reader.messages(connections=connections):
                yield conn.topic, conn.msgtype, timestamp, data
        except BagError:
            raise
        except Exception as exc:
            raise BagError(_read_error(self.path, exc)) from None

    def messages(self, topics=None):
        """Yield :class:`BagMessage` tuples in bag time order (see :meth:`raw_messages`)."""
        for topic, msgtype, timestamp, data in self.raw_messages(topics):
            try:
                msg = decode_cdr(data, msgtype, self.typestore)
            except BagError as exc:
                raise BagError(f'bag {self.path}: message of {topic} at {timestamp} ns: '
                               f'{exc}') from None
            yield BagMessage(topic, msgtype, timestamp, msg)

    def summary(self):
        """Return the dict of :func:`bag_summary`."""
        return {
            'path': str(self.path),
            'storage': self.storage,
            'version': self.version,
            'ros_distro': self.ros_distro,
            'message_count': self.message_count,
            'start_ns': self.start_ns,
            'end_ns': self.end_ns,
            'duration': self.duration_ns * 1e-9,
            'duration_ns': self.duration_ns,
            'duration_s': self.duration_ns * 1e-9,
            'topics': list(self.topics),
            'types': {t.name: t.msgtype for t in self.topics.values()},
            'counts': {t.name: t.message_count for t in self.topics.values()},
            'qos': {t.name: t.offered_qos_profiles for t in self.topics.values()},
            'type_hashes': {t.name: t.type_description_hash for t in self.topics.values()},
            'custom_data': dict(self.custom_data),
        }

    def close(self):
        """Close the bag (idempotent)."""
        reader, self._reader = getattr(self, '_reader', None), None
        if reader is not None and reader.is_open:
            reader.close()

    def __enter__(self):
        """Return the open reader."""
        return self

    def __exit__(self, exc_type, exc_value, traceback):
        """Close the bag."""
        self.close()
        return False

    def _connections(self, topics):
        if self._reader is None:
            raise BagError(f'bag {self.path} is closed')
        if topics is None:
            return list(self._reader.connections)
        wanted = {topics} if isinstance(topics, str) else set(topics)
        unknown = sorted(wanted - set(self.topics))
        if unknown:
            raise BagError(f'bag {self.path} has no topic {", ".join(unknown)} (it has '
                           f'{", ".join(self.topics) or "no topics"})')
        return [c for c in self._reader.connections if c.topic in wanted]


def open_bag(path, typestore=None):
    """Open the bag at ``path`` for reading; return a :class:`BagReader`."""
    return BagReader(path, typestore)


def read_messages(path, topics=None, typestore=None):
    """Yield ``(topic, msgtype, bag_timestamp_ns, msg)`` of the bag at ``path`` in time order."""
    with BagReader(path, typestore) as bag:
        yield from bag.messages(topics)


def bag_summary(path):
    """
    Describe the bag at ``path`` without reading its messages.

    Returns a dict with ``path``, ``storage``, ``version``, ``ros_distro``,
    ``message_count``, ``start_ns``, ``end_ns`` (first / last message), ``duration``
    (seconds, same as ``duration_s``), ``duration_ns``,
    ``topics`` (sorted names), ``types`` / ``counts`` / ``qos`` / ``type_hashes``
    (per topic) and ``custom_data``.
    """
    with BagReader(path) as bag:
        return bag.summary()


def _check_bag_path(path):
    """Return ``(storage, metadata_version)`` of a bag path, or raise a clear BagError."""
    if not path.exists():
        raise BagError(f'no bag at {path}: the path does not exist')
    if path.is_file():
        storage = _STORAGE_BY_SUFFIX.get(path.suffix)
        if storage is None:
            raise BagError(f'{path} is not a bag: expected a bag directory or a .mcap / .db3 '
                           f'file')
        return storage, None
    if not path.is_dir():
        raise BagError(f'{path} is not a bag: not a directory or regular file')
    meta_path = path / 'metadata.yaml'
    storage_files = sorted(p.name for p in path.iterdir() if p.suffix in _STORAGE_BY_SUFFIX)
    if not meta_path.is_file():
        if storage_files:
            raise BagError(f'{path} has no metadata.yaml, only {", ".join(storage_files)}: '
                           f'probably an interrupted recording; run "bag_tools repair {path}"')
        raise BagError(f'{path} is not a bag: no metadata.yaml and no .mcap / .db3 file')
    try:
        info = yaml.safe_load(meta_path.read_text(encoding='utf-8'))
        info = info['rosbag2_bagfile_information']
        return info['storage_identifier'], int(info['version'])
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError,
            ValueError) as exc:
        raise BagError(f'{path} is not a readable bag: bad metadata.yaml '
                       f'({type(exc).__name__}: {exc})'.replace('\n', ' ')) from None


def _read_error(path, exc):
    """Return a one-line message for an exception raised while reading ``path``."""
    text = ' '.join(str(exc).split()) or type(exc).__name__
    message = f'cannot read bag {path}: {text}'
    if any(hint in text.lower() for hint in _INTERRUPTED_HINTS):
        message += f' (an interrupted recording? run "bag_tools repair {path}")'
    return message
