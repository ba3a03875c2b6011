"""
Make a bag readable again after its writer died (SIGKILL, power loss, full disk).

MCAP: the ``mcap`` stream reader reads the file from the start up to the first record that is
cut off or damaged (a chunk whose CRC fails), and the ``mcap`` writer writes those records to
a new file with index, summary and a ``rosbag2`` metadata record, which then replaces the old
one (so repair needs free space for one copy).  A complete file is left untouched, and a
finished file that is damaged inside is never cut.  sqlite3: sqlite rolls back the unfinished
transaction and rosbags' reader counts the committed messages.  ``metadata.yaml`` is then
rewritten, keeping the ``custom_data`` and type hashes of the provisional one the writer keeps
up to date.
"""

from contextlib import closing
from dataclasses import dataclass, field
import os
from pathlib import Path
import re
import sqlite3

from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, DataEnd, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk, StreamReader
from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9

from .typestore import BagError, has_type, message_definition
from .writer import (
    build_metadata, finish_mcap, metadata_text, read_metadata_yaml, STORAGE_EXTENSIONS,
    write_metadata_yaml,
)

__all__ = ['RepairReport', 'repair_bag']

_MAGIC = b'\x89MCAP0\r\n'
_FOOTER_SIZE = 9 + 20 + len(_MAGIC)


@dataclass
class RepairReport:
    """
    What :func:`repair_bag` found and did.

    ``counts``: messages per topic in the repaired bag; ``dropped_bytes``: how much of the
    storage files was cut off; ``rebuilt``: the MCAP files that were rewritten.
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

    def __str__(self) -> str:
        """Return one line per topic plus a summary line."""
        return '\n'.join([
            f'{self.path}: {self.message_count} messages recovered ({self.storage}, '
            f'{len(self.rebuilt)} of {len(self.files)} files rebuilt, '
            f'{self.dropped_bytes} incomplete bytes dropped)'
        ] + [f'  {topic}: {count}' for topic, count in self.counts.items()])


def repair_bag(path: os.PathLike) -> RepairReport:
    """
    Rebuild the index/summary and ``metadata.yaml`` of the bag directory ``path``.

    Raises :class:`BagError` if ``path`` holds no storage file or one that is not MCAP or
    sqlite3.  The repaired bag is read by rosbags, the ``mcap`` package and rosbag2.
    """
    path = Path(path)
    if not path.is_dir():
        what = 'does not exist' if not path.exists() else 'is not a bag directory'
        raise BagError(f'cannot repair {path}: it {what}')
    old = read_metadata_yaml(path)
    storage, files = _storage_files(path, old)
    report = RepairReport(path, storage, files=[f.name for f in files])
    old_hashes = {t.get('topic_metadata', {}).get('name'):
                  t.get('topic_metadata', {}).get('type_description_hash')
                  for t in old.get('topics_with_message_count') or []}
    custom_data = old.get('custom_data') or None
    file_infos, topics = [], {}
    for file in files:
        if storage == 'mcap':
            scan = _repair_mcap(file, old_hashes, custom_data)
            report.dropped_bytes += scan.dropped
            report.rebuilt += [file.name] if scan.rebuilt else []
            info, file_topics = scan.file_info(file), scan.topics(old_hashes)
        else:
            info, file_topics = _sqlite_contents(file, old_hashes)
        file_infos.append(info)
        for topic in file_topics:
            key = (topic['name'], topic['type'])
            if key in topics:
                topics[key]['message_count'] += topic['message_count']
            else:
                topics[key] = topic
    info = build_metadata(storage, file_infos, list(topics.values()), custom_data)
    try:
        write_metadata_yaml(path, info)
        for file in files if storage == 'sqlite3' else []:
            _sqlite_store_metadata(file, info)
    except (OSError, sqlite3.Error) as exc:
        raise BagError(f'cannot write the metadata of {path}: {exc}') from None
    report.counts = {t['name']: t['message_count'] for t in topics.values()}
    report.message_count = info['message_count']
    if report.message_count:
        report.start_ns = info['starting_time']['nanoseconds_since_epoch']
        report.end_ns = report.start_ns + info['duration']['nanoseconds']
    return report


def _storage_files(path, old):
    """Return ``(storage, files)``: the files metadata.yaml names, then the others found."""
    found = {p.name: p for p in path.iterdir()
             if p.is_file() and p.suffix in STORAGE_EXTENSIONS.values()}
    kinds = {p.suffix for p in found.values()}
    if not found:
        raise BagError(f'cannot repair {path}: no .mcap or .db3 file in it')
    if len(kinds) > 1:
        raise BagError(f'cannot repair {path}: it holds both .mcap and .db3 files')
    listed = [Path(name).name for name in old.get('relative_file_paths') or []]
    files = [found[name] for name in listed if name in found] + sorted(
        (p for n, p in found.items() if n not in listed),
        key=lambda p: [int(s) if s.isdigit() else s for s in re.split(r'(\d+)', p.name)])
    return ('mcap' if kinds == {'.mcap'} else 'sqlite3'), files


class _NoWriter:
    """Stands in for the MCAP writer while a file is only scanned."""

    def __getattr__(self, name):
        return lambda *args: None


class _Scan:
    """The intact data section at the start of an MCAP file, copied to ``writer`` if given."""

    def __init__(self, handle, writer=None):
        self.size, self.kept = os.fstat(handle.fileno()).st_size, 0  # kept: end of intact part
        self.complete = self.data_end = self.rebuilt = self.has_rosbag2_record = False
        self.writer, self.started = writer or _NoWriter(), False
        self.schemas, self.channels, self.counts = {}, {}, {}
        self.schema_ids, self.channel_ids = {0: 0}, {}
        self.first_ns, self.last_ns = 2**63 - 1, 0
        handle.seek(0)
        try:
            for record in StreamReader(handle, emit_chunks=True).records:
                self.data_end |= isinstance(record, DataEnd)
                if not self.data_end:  # the summary is read to check it, rebuilt anyway
                    for item in breakup_chunk(record, validate_crc=True) \
                            if isinstance(record, Chunk) else [record]:
                        self._add(item)
                    self.kept = handle.tell()
            self.complete = True
        except Exception:  # whatever does not parse ends the intact part
            pass
        if not self.started:
            self.writer.start('ros2', 'twolink_dynamics repair_bag')

    @property
    def dropped(self):
        return self.size - self.kept if self.rebuilt else 0

    def _add(self, record):
        """Count one record of the data section and copy it to the writer."""
        writer = self.writer
        if isinstance(record, Header):
            writer.start(record.profile, record.library)
            self.started = True
        elif isinstance(record, Schema) and record.id not in self.schemas:
            self.schemas[record.id] = record
            self.schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                                record.data)
        elif isinstance(record, Channel) and record.id not in self.channels:
            self.channels[record.id] = record
            self.channel_ids[record.id] = writer.register_channel(
                record.topic, record.message_encoding, self.schema_ids.get(record.schema_id, 0),
                record.metadata)
        elif isinstance(record, Message) and record.channel_id in self.channels:
            self.counts[record.channel_id] = self.counts.get(record.channel_id, 0) + 1
            self.first_ns = min(self.first_ns, record.log_time)
            self.last_ns = max(self.last_ns, record.log_time)
            writer.add_message(self.channel_ids[record.channel_id], record.log_time, record.data,
                               record.publish_time, record.sequence)
        elif isinstance(record, Metadata):
            self.has_rosbag2_record |= record.name == 'rosbag2'
            writer.add_metadata(record.name, record.metadata)
        elif isinstance(record, Attachment):
            writer.add_attachment(record.create_time, record.log_time, record.name,
                                  record.media_type, record.data)

    def file_info(self, file):
        """Return ``(name, first_ns, last_ns, count)`` for build_metadata."""
        return file.name, self.first_ns, self.last_ns, sum(self.counts.values())

    def topics(self, old_hashes):
        """Return the topic dicts (for build_metadata) of the file's channels."""
        topics = []
        for channel_id, channel in sorted(self.channels.items()):
            schema, meta = self.schemas.get(channel.schema_id), channel.metadata
            topics.append(_topic(channel.topic, schema.name if schema else '',
                                 channel.message_encoding, meta.get('offered_qos_profiles'),
                                 meta.get('topic_type_hash'), self.counts.get(channel_id, 0),
                                 old_hashes))
        return topics


def _topic(name, msgtype, fmt, qos, type_hash, count, old_hashes):
    """Return one topic dict for build_metadata; a missing type hash as known before."""
    type_hash = type_hash or old_hashes.get(name) or ''
    if not type_hash and msgtype and has_type(msgtype):
        type_hash = message_definition(msgtype)[1]
    return {'name': name, 'type': msgtype, 'serialization_format': fmt,
            'offered_qos_profiles': qos, 'type_description_hash': type_hash,
            'message_count': count}


def _repair_mcap(file, old_hashes, custom_data):
    """Rewrite one MCAP file from its intact records unless it is complete; return its scan."""
    try:
        with open(file, 'rb') as handle:
            if not _MAGIC.startswith(handle.read(len(_MAGIC))):
                raise BagError(f'cannot repair {file}: not an MCAP file (bad magic)')
            scan = _Scan(handle)
            if scan.complete:
                return scan
            handle.seek(max(scan.size - _FOOTER_SIZE, len(_MAGIC)))
            tail = handle.read()  # a footer record and the closing magic: a finished file
            if not scan.data_end and len(tail) == _FOOTER_SIZE and tail[0] == Opcode.FOOTER \
                    and tail.endswith(_MAGIC):
                raise BagError(f'cannot repair {file}: it is a finished MCAP file whose '
                               f'data is damaged at byte {scan.kept}; not cutting it')
            tmp = file.with_name(file.name + '.repair')
            with open(tmp, 'wb') as out:
                writer = McapWriter(out, compression=CompressionType.NONE)
                scan = _Scan(handle, writer)
                if scan.has_rosbag2_record:
                    writer.finish()
                else:
                    finish_mcap(writer, build_metadata('mcap', [scan.file_info(file)],
                                                       scan.topics(old_hashes), custom_data))
                out.flush()
                os.fsync(out.fileno())
        os.replace(tmp, file)
        scan.rebuilt = True
        return scan
    except OSError as exc:
        raise BagError(f'cannot repair {file}: {exc.strerror or exc}') from None


def _sqlite_contents(file, old_hashes):
    """Return ``(file_info, topics)`` of the committed messages of one .db3 file."""
    try:
        with closing(sqlite3.connect(f'file:{file}', uri=True)) as conn:
            conn.execute('SELECT COUNT(*) FROM topics')  # rolls back what was not committed
        with Reader(file) as reader:
            count = reader.message_count
            info = (file.name, reader.start_time if count else 0,
                    reader.end_time - 1 if count else 0, count)
            return info, [_topic(c.topic, c.msgtype, c.ext.serialization_format,
                                 dump_qos_v9(c.ext.offered_qos_profiles), c.digest, c.msgcount,
                                 old_hashes) for c in reader.connections]
    except (sqlite3.Error, ReaderError) as exc:
        raise BagError(f'cannot repair {file}: {exc}') from None


def _sqlite_store_metadata(file, info):
    """Store the metadata in the db3 ``metadata`` table, as rosbag2 does on close."""
    with closing(sqlite3.connect(f'file:{file}', uri=True)) as conn, conn:
        if conn.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name='metadata'"
                        ).fetchone():
            conn.execute('DELETE FROM metadata')
            conn.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
                         (info['version'], metadata_text(info).strip()))
