"""
Write ROS 2 Jazzy rosbag2 bags (MCAP or sqlite3, metadata version 9) without ROS.

A bag written here is what ``ros2 bag record`` of Jazzy writes: a directory with
``metadata.yaml`` (version 9, v9 QoS layout, ``custom_data``) and one storage file, either
``<name>.mcap`` (``ros2`` profile, ``ros2msg`` schema records holding the full message
definitions, channel metadata ``offered_qos_profiles`` and ``topic_type_hash``, chunk and
message indexes, summary, and the ``rosbag2`` metadata record) or ``<name>.db3``.

Crash safety: :meth:`BagWriter.flush` ends the pending MCAP chunk (or commits the sqlite3
transaction) and flushes and fsyncs the file, and :meth:`BagWriter.write` flushes on its own
once ``flush_interval`` seconds have passed since the last flush, so a SIGKILL loses at most
the messages of the last ``flush_interval`` (plus the time until the next message).  The
directory also gets a provisional ``metadata.yaml`` when it is opened and at every flush, so
the run's ``custom_data`` survives a crash; :func:`twolink_dynamics.bag.repair.repair_bag`
then rebuilds the MCAP index and the metadata from what is on disk.
"""

import errno
import functools
from io import BytesIO
import json
import os
from pathlib import Path
import shutil
import sqlite3
import threading
import time

from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
import yaml

from .typestore import BagError, encode_cdr, jazzy_typestore, message_definition

__all__ = [
    'BagWriter',
    'INFINITE_DURATION',
    'STORAGE_EXTENSIONS',
    'build_metadata',
    'qos_profiles_yaml',
    'to_custom_data',
    'write_metadata_yaml',
]

#: rosbag2 storage identifier -> storage file extension.
STORAGE_EXTENSIONS = {'mcap': '.mcap', 'sqlite3': '.db3'}

_PLUGINS = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}

#: RMW_DURATION_INFINITE as rmw reports it for a publisher's deadline, lifespan and lease.
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}

#: Written as ``ros_distro`` into metadata.yaml, as rosbag2 writes $ROS_DISTRO: the package
#: targets Jazzy, so a venv without the variable writes ``jazzy`` too.
ROS_DISTRO = os.environ.get('ROS_DISTRO') or 'jazzy'

_QOS_CHOICES = {
    'reliability': ('reliable', 'best_effort', 'system_default', 'best_available', 'unknown'),
    'durability': ('volatile', 'transient_local', 'system_default', 'best_available',
                   'unknown'),
    'history': ('keep_last', 'keep_all', 'system_default', 'unknown'),
}


def qos_profiles_yaml(reliability='reliable', durability='volatile', history='keep_last',
                      depth=10):
    """
    Return one offered QoS profile as rosbag2 Jazzy serializes it (YAML text).

    The text is what rosbag2 stores in the MCAP channel metadata ``offered_qos_profiles``
    and the sqlite3 ``topics`` table (``rosbag2_storage::serialize_rclcpp_qos_vector``:
    a YAML sequence, v9 policy names, infinite deadline / lifespan / lease duration as rmw
    reports them, automatic liveliness).  ``ros2 bag record`` stores what discovery reports
    for each publisher, which for Fast DDS is ``history: unknown`` and ``depth: 0``; pass
    those to mimic it exactly.
    """
    values = {'reliability': reliability, 'durability': durability, 'history': history}
    for key, value in values.items():
        if value not in _QOS_CHOICES[key]:
            raise BagError(f'invalid QoS {key} {value!r}; expected one of '
                           f'{", ".join(_QOS_CHOICES[key])}')
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
        raise BagError(f'invalid QoS depth {depth!r}; expected an integer >= 0')
    inf = '\n    sec: {sec}\n    nsec: {nsec}'.format(**INFINITE_DURATION)
    return (f'- history: {history}\n'
            f'  depth: {depth}\n'
            f'  reliability: {reliability}\n'
            f'  durability: {durability}\n'
            f'  deadline:{inf}\n'
            f'  lifespan:{inf}\n'
            f'  liveliness: automatic\n'
            f'  liveliness_lease_duration:{inf}\n'
            f'  avoid_ros_namespace_conventions: false')


def to_custom_data(values, prefix=''):
    """
    Turn a mapping of run parameters into ``custom_data`` (all keys and values strings).

    Strings stay as they are; every other value becomes its JSON text (so ``1e-3`` stays
    ``0.001``, lists and dicts stay readable).  ``prefix`` is put before every key.
    """
    out = {}
    for key, value in values.items():
        text = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
        out[f'{prefix}{key}'] = text
    return out


def build_metadata(storage, files, topics, custom_data=None):
    """
    Return the ``rosbag2_bagfile_information`` dict of a version-9 metadata.yaml.

    ``files`` is a list of ``(file_name, start_ns, end_ns, message_count)`` and ``topics`` a
    list of dicts with ``name``, ``type``, ``serialization_format``, ``offered_qos_profiles``
    (YAML text or list), ``type_description_hash`` and ``message_count``.  Times are the
    first and last message timestamps (``None`` if the file has no message).
    """
    starts = [f[1] for f in files if f[3]]
    ends = [f[2] for f in files if f[3]]
    start = min(starts) if starts else 0
    end = max(ends) if ends else 0
    file_entries = [
        {
            'path': name,
            'starting_time': {'nanoseconds_since_epoch': f_start if count else 0},
            'duration': {'nanoseconds': (f_end - f_start) if count else 0},
            'message_count': count,
        }
        for name, f_start, f_end, count in files
    ]
    topic_entries = []
    for topic in topics:
        qos = topic.get('offered_qos_profiles') or []
        if isinstance(qos, str):
            qos = yaml.safe_load(qos) or []
        topic_entries.append({
            'topic_metadata': {
                'name': topic['name'],
                'type': topic['type'],
                'serialization_format': topic.get('serialization_format', 'cdr'),
                'offered_qos_profiles': qos,
                'type_description_hash': topic.get('type_description_hash', ''),
            },
            'message_count': topic['message_count'],
        })
    return {
        'version': 9,
        'storage_identifier': storage,
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f[3] for f in files),
        'topics_with_message_count': topic_entries,
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f[0] for f in files],
        'files': file_entries,
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ROS_DISTRO,
    }


def write_metadata_yaml(bag_dir, info):
    """Write ``{'rosbag2_bagfile_information': info}`` to ``bag_dir/metadata.yaml`` atomically."""
    path = Path(bag_dir) / 'metadata.yaml'
    tmp = path.with_name('metadata.yaml.tmp')
    text = yaml.safe_dump({'rosbag2_bagfile_information': info}, default_flow_style=False,
                          sort_keys=False, width=1 << 30)
    tmp.write_text(text, encoding='utf-8')
    os.replace(tmp, path)


def is_bag_dir(path):
    """Tell whether directory ``path`` holds a bag (metadata.yaml or a storage file)."""
    path = Path(path)
    if not path.is_dir():
        return False
    if (path / 'metadata.yaml').exists():
        return True
    return any(p.suffix in ('.mcap', '.db3') for p in path.iterdir() if p.is_file())


class _McapStorage(McapWriter):
    """rosbags' MCAP storage plus :meth:`flush` and rosbag2's exact channel metadata."""

    def __init__(self, path, compression):
        super().__init__(path, compression)
        self.qos_text = None

    def add_connection(self, connection, offered_qos_profiles):
        """Add a channel whose metadata is what rosbag2 Jazzy writes."""
        qos_text = offered_qos_profiles if self.qos_text is None else self.qos_text
        metadata = BytesIO()
        for text in ('offered_qos_profiles', qos_text, 'topic_type_hash', connection.digest):
            write_string(metadata, text)
        self.channels.append(Channel(
            connection.id, connection.msgtype, connection.topic,
            connection.ext.serialization_format, metadata.getvalue()))
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def close_chunk(self):
        """End the pending chunk; a chunk without messages gets start and end time 0."""
        if not self.chunk.msgs:
            self.chunk.message_start_time = 0
            self.chunk.message_end_time = 0
        super().close_chunk()

    def close(self, version, metadata):
        """Write the summary; an empty bag gets start time 0 in its statistics."""
        if not any(self.channel_stats.values()):
            self.message_start_time = 0
        super().close(version, metadata)

    def flush(self, fsync=True):
        """Write the pending chunk and its message indexes to the file, then flush it."""
        if self.chunk.bio.tell():
            self.close_chunk()
        self.bio.flush()
        if fsync:
            os.fsync(self.bio.fileno())


class _Sqlite3Storage(Sqlite3Writer):
    """rosbags' sqlite3 storage plus :meth:`flush` (a commit) and raw QoS text."""

    def __init__(self, path, compression):
        super().__init__(path, compression)
        self.qos_text = None

    def add_connection(self, connection, offered_qos_profiles):
        """Add a topic row with the QoS text exactly as given."""
        qos_text = offered_qos_profiles if self.qos_text is None else self.qos_text
        super().add_connection(connection, qos_text)

    def flush(self, fsync=True):
        """Commit the pending transaction (sqlite3 syncs the file on commit)."""
        _ = fsync
        self.conn.commit()


class _Rosbag2Writer(Writer):
    """rosbags' Writer with the storages above."""

    STORAGE_PLUGINS = {StoragePlugin.MCAP: _McapStorage, StoragePlugin.SQLITE3: _Sqlite3Storage}


def _locked(method):
    """Run ``method`` holding the writer's lock."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return wrapper


class BagWriter:
    """
    Write one rosbag2 bag; use it as a context manager or call :meth:`close`.

    ``BagWriter(path, storage='mcap', overwrite=False, custom_data=None)`` creates the bag
    directory ``path`` at once.  ``path`` must not hold a bag already unless ``overwrite`` is
    true, in which case that bag is removed first (a path that exists but is neither a bag
    nor an empty directory is never removed).  ``custom_data`` (str -> str, see
    :func:`to_custom_data`) goes into metadata.yaml so the bag says what produced it.

    ``flush_interval`` (seconds, ``None`` to disable) makes :meth:`write` call
    :meth:`flush` when that much time has passed since the last flush; ``fsync`` makes a
    flush also ``os.fsync`` the file (needed against power loss, not against SIGKILL).
    A recorder should also call :meth:`flush` from a timer (e.g. every 0.5 s), so the last
    messages reach the disk when the stream pauses.  ``typestore`` (default: the Jazzy
    store) supplies the message definitions for :meth:`add_topic` and :meth:`write_message`.

    Every failure raises :class:`BagError` with a message naming the bag; after a write
    error (e.g. a full disk) the writer refuses further writes, and :meth:`close` only
    releases the file: what was flushed can be recovered with ``repair_bag``.

    The methods may be called from several threads (e.g. subscription callbacks and a flush
    timer of a multi-threaded executor): they serialize on an internal lock.
    """

    def __init__(self, path, storage='mcap', overwrite=False, custom_data=None, *,
                 flush_interval=0.5, fsync=True, typestore=None):
        self.path = Path(path)
        if storage not in _PLUGINS:
            raise BagError(f'unknown bag storage {storage!r} for {self.path}; expected '
                           f'{" or ".join(_PLUGINS)}')
        self.storage = storage
        self.flush_interval = flush_interval
        self.fsync = fsync
        self.typestore = typestore or jazzy_typestore()
        self._connections = {}
        self._failed = None
        self._closed = False
        self._lock = threading.RLock()
        self._prepare_path(overwrite)
        self._writer = _Rosbag2Writer(self.path, version=9, storage_plugin=_PLUGINS[storage])
        for key, value in (custom_data or {}).items():
            self.set_custom_data(key, value)
        try:
            self._writer.open()
        except WriterError as exc:
            raise BagError(f'cannot create bag {self.path}: {exc}') from None
        except OSError as exc:
            self._writer.storage = None
            raise BagError(f'cannot create bag {self.path}: {_reason(exc)}') from None
        except sqlite3.Error as exc:
            raise BagError(f'cannot create bag {self.path}: {exc}') from None
        self._last_flush = time.monotonic()
        try:
            self.flush()
        except BagError:
            self.abort()
            raise

    # -- public API ---------------------------------------------------------------------

    @property
    def storage_file(self):
        """Path of the storage file (``<bag>/<name>.mcap`` or ``.db3``)."""
        return self.path / f'{self.path.name}{STORAGE_EXTENSIONS[self.storage]}'

    @property
    def topics(self):
        """Topic name -> message type of every topic added so far."""
        return {name: conn.msgtype for name, conn in self._connections.items()}

    @property
    def message_counts(self):
        """Topic name -> number of messages written so far."""
        counts = self._writer.counts
        return {name: counts[conn.id] for name, conn in self._connections.items()}

    @property
    def custom_data(self):
        """Return a copy of the custom_data that goes into metadata.yaml."""
        return dict(self._writer.custom_data)

    @_locked
    def set_custom_data(self, key, value):
        """Set one custom_data entry (both strings); allowed until :meth:`close`."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise BagError(f'custom_data of bag {self.path} must map str to str, got '
                           f'{key!r}: {value!r} (use to_custom_data)')
        self._writer.set_custom_data(key, value)

    @_locked
    def add_topic(self, name, msgtype, offered_qos_profiles='', *, msgdef=None,
                  type_hash=None):
        """
        Register topic ``name`` of type ``msgtype`` before writing to it.

        ``offered_qos_profiles`` is the YAML text rosbag2 stores (see
        :func:`qos_profiles_yaml`; ``''`` for none).  The message definition and type hash
        come from the Jazzy typestore unless given as ``msgdef`` (ros2msg text) and
        ``type_hash`` (``RIHS01_...``).
        """
        self._check_open()
        if name in self._connections:
            raise BagError(f'topic {name!r} was already added to bag {self.path}')
        qos_text = offered_qos_profiles or ''
        if not isinstance(qos_text, str):
            raise BagError(f'offered_qos_profiles of {name!r} must be YAML text')
        try:
            profiles = parse_qos(qos_text) if qos_text else []
        except Exception as exc:
            raise BagError(f'invalid offered_qos_profiles for topic {name!r} of bag '
                           f'{self.path}: {exc!r}') from None
        if msgdef is None or type_hash is None:
            text, rihs01 = message_definition(msgtype, self.typestore)
            msgdef = text if msgdef is None else msgdef
            type_hash = rihs01 if type_hash is None else type_hash
        storage = self._writer.storage
        storage.qos_text = qos_text
        try:
            conn = self._writer.add_connection(
                name, msgtype, msgdef=msgdef, rihs01=type_hash,
                offered_qos_profiles=profiles)
        except WriterError as exc:
            raise BagError(f'cannot add topic {name!r} to bag {self.path}: {exc}') from None
        finally:
            storage.qos_text = None
        self._connections[name] = conn

    @_locked
    def write(self, topic, timestamp_ns, raw_cdr):
        """Write one serialized (CDR) message of ``topic`` at bag time ``timestamp_ns``."""
        self._check_open()
        conn = self._connections.get(topic)
        if conn is None:
            raise BagError(f'topic {topic!r} was not added to bag {self.path}')
        if isinstance(timestamp_ns, bool) or not isinstance(timestamp_ns, int) \
                or timestamp_ns < 0:
            raise BagError(f'invalid timestamp {timestamp_ns!r} for bag {self.path}: expected '
                           f'integer nanoseconds >= 0')
        try:
            self._writer.write(conn, timestamp_ns, raw_cdr)
        except OSError as exc:
            self._fail(exc, 'write to')
        except sqlite3.Error as exc:
            self._fail(exc, 'write to')
        if self.flush_interval is not None and \
                time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def write_message(self, topic, timestamp_ns, msg):
        """Serialize rosbags message ``msg`` with the typestore and :meth:`write` it."""
        self.write(topic, timestamp_ns, encode_cdr(msg, self._msgtype(topic), self.typestore))

    @_locked
    def flush(self):
        """Put everything written so far on disk and refresh the provisional metadata.yaml."""
        self._check_open()
        try:
            self._writer.storage.flush(self.fsync)
            write_metadata_yaml(self.path, self._metadata())
        except OSError as exc:
            self._fail(exc, 'flush')
        except sqlite3.Error as exc:
            self._fail(exc, 'flush')
        self._last_flush = time.monotonic()

    @_locked
    def close(self):
        """Finish the bag: MCAP summary and index, final metadata.yaml.  Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._failed is not None:
            self.abort()
            return
        try:
            self._writer.close()
            write_metadata_yaml(self.path, self._metadata())
        except (OSError, sqlite3.Error) as exc:
            self._failed = exc
            self.abort()
            raise BagError(f'cannot finish bag {self.path}: {_reason(exc)}') from None

    @_locked
    def abort(self):
        """Release the file without writing the summary (the bag then needs repair)."""
        self._closed = True
        storage, self._writer.storage = self._writer.storage, None
        if storage is None:
            return
        try:
            storage.abort()
        except Exception:  # an unflushable file (full disk) is closed all the same
            pass

    def __enter__(self):
        """Return the writer (already open)."""
        return self

    def __exit__(self, exc_type, exc_value, traceback):
        """Close the bag, also when the block raised (its data so far is kept)."""
        try:
            self.close()
        except BagError:
            if exc_type is None:
                raise
        return False

    # -- internals ----------------------------------------------------------------------

    def _msgtype(self, topic):
        conn = self._connections.get(topic)
        if conn is None:
            raise BagError(f'topic {topic!r} was not added to bag {self.path}')
        return conn.msgtype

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
        try:
            if path.is_dir() and not any(path.iterdir()):
                path.rmdir()
            elif path.exists() or path.is_symlink():
                if not is_bag_dir(path):
                    raise BagError(f'{path} exists and is not a bag; not touching it')
                if not overwrite:
                    raise BagError(f'{path} already holds a bag; pass overwrite=True to '
                                   f'replace it')
                shutil.rmtree(path)
        except OSError as exc:
            raise BagError(f'cannot create bag {path}: {_reason(exc)}') from None

    def _metadata(self):
        writer = self._writer
        count = sum(writer.counts.values())
        files = [(self.storage_file.name, writer.min_timestamp, writer.max_timestamp, count)]
        topics = []
        for name, conn in self._connections.items():
            ext = conn.ext
            assert isinstance(ext, ConnectionExtRosbag2)
            topics.append({
                'name': name,
                'type': conn.msgtype,
                'serialization_format': ext.serialization_format,
                'offered_qos_profiles': dump_qos_v9(ext.offered_qos_profiles),
                'type_description_hash': conn.digest,
                'message_count': writer.counts[conn.id],
            })
        return build_metadata(self.storage, files, topics, writer.custom_data)


def _reason(exc):
    """Return a short text of an OSError (strerror and file) or any other exception."""
    if isinstance(exc, OSError) and exc.strerror:
        where = f': {exc.filename}' if exc.filename else ''
        return f'{exc.strerror}{where}'
    return str(exc) or type(exc).__name__
