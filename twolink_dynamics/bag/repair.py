"""
Make a bag readable again after its writer died (SIGKILL, power loss, full disk).

MCAP: the file is scanned record by record from the start.  Everything up to the last
complete, intact record is kept byte for byte (a chunk whose length, decompression or CRC
does not check out ends the good part); the rest (a half-written chunk or message index,
a half-written summary) is cut off, and the missing tail is appended in place: the message
indexes of the last chunk if they were cut off, the ``rosbag2`` metadata record, DataEnd,
the summary (schemas, channels, chunk indexes, metadata index, statistics, summary offsets)
and the footer.  Appending needs almost no free disk space, so a bag that filled the disk
can be repaired on that disk.  A file that is already complete is left untouched.

sqlite3: sqlite itself rolls back an unfinished transaction on open; the messages committed
before the crash are counted.

In both cases ``metadata.yaml`` is (re)written from what the storage holds, keeping the
``custom_data`` (and type hashes) of the provisional ``metadata.yaml`` that
:class:`~.writer.BagWriter` keeps up to date while recording.
"""

from binascii import crc32
from dataclasses import dataclass, field
import os
from pathlib import Path
import re
import sqlite3
import struct
import sys

import yaml

from .typestore import BagError, has_type, message_definition
from .writer import build_metadata, STORAGE_EXTENSIONS, write_metadata_yaml

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:
    from backports import zstd

__all__ = ['RepairReport', 'repair_bag']

MAGIC = b'\x89MCAP0\r\n'
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
_OP_CHUNK, _OP_MESSAGE_INDEX, _OP_CHUNK_INDEX, _OP_ATTACHMENT = 0x06, 0x07, 0x08, 0x09
_OP_STATISTICS, _OP_METADATA, _OP_METADATA_INDEX = 0x0B, 0x0C, 0x0D
_OP_SUMMARY_OFFSET, _OP_DATA_END = 0x0E, 0x0F
#: Records that may appear in the data section (between header and DataEnd).
_DATA_OPS = {_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX,
             _OP_ATTACHMENT, _OP_METADATA, _OP_DATA_END}
_FOOTER_SIZE = 1 + 8 + 20
_LIBRARY = 'twolink_dynamics repair_bag'


@dataclass
class RepairReport:
    """
    What :func:`repair_bag` found and did.

    ``counts`` maps each topic to the number of messages the repaired bag holds;
    ``dropped_bytes`` is how much of the storage files was cut off as incomplete;
    ``rebuilt`` lists the MCAP files whose index/summary was rebuilt (an already complete
    file is left as it is; sqlite3 files never need it).
    """

    path: Path
    storage: str
    counts: dict = field(default_factory=dict)
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0
    dropped_bytes: int = 0
    rebuilt: list = field(default_factory=list)
    files: list = field(default_factory=list)

    def __str__(self):
        """Return one line per topic plus a summary line."""
        lines = [f'{self.path}: {self.message_count} messages recovered ({self.storage}, '
                 f'{len(self.rebuilt)} of {len(self.files)} files rebuilt, '
                 f'{self.dropped_bytes} incomplete bytes dropped)']
        lines += [f'  {topic}: {count}' for topic, count in self.counts.items()]
        return '\n'.join(lines)


def repair_bag(path):
    """
    Rebuild the index/summary and ``metadata.yaml`` of the bag directory ``path``.

    Returns a :class:`RepairReport` (messages recovered per topic).  Raises
    :class:`BagError` if ``path`` holds no storage file or a file that is not MCAP/sqlite3.
    The repaired bag is read by rosbags, the ``mcap`` package and rosbag2.
    """
    path = Path(path)
    if not path.is_dir():
        what = 'does not exist' if not path.exists() else 'is not a bag directory'
        raise BagError(f'cannot repair {path}: it {what}')
    old = _old_metadata(path)
    storage, files = _storage_files(path, old)
    report = RepairReport(path, storage, files=[f.name for f in files])
    old_topics = {t.get('topic_metadata', {}).get('name'): t.get('topic_metadata', {})
                  for t in old.get('topics_with_message_count') or []}
    if storage == 'mcap':
        scans = []
        for file in files:
            scan = _repair_mcap(file, old, old_topics)
            report.dropped_bytes += scan.dropped
            if scan.rebuilt:
                report.rebuilt.append(file.name)
            scans.append((file.name, scan))
        file_infos, topics = _mcap_topics(scans, old_topics)
    else:
        file_infos, topics = [], {}
        for file in files:
            _sqlite_file(file, file_infos, topics, old_topics)
    custom_data = old.get('custom_data') or None
    info = build_metadata(storage, file_infos, list(topics.values()), custom_data)
    try:
        write_metadata_yaml(path, info)
        if storage == 'sqlite3':
            for file in files:
                _sqlite_store_metadata(file, info)
    except (OSError, sqlite3.Error) as exc:
        raise BagError(f'cannot write the metadata of {path}: {exc}') from None
    report.counts = {t['name']: t['message_count'] for t in topics.values()}
    report.message_count = info['message_count']
    if report.message_count:
        report.start_ns = info['starting_time']['nanoseconds_since_epoch']
        report.end_ns = report.start_ns + info['duration']['nanoseconds']
    return report


# -- bag directory --------------------------------------------------------------------------


def _old_metadata(path):
    """Return the ``rosbag2_bagfile_information`` of an existing metadata.yaml, or ``{}``."""
    try:
        data = yaml.safe_load((path / 'metadata.yaml').read_text(encoding='utf-8'))
        info = data['rosbag2_bagfile_information']
        return info if isinstance(info, dict) else {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError):
        return {}


def _natural_key(path):
    return [int(part) if part.isdigit() else part for part in re.split(r'(\d+)', path.name)]


def _storage_files(path, old):
    """``(storage, [files])`` of the bag: files named by metadata.yaml, else all found."""
    found = {p.name: p for p in path.iterdir() if p.is_file()
             and p.suffix in STORAGE_EXTENSIONS.values()}
    kinds = {p.suffix for p in found.values()}
    if not found:
        raise BagError(f'cannot repair {path}: no .mcap or .db3 file in it')
    if len(kinds) > 1:
        raise BagError(f'cannot repair {path}: it holds both .mcap and .db3 files')
    storage = 'mcap' if kinds == {'.mcap'} else 'sqlite3'
    listed = [Path(name).name for name in old.get('relative_file_paths') or []]
    files = [found[name] for name in listed if name in found]
    files += sorted((p for n, p in found.items() if n not in listed), key=_natural_key)
    return storage, files


# -- MCAP ----------------------------------------------------------------------------------


class _Chunk:
    """A complete chunk of the data section."""

    def __init__(self, start, length, t_start, t_end, compression, compressed, size):
        self.start, self.length = start, length
        self.t_start, self.t_end = t_start, t_end
        self.compression, self.compressed_size, self.uncompressed_size = \
            compression, compressed, size
        self.index = {}          # channel id -> [(log_time, offset in chunk)], as computed
        self.index_offsets = {}  # channel id -> offset of its MessageIndex record on disk
        self.index_length = 0

    def end(self):
        return self.start + self.length


class _Scan:
    """What the data section of an MCAP file holds."""

    def __init__(self):
        self.schemas = {}        # id -> (name, encoding, raw record)
        self.channels = {}       # id -> (schema id, topic, encoding, metadata, raw record)
        self.chunks = []
        self.counts = {}         # channel id -> messages
        self.t_min, self.t_max = None, None
        self.metadata = []       # (offset, length, name) of top-level metadata records
        self.good_end = 0        # end of the last intact record
        self.data_end = None     # offset of the DataEnd record, if any
        self.size = 0
        self.dropped = 0
        self.rebuilt = False

    def add_message(self, channel_id, log_time):
        self.counts[channel_id] = self.counts.get(channel_id, 0) + 1
        self.t_min = log_time if self.t_min is None else min(self.t_min, log_time)
        self.t_max = log_time if self.t_max is None else max(self.t_max, log_time)


class _Corrupt(Exception):
    """A record that is present but does not check out."""


def _string(buf, pos):
    (size,) = struct.unpack_from('<I', buf, pos)
    end = pos + 4 + size
    if end > len(buf):
        raise _Corrupt('string beyond its record')
    return bytes(buf[pos + 4:end]).decode('utf-8'), end


def _string_map(buf, pos):
    (size,) = struct.unpack_from('<I', buf, pos)
    end = pos + 4 + size
    if end > len(buf):
        raise _Corrupt('map beyond its record')
    pos += 4
    out = {}
    while pos < end:
        key, pos = _string(buf, pos)
        value, pos = _string(buf, pos)
        out[key] = value
    return out, end


def _record(op, body):
    return bytes([op]) + struct.pack('<Q', len(body)) + body


def _pack_string(text):
    data = text.encode('utf-8')
    return struct.pack('<I', len(data)) + data


def _decompress(data, compression, size):
    if compression == '':
        return data
    if compression == 'zstd':
        return zstd.decompress(data)
    if compression == 'lz4':
        from lz4.frame import decompress
        return decompress(data)
    raise _Corrupt(f'unsupported chunk compression {compression!r}')


def _parse_schema(scan, body, raw):
    (schema_id,) = struct.unpack_from('<H', body, 0)
    name, pos = _string(body, 2)
    encoding, pos = _string(body, pos)
    if schema_id:
        scan.schemas.setdefault(schema_id, (name, encoding, raw))


def _parse_channel(scan, body, raw):
    channel_id, schema_id = struct.unpack_from('<HH', body, 0)
    topic, pos = _string(body, 4)
    encoding, pos = _string(body, pos)
    metadata, pos = _string_map(body, pos)
    scan.channels.setdefault(channel_id, (schema_id, topic, encoding, metadata, raw))


def _parse_chunk(scan, body, start):
    t_start, t_end, size, crc = struct.unpack_from('<QQQI', body, 0)
    compression, pos = _string(body, 28)
    (compressed_size,) = struct.unpack_from('<Q', body, pos)
    pos += 8
    if pos + compressed_size > len(body):
        raise _Corrupt('chunk data beyond its record')
    try:
        data = _decompress(bytes(body[pos:pos + compressed_size]), compression, size)
    except _Corrupt:
        raise
    except Exception as exc:
        raise _Corrupt(f'chunk does not decompress: {exc}') from None
    if len(data) != size or (crc and crc32(data) != crc):
        raise _Corrupt('chunk size or CRC mismatch')
    chunk = _Chunk(start, 9 + len(body), t_start, t_end, compression, compressed_size, size)
    inner = _Scan()
    inner.schemas, inner.channels = dict(scan.schemas), dict(scan.channels)
    messages = []
    pos = 0
    while pos < size:
        if pos + 9 > size:
            raise _Corrupt('truncated record in chunk')
        op = data[pos]
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        end = pos + 9 + length
        if end > size:
            raise _Corrupt('record beyond its chunk')
        rec = memoryview(data)[pos + 9:end]
        if op == _OP_SCHEMA:
            _parse_schema(inner, rec, data[pos:end])
        elif op == _OP_CHANNEL:
            _parse_channel(inner, rec, data[pos:end])
        elif op == _OP_MESSAGE:
            if length < 22:
                raise _Corrupt('message record too short')
            channel_id, _, log_time = struct.unpack_from('<HIQ', rec, 0)
            messages.append((channel_id, log_time, pos))
        pos = end
    # The chunk is intact: take over its definitions and messages.
    scan.schemas, scan.channels = inner.schemas, inner.channels
    for channel_id, log_time, offset in messages:
        scan.add_message(channel_id, log_time)
        chunk.index.setdefault(channel_id, []).append((log_time, offset))
    if messages:
        chunk.t_start = min(m[1] for m in messages)
        chunk.t_end = max(m[1] for m in messages)
    else:
        chunk.t_start = chunk.t_end = 0
    scan.chunks.append(chunk)
    return chunk


def _scan_mcap(handle, size):
    """Scan the data section; return a :class:`_Scan` (``good_end`` = keepable prefix)."""
    scan = _Scan()
    scan.size = size
    handle.seek(0)
    head = handle.read(len(MAGIC))
    if head != MAGIC[:len(head)]:
        raise _Corrupt('not an MCAP file (bad magic)')
    if len(head) < len(MAGIC):
        return scan
    scan.good_end = len(MAGIC)
    pos = len(MAGIC)
    last_chunk = None
    first = True
    while pos + 9 <= size:
        handle.seek(pos)
        op = handle.read(1)[0]
        (length,) = struct.unpack('<Q', handle.read(8))
        end = pos + 9 + length
        if end > size:
            break
        if first:
            if op != _OP_HEADER:
                raise _Corrupt('no MCAP header record')
            first = False
            pos = scan.good_end = end
            continue
        if op not in _DATA_OPS:
            break
        if op == _OP_DATA_END:
            scan.data_end = pos
            break
        try:
            if op == _OP_MESSAGE_INDEX:
                (channel_id,) = struct.unpack('<H', handle.read(2))
                if last_chunk is not None:
                    last_chunk.index_offsets[channel_id] = pos
                    last_chunk.index_length = end - last_chunk.end()
            elif op == _OP_MESSAGE:
                body = handle.read(min(length, 22))
                if length < 22:
                    break
                channel_id, _, log_time = struct.unpack_from('<HIQ', body, 0)
                scan.add_message(channel_id, log_time)
                last_chunk = None
            else:
                body = memoryview(handle.read(length))
                last_chunk = None
                if op == _OP_CHUNK:
                    last_chunk = _parse_chunk(scan, body, pos)
                elif op == _OP_SCHEMA:
                    _parse_schema(scan, body, _record(op, bytes(body)))
                elif op == _OP_CHANNEL:
                    _parse_channel(scan, body, _record(op, bytes(body)))
                elif op == _OP_METADATA:
                    name, _ = _string(body, 0)
                    scan.metadata.append((pos, end - pos, name))
        except (_Corrupt, struct.error, UnicodeDecodeError, IndexError):
            break
        pos = scan.good_end = end
    return scan


def _footer(handle, size):
    """Return ``(summary_start, summary_offset_start)`` of a valid footer, else ``None``."""
    if size < len(MAGIC) * 2 + _FOOTER_SIZE:
        return None
    handle.seek(size - _FOOTER_SIZE - len(MAGIC))
    tail = handle.read(_FOOTER_SIZE + len(MAGIC))
    if tail[-len(MAGIC):] != MAGIC or tail[0] != _OP_FOOTER:
        return None
    if struct.unpack_from('<Q', tail, 1)[0] != 20:
        return None
    return struct.unpack_from('<QQ', tail, 9)


def _repair_mcap(file, old, old_topics):
    """Repair one MCAP file in place; return its :class:`_Scan`."""
    try:
        with open(file, 'r+b') as handle:
            size = os.fstat(handle.fileno()).st_size
            try:
                scan = _scan_mcap(handle, size)
            except _Corrupt as exc:
                raise BagError(f'cannot repair {file}: {exc}') from None
            footer = _footer(handle, size)
            if footer is not None:
                footer_at = size - _FOOTER_SIZE - len(MAGIC)
                summary_start, offsets_start = footer
                if scan.data_end is not None and offsets_start <= footer_at and (
                        summary_start == 0 or scan.data_end < summary_start <= footer_at):
                    return scan  # complete: leave the file as it is
                if scan.data_end is None:
                    # A finished file damaged inside: cutting it would lose good data.
                    raise BagError(f'cannot repair {file}: it is a finished MCAP file whose '
                                   f'data is damaged at byte {scan.good_end}; not cutting it')
            _rebuild_tail(handle, scan, file, old, old_topics)
            scan.rebuilt = True
            return scan
    except OSError as exc:
        raise BagError(f'cannot repair {file}: {exc.strerror or exc}') from None


def _rebuild_tail(handle, scan, file, old, old_topics):
    """Cut the file after its intact prefix and append index, summary and footer."""
    keep = scan.good_end if scan.good_end > len(MAGIC) else 0
    last = scan.chunks[-1] if scan.chunks else None
    rewrite_index = last is not None and last.end() <= keep \
        and not set(last.index) <= set(last.index_offsets)
    if rewrite_index:
        keep = last.end()
    scan.dropped = scan.size - keep
    scan.metadata = [m for m in scan.metadata if m[0] + m[1] <= keep]
    handle.seek(keep)
    handle.truncate()
    out = bytearray()
    if keep == 0:
        out += MAGIC + _record(_OP_HEADER, _pack_string('ros2') + _pack_string(_LIBRARY))

    def here():
        return keep + len(out)

    if rewrite_index:
        last.index_offsets = {}
        first = here()
        for channel_id in sorted(last.index):
            last.index_offsets[channel_id] = here()
            entries = b''.join(struct.pack('<QQ', t, o) for t, o in last.index[channel_id])
            out += _record(_OP_MESSAGE_INDEX, struct.pack('<HI', channel_id, len(entries))
                           + entries)
        last.index_length = here() - first
    if not any(name == 'rosbag2' for _, _, name in scan.metadata):
        text = yaml.safe_dump(_file_metadata(file, scan, old, old_topics),
                              default_flow_style=False, sort_keys=False, width=1 << 30)
        body = _pack_string('rosbag2')
        entries = _pack_string('serialized_metadata') + _pack_string(text.strip())
        body += struct.pack('<I', len(entries)) + entries
        scan.metadata.append((here(), 9 + len(body), 'rosbag2'))
        out += _record(_OP_METADATA, body)
    out += _record(_OP_DATA_END, struct.pack('<I', 0))
    summary_start = here()
    groups = []

    def group(opcode, records):
        begin = here()
        for rec in records:
            out.extend(rec)
        if here() > begin:
            groups.append((opcode, begin, here() - begin))

    group(_OP_SCHEMA, [scan.schemas[k][2] for k in sorted(scan.schemas)])
    group(_OP_CHANNEL, [scan.channels[k][4] for k in sorted(scan.channels)])
    group(_OP_CHUNK_INDEX, [_chunk_index(c) for c in scan.chunks])
    group(_OP_METADATA_INDEX, [
        _record(_OP_METADATA_INDEX, struct.pack('<QQ', off, length) + _pack_string(name))
        for off, length, name in scan.metadata])
    counts = b''.join(struct.pack('<HQ', k, v) for k, v in sorted(scan.counts.items()))
    group(_OP_STATISTICS, [_record(_OP_STATISTICS, struct.pack(
        '<QHIIIIQQI', sum(scan.counts.values()), len(scan.schemas), len(scan.channels), 0,
        len(scan.metadata), len(scan.chunks), scan.t_min or 0, scan.t_max or 0,
        len(counts)) + counts)])
    offsets_start = here()
    for opcode, begin, length in groups:
        out += _record(_OP_SUMMARY_OFFSET, struct.pack('<BQQ', opcode, begin, length))
    out += _record(_OP_FOOTER, struct.pack('<QQI', summary_start, offsets_start, 0))
    out += MAGIC
    handle.seek(keep)
    handle.write(out)
    handle.flush()
    os.fsync(handle.fileno())


def _chunk_index(chunk):
    offsets = b''.join(struct.pack('<HQ', k, v) for k, v in sorted(chunk.index_offsets.items()))
    body = struct.pack('<QQQQI', chunk.t_start, chunk.t_end, chunk.start, chunk.length,
                       len(offsets))
    body += offsets + struct.pack('<Q', chunk.index_length) + _pack_string(chunk.compression)
    body += struct.pack('<QQ', chunk.compressed_size, chunk.uncompressed_size)
    return _record(_OP_CHUNK_INDEX, body)


def _channel_topics(scan, old_topics):
    """Return the topic dicts (for build_metadata) of the channels of one scanned file."""
    topics = []
    for channel_id in sorted(scan.channels):
        schema_id, topic, encoding, metadata, _ = scan.channels[channel_id]
        msgtype = scan.schemas.get(schema_id, ('',))[0]
        type_hash = metadata.get('topic_type_hash') or \
            old_topics.get(topic, {}).get('type_description_hash') or ''
        if not type_hash and msgtype and has_type(msgtype):
            type_hash = message_definition(msgtype)[1]
        topics.append({
            'name': topic,
            'type': msgtype,
            'serialization_format': encoding,
            'offered_qos_profiles': metadata.get('offered_qos_profiles', ''),
            'type_description_hash': type_hash,
            'message_count': scan.counts.get(channel_id, 0),
        })
    return topics


def _file_metadata(file, scan, old, old_topics):
    """Return the rosbag2 metadata of a single repaired file (for its ``rosbag2`` record)."""
    count = sum(scan.counts.values())
    files = [(file.name, scan.t_min or 0, scan.t_max or 0, count)]
    return build_metadata('mcap', files, _channel_topics(scan, old_topics),
                          old.get('custom_data') or None)


def _mcap_topics(scans, old_topics):
    """``(file_infos, topics)`` for metadata.yaml over all scanned files."""
    file_infos, topics = [], {}
    for name, scan in scans:
        count = sum(scan.counts.values())
        file_infos.append((name, scan.t_min or 0, scan.t_max or 0, count))
        for topic in _channel_topics(scan, old_topics):
            key = (topic['name'], topic['type'])
            if key in topics:
                topics[key]['message_count'] += topic['message_count']
            else:
                topics[key] = topic
    return file_infos, topics


# -- sqlite3 -------------------------------------------------------------------------------


def _sqlite_file(file, file_infos, topics, old_topics):
    """Count the committed messages of one .db3 file into ``file_infos`` and ``topics``."""
    try:
        conn = sqlite3.connect(f'file:{file}', uri=True)
        try:
            rows = conn.execute('SELECT id, name, type, serialization_format, '
                                'offered_qos_profiles FROM topics ORDER BY id').fetchall()
            try:
                hashes = dict(conn.execute('SELECT id, type_description_hash FROM topics'))
            except sqlite3.Error:
                hashes = {}
            stats = {r[0]: r[1:] for r in conn.execute(
                'SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages '
                'GROUP BY topic_id')}
        finally:
            conn.close()
    except sqlite3.Error as exc:
        raise BagError(f'cannot repair {file}: {exc}') from None
    total = sum(s[0] for s in stats.values())
    starts = [s[1] for s in stats.values()]
    ends = [s[2] for s in stats.values()]
    file_infos.append((file.name, min(starts) if starts else 0, max(ends) if ends else 0,
                       total))
    for topic_id, name, msgtype, fmt, qos in rows:
        type_hash = hashes.get(topic_id) or \
            old_topics.get(name, {}).get('type_description_hash') or ''
        key = (name, msgtype)
        count = stats.get(topic_id, (0,))[0]
        if key in topics:
            topics[key]['message_count'] += count
        else:
            topics[key] = {'name': name, 'type': msgtype, 'serialization_format': fmt,
                           'offered_qos_profiles': qos or '',
                           'type_description_hash': type_hash, 'message_count': count}


def _sqlite_store_metadata(file, info):
    """Store the metadata in the db3 ``metadata`` table as rosbag2 does on close."""
    conn = sqlite3.connect(f'file:{file}', uri=True)
    try:
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if 'metadata' in tables:
            text = yaml.safe_dump(info, default_flow_style=False, sort_keys=False,
                                  width=1 << 30)
            conn.execute('DELETE FROM metadata')
            conn.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
                         (info['version'], text.strip()))
            conn.commit()
    finally:
        conn.close()
