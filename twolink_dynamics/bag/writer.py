"""
Write ROS 2 Jazzy rosbag2 bags (metadata version 9, MCAP storage) without ROS.

The ``mcap`` library writes the file as rosbag2 does (``ros2`` profile, ``ros2msg`` schemas,
QoS and type hash in the channel metadata, a ``rosbag2`` metadata record).
:meth:`BagWriter.flush` puts everything on disk and refreshes a provisional ``metadata.yaml``,
so ``repair_bag`` recovers it after a SIGKILL.  sqlite3 bags are read, not
written: rosbags' public ``Writer`` commits them only on close.
"""

import errno
import fcntl
import os
from pathlib import Path
import shutil
import threading
import time
from typing import Any, Mapping, Optional

from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.interfaces import (
    Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime,
)
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys.store import Typestore
import yaml

from .typestore import BagError, encode_cdr, jazzy_typestore, message_definition

__all__ = ['BagWriter', 'STORAGE_EXTENSIONS', 'build_metadata', 'is_bag_dir', 'metadata_text',
           'qos_profiles_yaml', 'read_metadata_yaml', 'write_metadata_yaml']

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


def build_metadata(storage: str, files: list[tuple], topics: list[dict],
                   custom_data: Optional[Mapping[str, str]] = None) -> dict:
    """
    Return the ``rosbag2_bagfile_information`` dict of a version-9 metadata.yaml.

    ``files``: ``(name, first_ns, last_ns, message_count)``; ``topics``: dicts with ``name``,
    ``type``, ``offered_qos_profiles`` (a list, as ``dump_qos_v9`` gives it),
    ``type_description_hash``, ``message_count`` and optionally ``serialization_format``.
    """
    used = [f for f in files if f[3]]
    start = min((f[1] for f in used), default=0)
    end = max((f[2] for f in used), default=0)
    entries = [{'topic_metadata': {
        'name': t['name'], 'type': t['type'],
        'serialization_format': t.get('serialization_format', 'cdr'),
        'offered_qos_profiles': list(t.get('offered_qos_profiles') or []),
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
        p.suffix in STORAGE_EXTENSIONS.values() for p in path.iterdir() if p.is_file()))


class BagWriter:
    """
    Write one rosbag2 bag with MCAP storage; a context manager.

    The directory ``path`` is created at once; a bag there is replaced only with
    ``overwrite`` (what is neither a bag nor an empty directory never is).  ``custom_data``
    (str -> str) goes into metadata.yaml.  :meth:`write` flushes when ``flush_interval``
    seconds (``None``: never) have passed since the last flush; a flush and the close fsync
    with ``fsync``.  Failures raise :class:`BagError` naming the bag; after a write error
    (e.g. a full disk) only :meth:`close` is left, which releases the file.  Thread-safe.
    """

    def __init__(self, path: os.PathLike, overwrite: bool = False,
                 custom_data: Optional[Mapping[str, str]] = None, *,
                 flush_interval: Optional[float] = 0.5, fsync: bool = True,
                 typestore: Optional[Typestore] = None):
        self.path = Path(path)
        self.flush_interval, self.fsync = flush_interval, fsync
        self.typestore = typestore or jazzy_typestore()
        self._topics, self._counts, self._schemas, self._custom_data = {}, {}, {}, {}
        self._first_ns, self._last_ns = 2**63 - 1, 0
        self._failed, self._closed, self._lock = None, False, threading.RLock()
        for key, value in (custom_data or {}).items():
            self.set_custom_data(key, value)
        try:
            self._prepare_path(overwrite)
            self.path.mkdir(parents=True)
            self._file = open(self.storage_file, 'xb')
            fcntl.flock(self._file, fcntl.LOCK_EX | fcntl.LOCK_NB)  # repair_bag keeps off it
        except OSError as exc:
            raise BagError(f'cannot create bag {self.path}: {_reason(exc)}') from None
        self._mcap = McapWriter(self._file, compression=CompressionType.NONE)
        self._mcap.start('ros2')  # into the chunk buffer: the flush writes it
        self._last_flush = time.monotonic()
        try:
            self.flush()
        except BagError:
            self.abort()
            raise

    @property
    def storage_file(self) -> Path:
        """Path of the storage file, ``<bag>/<name>.mcap``."""
        return self.path / f'{self.path.name}.mcap'

    @property
    def message_counts(self) -> dict[str, int]:
        """Topic name -> number of messages written so far."""
        return dict(self._counts)

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one custom_data entry (both strings); allowed until :meth:`close`."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise BagError(f'custom_data of bag {self.path} must map str to str, got '
                           f'{key!r}: {value!r}')
        with self._lock:
            self._custom_data[key] = value

    def add_topic(self, name: str, msgtype: str, offered_qos_profiles: str = '', *,
                  msgdef: Optional[str] = None, type_hash: Optional[str] = None) -> None:
        """
        Register topic ``name`` of type ``msgtype`` before writing to it.

        ``offered_qos_profiles`` is the YAML text rosbag2 stores (:func:`qos_profiles_yaml`).
        Definition (ros2msg or ros2idl text) and RIHS01 hash come from the typestore unless
        given.
        """
        with self._lock:
            self._check_open()
            if name in self._topics:
                raise BagError(f'topic {name!r} was already added to bag {self.path}')
            qos_text = offered_qos_profiles or ''
            try:
                profiles = parse_qos(qos_text)
            except Exception as exc:
                raise BagError(f'invalid offered_qos_profiles for topic {name!r} of bag '
                               f'{self.path}: {exc!r}') from None
            if msgdef is None or type_hash is None:
                text, rihs01 = message_definition(msgtype, self.typestore)
                msgdef = text if msgdef is None else msgdef
                type_hash = rihs01 if type_hash is None else type_hash
            try:  # a chunk that fills up is written out here too
                if msgtype not in self._schemas:
                    encoding = 'ros2idl' if msgdef.startswith('=' * 80 + '\nIDL: ') \
                        else 'ros2msg'
                    self._schemas[msgtype] = self._mcap.register_schema(msgtype, encoding,
                                                                        msgdef.encode())
                channel = self._mcap.register_channel(name, 'cdr', self._schemas[msgtype], {
                    'offered_qos_profiles': qos_text, 'topic_type_hash': type_hash})
            except OSError as exc:
                self._fail(exc, f'add topic {name!r} to')
            self._topics[name], self._counts[name] = (msgtype, profiles, type_hash, channel), 0

    def write(self, topic: str, timestamp_ns: int, raw_cdr: bytes,
              publish_time_ns: Optional[int] = None) -> None:
        """Write one serialized (CDR) message of ``topic`` at bag time ``timestamp_ns``."""
        with self._lock:
            self._check_open()
            channel = self._topic(topic)[3]
            if isinstance(timestamp_ns, bool) or not isinstance(timestamp_ns, int) \
                    or timestamp_ns < 0:
                raise BagError(f'invalid timestamp {timestamp_ns!r} for bag {self.path}: '
                               f'expected integer nanoseconds >= 0')
            try:
                self._mcap.add_message(channel, timestamp_ns, bytes(raw_cdr), timestamp_ns
                                       if publish_time_ns is None else publish_time_ns)
            except OSError as exc:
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
                self._mcap.flush()  # ends the chunk and writes it out
                self._sync()
                write_metadata_yaml(self.path, self._metadata())
            except OSError as exc:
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
                self._mcap.flush()  # as rosbag2: the rosbag2 record after the last chunk
                self._mcap.add_metadata('rosbag2', {
                    'serialized_metadata': metadata_text(info).strip()})
                self._mcap.finish()
                self._sync()
                self._file.close()
                write_metadata_yaml(self.path, info)
            except OSError as exc:
                self._failed = exc
                self.abort()
                raise BagError(f'cannot finish bag {self.path}: {_reason(exc)}') from None

    def abort(self) -> None:
        """Release the file without writing the summary (the bag then needs repair)."""
        with self._lock:
            self._closed = True
            file, self._file = self._file, None
            try:
                if file is not None:
                    file.close()
            except OSError:  # an unflushable file (full disk) is closed all the same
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

    def _sync(self):
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())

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
        if exc.errno == errno.ENOSPC:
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
        return build_metadata('mcap', files, topics, self._custom_data)


def _reason(exc):
    """Return a short text of an OSError (strerror and file) or any other exception."""
    if isinstance(exc, OSError) and exc.strerror:
        return f'{exc.strerror}: {exc.filename}' if exc.filename else exc.strerror
    return str(exc) or type(exc).__name__
