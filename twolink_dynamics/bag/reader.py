"""
Read rosbag2 bags (MCAP or sqlite3, any metadata version rosbags reads) without ROS.

rosbags' ``AnyReader`` reads the bag and builds its types from the definitions stored in it
(checked against the stored type hashes; the Jazzy typestore for a bag without).  Messages
come in bag time order, decoded with :func:`~.typestore.decode_cdr`, which also takes the
Fast CDR bytes of real ``ros2 bag record`` recordings.  Every problem raises
:class:`~.typestore.BagError` with a one-line message.
"""

import os
from pathlib import Path
from typing import Iterable, Iterator, NamedTuple, Optional, Union

from rosbags.highlevel import AnyReader
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys.store import Typestore

from .typestore import BagError, decode_cdr, jazzy_typestore
from .writer import read_metadata_yaml, STORAGE_EXTENSIONS

__all__ = ['BagMessage', 'BagReader', 'BagTopic', 'read_messages']

_STORAGE_BY_SUFFIX = {suffix: storage for storage, suffix in STORAGE_EXTENSIONS.items()}
_INTERRUPTED_HINTS = ('magic', 'footer', 'summary', 'empty', 'truncated', 'unexpected end')

Topics = Union[str, Iterable[str], None]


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
    An open bag (a bag directory or a single ``.mcap`` / ``.db3`` file); a context manager.

    Attributes: ``path``, ``storage`` (``'mcap'`` / ``'sqlite3'``), ``topics`` (name ->
    :class:`BagTopic`), ``message_count``, ``start_ns`` / ``end_ns`` (first and last message,
    0 when empty), ``duration_ns``, ``custom_data``, ``version`` (``None`` for a bare file),
    ``ros_distro`` and ``typestore``.
    """

    def __init__(self, path: os.PathLike, typestore: Optional[Typestore] = None):
        self.path = Path(path)
        self.storage, self.version = _check_bag_path(self.path)
        try:  # types come from the definitions in the bag, else from ``typestore``
            self._reader = AnyReader([self.path],
                                     default_typestore=typestore or jazzy_typestore())
            self._reader.open()
        except Exception as exc:
            raise BagError(_read_error(self.path, exc)) from None
        reader, metadata = self._reader, self._reader.readers[0].storage.metadata
        self.typestore = reader.typestore
        self.message_count = reader.message_count
        self.start_ns = reader.start_time if self.message_count else 0
        self.end_ns = reader.end_time - 1 if self.message_count else 0
        self.duration_ns = self.end_ns - self.start_ns
        self.custom_data, self.ros_distro = dict(metadata.custom or {}), metadata.ros_distro
        self.topics = {name: BagTopic(name, info.msgtype or info.connections[0].msgtype,
                                      info.msgcount,
                                      dump_qos_v9(info.connections[0].ext.offered_qos_profiles),
                                      info.connections[0].digest)
                       for name, info in sorted(reader.topics.items())}

    def raw_messages(self, topics: Topics = None) -> Iterator[tuple[str, str, int, bytes]]:
        """Yield ``(topic, msgtype, timestamp_ns, raw_cdr)`` in bag time order."""
        connections = self._connections(topics)
        if not connections:  # no connections would mean all of them to rosbags
            return
        try:
            for conn, timestamp, data in self._reader.messages(connections=connections):
                yield conn.topic, conn.msgtype, timestamp, data
        except Exception as exc:
            raise BagError(_read_error(self.path, exc)) from None

    def messages(self, topics: Topics = None) -> Iterator[BagMessage]:
        """Yield :class:`BagMessage` tuples in bag time order, of ``topics`` (default all)."""
        for topic, msgtype, timestamp, data in self.raw_messages(topics):
            try:
                msg = decode_cdr(data, msgtype, self.typestore)
            except BagError as exc:
                raise BagError(f'bag {self.path}: message of {topic} at {timestamp} ns: '
                               f'{exc}') from None
            yield BagMessage(topic, msgtype, timestamp, msg)

    def close(self) -> None:
        """Close the bag (idempotent)."""
        reader, self._reader = getattr(self, '_reader', None), None
        if reader is not None and reader.stack is not None:
            reader.close()

    def __enter__(self) -> 'BagReader':
        """Return the open reader."""
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> bool:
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


def read_messages(path: os.PathLike, topics: Topics = None,
                  typestore: Optional[Typestore] = None) -> Iterator[BagMessage]:
    """Yield ``(topic, msgtype, bag_timestamp_ns, msg)`` of the bag at ``path`` in time order."""
    with BagReader(path, typestore) as bag:
        yield from bag.messages(topics)


def _check_bag_path(path):
    """Return ``(storage, metadata_version)`` of a bag path, or raise a clear BagError."""
    if not path.exists():
        raise BagError(f'no bag at {path}: the path does not exist')
    if path.is_file() and path.suffix in _STORAGE_BY_SUFFIX:
        return _STORAGE_BY_SUFFIX[path.suffix], None
    if not path.is_dir():
        raise BagError(f'{path} is not a bag: expected a bag directory or a .mcap / .db3 file')
    if not (path / 'metadata.yaml').is_file():
        storage_files = sorted(p.name for p in path.iterdir() if p.suffix in _STORAGE_BY_SUFFIX)
        if storage_files:
            raise BagError(f'{path} has no metadata.yaml, only {", ".join(storage_files)}: '
                           f'probably an interrupted recording; run "bag_tools repair {path}"')
        raise BagError(f'{path} is not a bag: no metadata.yaml and no .mcap / .db3 file')
    info = read_metadata_yaml(path, strict=True)
    try:
        return info['storage_identifier'], int(info['version'])
    except (KeyError, TypeError, ValueError) as exc:
        raise BagError(f'{path} is not a readable bag: bad metadata.yaml '
                       f'({type(exc).__name__}: {exc})') from None


def _read_error(path, exc):
    """Return a one-line message for an exception raised while reading ``path``."""
    text = ' '.join(str(exc).split()) or type(exc).__name__
    hint = any(word in text.lower() for word in _INTERRUPTED_HINTS)
    return f'cannot read bag {path}: {text}' + (
        f' (an interrupted recording? run "bag_tools repair {path}")' if hint else '')
