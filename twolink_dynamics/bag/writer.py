"""
Write ROS 2 Jazzy rosbag2 bags (metadata version 9) without ROS.

MCAP storage is written with the ``mcap`` library as rosbag2 writes it (``ros2`` profile,
``ros2msg`` schemas, QoS and type hash in the channel metadata, a ``rosbag2`` metadata
record); sqlite3 storage with rosbags' ``Writer``.  :meth:`BagWriter.flush` puts everything
on disk and refreshes a provisional ``metadata.yaml``, so ``repair_bag`` recovers it after a
SIGKILL.
"""

import errno
import json
import os
from pathlib import Path
import shutil
import sqlite3
import threading
import time
from typing import Any, Mapping, Optional

from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.interfaces import (
    Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys.store import Typestore
import yaml

from .typestore import BagError, encode_cdr, jazzy_typestore, message_definition

__all__ = ['BagWriter', 'INFINITE_DURATION', 'STORAGE_EXTENSIONS', 'build_metadata',
           'finish_mcap', 'is_bag_dir', 'metadata_text', 'qos_profiles_yaml',
           'read_metadata_yaml', 'to_custom_data', 'write_metadata_yaml']

#: rosbag2 storage identifier -> storage file extension.
STORAGE_EXTENSIONS = {'mcap': '.mcap', 'sqlite3': '.db3'}

#: RMW_DURATION_INFINITE as rmw reports it for a publisher's deadline, lifespan and lease.
INFINITE_DURATION = QosTime(sec=9223372036, nsec=854775807)

#: ``ros_distro`` of metadata.yaml: $ROS_DISTRO as rosbag2 writes it, else jazzy.
ROS_DISTRO = os.environ.get('ROS_DISTRO') or 'jazzy'


def qos_profiles_yaml(reliability: str = 'reliable', durability: str = 'volatile',
                      history: str = 'keep_last', depth: int = 10) -> str:
    """
    Return one offered QoS profile as rosbag2 Jazzy serializes it (YAML text).

    ``ros2 bag record`` stores what discovery reports: for Fast DDS ``history: unknown`` and
    ``depth: 0``.
    """
    policies = []
    for key, enum, value in (('history', QosHistory, history),
                             ('reliability', QosReliability, reliability),
                             ('durability', QosDurability, durability)):
        choices = {name.lower(): member for name, member in enum.__members__.items()}
        if not isinstance(value, str) or value not in choices:
            raise BagError(f'invalid QoS {key} {value!r}; expected one of {", ".join(choices)}')
        policies.append(choices[value])
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
        raise BagError(f'invalid QoS depth {depth!r}; expected an integer >= 0')
    qos = Qos(policies[0], depth, *policies[1:], INFINITE_DURATION, INFINITE_DURATION,
              QosLiveliness.AUTOMATIC, INFINITE_DURATION, False)
    return yaml.safe_dump(dump_qos_v9([qos]), sort_keys=False).strip()


def to_custom_data(values: Mapping[str, Any], prefix: str = '') -> dict[str, str]:
    """Turn run parameters into ``custom_data``: strings as they are, the rest as JSON."""
    return {f'{prefix}{key}': value if isinstance(value, str) else
            json.dumps(value, sort_keys=True) for key, value in values.items()}


def build_metadata(storage: str, files: list[tuple], topics: list[dict],
                   custom_data: Optional[Mapping[str, str]] = None) -> dict:
    """
    Return the ``rosbag2_bagfile_information`` dict of a version-9 metadata.yaml.

    ``files``: ``(name, first_ns, last_ns, message_count)``; ``topics``: dicts with ``name``,
    ``type``, ``offered_qos_profiles`` (YAML text or list), ``type_description_hash``,
    ``message_count`` and optionally ``serialization_format``.
    """
    used = [f for f in files if f[3]]
    start = min((f[1] for f in used), default=0)
    end = max((f[2] for f in used), default=0)
    entries = [{'topic_metadata': {
        'name': t['name'], 'type': t['type'],
        'serialization_format': t.get('serialization_format', 'cdr'),
        'offered_qos_profiles': _profile_list(t.get('offered_qos_profiles')),
        'type_description_hash': t.get('type_description_hash', ''),
    }, 'message_count': t['message_count']} for t in topics]
    return {
        'version': 9, 'storage_identifier': storage,
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f[3] for f in files),
        'topics_with_message_count': entries,
        'compression_format': '', 'compression_mode': '',
        'relative_file_paths': [f[0] for f in files],
        'files': [{'path': name,
                   'starting_time': {'nanoseconds_since_epoch': first if count else 0},
                   'duration': {'nanoseconds': last - first if count else 0},
                   'message_count': count} for name, first, last, count in files],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ROS_DISTRO,
    }


def _profile_list(qos):
    """Return offered QoS profiles given as YAML text (or as a list already) as a list."""
    return (yaml.safe_load(qos) or []) if isinstance(qos, str) else list(qos or [])


def metadata_text(info: dict) -> str:
    """Return ``info`` as the YAML text rosbag2 stores (block style, keys in order)."""
    return yaml.safe_dump(info, default_flow_style=False, sort_keys=False, width=1 << 30)


def read_metadata_yaml(bag_dir: os.PathLike, strict: bool = False) -> dict:
    """
    Return the ``rosbag2_bagfile_information`` of ``bag_dir/metadata.yaml``.

    An unreadable or malformed file gives ``{}``, or with ``strict`` a :class:`BagError`.
    """
    try:
        text = (Path(bag_dir) / 'metadata.yaml').read_text(encoding='utf-8')
        info = yaml.safe_load(text)['rosbag2_bagfile_information']
        if not isinstance(info, dict):
            raise TypeError(f'rosbag2_bagfile_information is a {type(info).__name__}')
        return info
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError) as exc:
        if not strict:
            return {}
        raise BagError(f'{bag_dir} is not a readable bag: bad metadata.yaml '
                       f'({type(exc).__name__}: {exc})'.replace('\n', ' ')) from None


def write_metadata_yaml(bag_dir: os.PathLike, info: dict) -> None:
    """Write ``{'rosbag2_bagfile_information': info}`` to ``bag_dir/metadata.yaml`` atomically."""
    path = Path(bag_dir) / 'metadata.yaml'
    tmp = path.with_name('metadata.yaml.tmp')
    tmp.write_text(metadata_text({'rosbag2_bagfile_information': info}), encoding='utf-8')
    os.replace(tmp, path)


def is_bag_dir(path: os.PathLike) -> bool:
    """Tell whether directory ``path`` holds a bag (metadata.yaml or a storage file)."""
    path = Path(path)
    return path.is_dir() and ((path / 'metadata.yaml').exists() or any(
        p.suffix in ('.mcap', '.db3') for p in path.iterdir() if p.is_file()))


def finish_mcap(writer: McapWriter, info: dict) -> None:
    """End an MCAP file as rosbag2 does: the ``rosbag2`` record after the last chunk."""
    writer.flush()
    writer.add_metadata('rosbag2', {'serialized_metadata': metadata_text(info).strip()})
    writer.finish()


class _McapStorage:
    """An MCAP file written with the ``mcap`` library (uncompressed chunks, as rosbag2)."""

    def __init__(self, path):
        self.file = open(path, 'xb')
        self.mcap = McapWriter(self.file, compression=CompressionType.NONE)
        self.mcap.start('ros2')
        self.schemas = {}

    def add_topic(self, name, msgtype, msgdef, type_hash, qos_text, profiles):
        if msgtype not in self.schemas:
            encoding = 'ros2idl' if msgdef.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
            self.schemas[msgtype] = self.mcap.register_schema(msgtype, encoding,
                                                              msgdef.encode())
        return self.mcap.register_channel(name, 'cdr', self.schemas[msgtype], {
            'offered_qos_profiles': qos_text, 'topic_type_hash': type_hash})

    def write(self, channel, timestamp_ns, raw_cdr):
        self.mcap.add_message(channel, timestamp_ns, bytes(raw_cdr), timestamp_ns)

    def flush(self, fsync):
        self.mcap.flush()
        if fsync:
            os.fsync(self.file.fileno())

    def close(self, info):
        finish_mcap(self.mcap, info)
        self.file.close()

    def abort(self):
        self.file.close()


class _Sqlite3Storage:
    """A db3 file written with rosbags' ``Writer``; a flush commits its transaction."""

    def __init__(self, bag_dir):
        self.rosbag = Writer(bag_dir, version=9, storage_plugin=StoragePlugin.SQLITE3)
        self.rosbag.open()

    def add_topic(self, name, msgtype, msgdef, type_hash, qos_text, profiles):
        conn = self.rosbag.add_connection(name, msgtype, msgdef=msgdef, rihs01=type_hash,
                                          offered_qos_profiles=profiles)
        # rosbags re-dumps the QoS with sorted keys; rosbag2 stores the text as given
        self.rosbag.storage.conn.execute(
            'UPDATE topics SET offered_qos_profiles = ? WHERE id = ?', (qos_text, conn.id))
        return conn

    def write(self, conn, timestamp_ns, raw_cdr):
        self.rosbag.write(conn, timestamp_ns, raw_cdr)

    def flush(self, fsync):
        self.rosbag.storage.conn.commit()  # sqlite syncs the file on commit

    def close(self, info):
        for key, value in (info['custom_data'] or {}).items():  # into the db3 metadata table
            self.rosbag.set_custom_data(key, value)
        self.rosbag.close()

    def abort(self):
        self.rosbag.abort()


class BagWriter:
    """
    Write one rosbag2 bag (``storage`` ``'mcap'`` or ``'sqlite3'``); a context manager.

    The directory ``path`` is created at once; a bag there is replaced only with
    ``overwrite`` (what is neither a bag nor an empty directory never is).  ``custom_data``
    (str -> str, see :func:`to_custom_data`) goes into metadata.yaml.  :meth:`write` flushes
    when ``flush_interval`` seconds (``None``: never) have passed since the last flush, and a
    flush fsyncs with ``fsync``.  Failures raise :class:`BagError` naming the bag; after a
    write error (e.g. a full disk) only :meth:`close` is left, which releases the file.
    Thread-safe.
    """

    def __init__(self, path: os.PathLike, storage: str = 'mcap', overwrite: bool = False,
                 custom_data: Optional[Mapping[str, str]] = None, *,
                 flush_interval: Optional[float] = 0.5, fsync: bool = True,
                 typestore: Optional[Typestore] = None):
        self.path = Path(path)
        if storage not in STORAGE_EXTENSIONS:
            raise BagError(f'unknown bag storage {storage!r} for {self.path}; expected '
                           f'{" or ".join(STORAGE_EXTENSIONS)}')
        self.storage, self.flush_interval, self.fsync = storage, flush_interval, fsync
        self.typestore = typestore or jazzy_typestore()
        self._topics, self._counts, self._custom_data = {}, {}, {}
        self._first_ns, self._last_ns = 2**63 - 1, 0
        self._failed, self._closed, self._lock = None, False, threading.RLock()
        for key, value in (custom_data or {}).items():
            self.set_custom_data(key, value)
        self._storage = None
        try:
            self._prepare_path(overwrite)
            if storage == 'mcap':
                self.path.mkdir(parents=True)
                self._storage = _McapStorage(self.storage_file)
            else:
                self._storage = _Sqlite3Storage(self.path)
        except (OSError, WriterError, sqlite3.Error) as exc:
            raise BagError(f'cannot create bag {self.path}: {_reason(exc)}') from None
        self._last_flush = time.monotonic()
        try:
            self.flush()
        except BagError:
            self.abort()
            raise

    @property
    def storage_file(self) -> Path:
        """Path of the storage file (``<bag>/<name>.mcap`` or ``.db3``)."""
        return self.path / f'{self.path.name}{STORAGE_EXTENSIONS[self.storage]}'

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> message type of every topic added so far."""
        return {name: topic[0] for name, topic in self._topics.items()}

    @property
    def message_counts(self) -> dict[str, int]:
        """Topic name -> number of messages written so far."""
        return dict(self._counts)

    @property
    def custom_data(self) -> dict[str, str]:
        """Return a copy of the custom_data that goes into metadata.yaml."""
        return dict(self._custom_data)

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one custom_data entry (both strings); allowed until :meth:`close`."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise BagError(f'custom_data of bag {self.path} must map str to str, got '
                           f'{key!r}: {value!r} (use to_custom_data)')
        with self._lock:
            self._custom_data[key] = value

    def add_topic(self, name: str, msgtype: str, offered_qos_profiles: str = '', *,
                  msgdef: Optional[str] = None, type_hash: Optional[str] = None) -> None:
        """
        Register topic ``name`` of type ``msgtype`` before writing to it.

        ``offered_qos_profiles`` is the YAML text rosbag2 stores (:func:`qos_profiles_yaml`).
        Definition (ros2msg text) and RIHS01 hash come from the typestore unless given.
        """
        with self._lock:
            self._check_open()
            if name in self._topics:
                raise BagError(f'topic {name!r} was already added to bag {self.path}')
            qos_text = offered_qos_profiles or ''
            if not isinstance(qos_text, str):
                raise BagError(f'offered_qos_profiles of {name!r} must be YAML text')
            try:
                profiles = parse_qos(qos_text)
            except Exception as exc:
                raise BagError(f'invalid offered_qos_profiles for topic {name!r} of bag '
                               f'{self.path}: {exc!r}') from None
            if msgdef is None or type_hash is None:
                text, rihs01 = message_definition(msgtype, self.typestore)
                msgdef = text if msgdef is None else msgdef
                type_hash = rihs01 if type_hash is None else type_hash
            try:
                channel = self._storage.add_topic(name, msgtype, msgdef, type_hash, qos_text,
                                                  profiles)
            except (OSError, WriterError, sqlite3.Error) as exc:
                raise BagError(f'cannot add topic {name!r} to bag {self.path}: {exc}') from None
            self._topics[name], self._counts[name] = (msgtype, profiles, type_hash, channel), 0

    def write(self, topic: str, timestamp_ns: int, raw_cdr: bytes) -> None:
        """Write one serialized (CDR) message of ``topic`` at bag time ``timestamp_ns``."""
        with self._lock:
            self._check_open()
            channel = self._topic(topic)[3]
            if isinstance(timestamp_ns, bool) or not isinstance(timestamp_ns, int) \
                    or timestamp_ns < 0:
                raise BagError(f'invalid timestamp {timestamp_ns!r} for bag {self.path}: '
                               f'expected integer nanoseconds >= 0')
            try:
                self._storage.write(channel, timestamp_ns, raw_cdr)
            except (OSError, sqlite3.Error) as exc:
                self._fail(exc, 'write to')
            self._counts[topic] += 1
            self._first_ns = min(self._first_ns, timestamp_ns)
            self._last_ns = max(self._last_ns, timestamp_ns)
            if self.flush_interval is not None and \
                    time.monotonic() - self._last_flush >= self.flush_interval:
                self.flush()

    def write_message(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Serialize rosbags message ``msg`` with the typestore and :meth:`write` it."""
        self.write(topic, timestamp_ns, encode_cdr(msg, self._topic(topic)[0], self.typestore))

    def flush(self) -> None:
        """Put everything written so far on disk and refresh the provisional metadata.yaml."""
        with self._lock:
            self._check_open()
            try:
                self._storage.flush(self.fsync)
                write_metadata_yaml(self.path, self._metadata())
            except (OSError, sqlite3.Error) as exc:
                self._fail(exc, 'flush')
            self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finish the bag (MCAP summary and index, final metadata.yaml); idempotent."""
        with self._lock:
            if self._closed:
                return
            if self._failed is not None:
                return self.abort()
            self._closed = True
            try:
                info = self._metadata()
                self._storage.close(info)
                write_metadata_yaml(self.path, info)
            except (OSError, sqlite3.Error) as exc:
                self._failed = exc
                self.abort()
                raise BagError(f'cannot finish bag {self.path}: {_reason(exc)}') from None

    def abort(self) -> None:
        """Release the file without writing the summary (the bag then needs repair)."""
        with self._lock:
            self._closed = True
            storage, self._storage = self._storage, None
            try:
                if storage is not None:
                    storage.abort()
            except Exception:  # an unflushable file (full disk) is closed all the same
                pass

    def __enter__(self) -> 'BagWriter':
        """Return the writer (already open)."""
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> bool:
        """Close the bag, also when the block raised (its data so far is kept)."""
        try:
            self.close()
        except BagError:
            if exc_type is None:
                raise
        return False

    def _topic(self, name):
        if name not in self._topics:
            raise BagError(f'topic {name!r} was not added to bag {self.path}')
        return self._topics[name]

    def _check_open(self):
        if self._closed:
            raise BagError(f'bag {self.path} is closed')
        if self._failed is not None:
            raise BagError(f'bag {self.path} failed earlier ({_reason(self._failed)}); '
                           f'close it and run repair_bag on it')

    def _fail(self, exc, action):
        self._failed = exc
        if getattr(exc, 'errno', None) == errno.ENOSPC or 'full' in str(exc).lower():
            raise BagError(f'disk full: cannot {action} bag {self.path} ({_reason(exc)}); '
                           f'messages flushed before can be recovered with repair_bag') from None
        raise BagError(f'cannot {action} bag {self.path}: {_reason(exc)}') from None

    def _prepare_path(self, overwrite):
        path = self.path
        if path.is_dir() and not any(path.iterdir()):
            path.rmdir()
        elif path.exists() or path.is_symlink():
            if not is_bag_dir(path):
                raise BagError(f'{path} exists and is not a bag; not touching it')
            if not overwrite:
                raise BagError(f'{path} already holds a bag; pass overwrite=True to replace it')
            shutil.rmtree(path)

    def _metadata(self):
        files = [(self.storage_file.name, self._first_ns, self._last_ns,
                  sum(self._counts.values()))]
        topics = [{'name': name, 'type': msgtype, 'offered_qos_profiles': dump_qos_v9(profiles),
                   'type_description_hash': type_hash, 'message_count': self._counts[name]}
                  for name, (msgtype, profiles, type_hash, _) in self._topics.items()]
        return build_metadata(self.storage, files, topics, self._custom_data)


def _reason(exc):
    """Return a short text of an OSError (strerror and file) or any other exception."""
    if isinstance(exc, OSError) and exc.strerror:
        return f'{exc.strerror}: {exc.filename}' if exc.filename else exc.strerror
    return str(exc) or type(exc).__name__
