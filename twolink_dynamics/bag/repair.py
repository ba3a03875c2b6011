"""
Make a bag readable again after its writer died (SIGKILL, power loss, full disk).

The ``mcap`` stream reader reads each MCAP file up to its first cut-off or damaged record (a
chunk whose CRC fails); :class:`~.writer.BagWriter` copies the schemas, channels and messages
before it to a new file that replaces the old one (free space for one copy is needed).  A
complete file, or one a live writer holds, is left untouched, and a finished file damaged
inside is never cut.  ``metadata.yaml`` is rewritten from the files, keeping the
``custom_data`` and type hashes of the writer's provisional one.  A sqlite3 bag needs no
repair of its file; ``ros2 bag reindex`` rewrites its metadata.
"""

from dataclasses import dataclass, field
import fcntl
import os
from pathlib import Path
import re
import shutil

from mcap.opcode import Opcode
from mcap.records import Channel, DataEnd, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9

from .typestore import BagError, jazzy_typestore, message_definition
from .writer import BagWriter, build_metadata, read_metadata_yaml, write_metadata_yaml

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

    Raises :class:`BagError` if ``path`` holds no MCAP file or one that is not MCAP.  The
    repaired bag is read by rosbags, the ``mcap`` package and rosbag2.
    """
    path = Path(path)
    if not path.is_dir():
        what = 'does not exist' if not path.exists() else 'is not a bag directory'
        raise BagError(f'cannot repair {path}: it {what}')
    old = read_metadata_yaml(path)
    files = _mcap_files(path, old)
    report = RepairReport(path, 'mcap', files=[f.name for f in files])
    hashes = {t.get('topic_metadata', {}).get('name'):
              t.get('topic_metadata', {}).get('type_description_hash')
              for t in old.get('topics_with_message_count') or []}
    custom_data = {str(k): str(v) for k, v in (old.get('custom_data') or {}).items()}
    file_infos, topics = [], {}
    for file in files:
        dropped = _repair_mcap(file, hashes, custom_data)
        report.rebuilt += [] if dropped is None else [file.name]
        report.dropped_bytes += dropped or 0
        info, file_topics = _contents(file)
        file_infos.append(info)
        for topic in file_topics:
            topic['type_description_hash'] = _type_hash(topic, hashes)
            key = (topic['name'], topic['type'])
            if key in topics:
                topics[key]['message_count'] += topic['message_count']
            else:
                topics[key] = topic
    info = build_metadata('mcap', file_infos, list(topics.values()), custom_data)
    try:
        write_metadata_yaml(path, info)
    except OSError as exc:
        raise BagError(f'cannot write the metadata of {path}: {exc}') from None
    report.counts = {t['name']: t['message_count'] for t in topics.values()}
    report.message_count = info['message_count']
    return report


def _mcap_files(path, old):
    """Return the MCAP files of a bag: those metadata.yaml names, then the others found."""
    found = {p.name: p for p in path.iterdir() if p.is_file() and p.suffix == '.mcap'}
    if any(p.suffix == '.db3' for p in path.iterdir()) and not found:
        raise BagError(f'cannot repair {path}: a sqlite3 bag needs no repair of its file; '
                       f'"ros2 bag reindex" rewrites its metadata')
    if not found:
        raise BagError(f'cannot repair {path}: no .mcap file in it')
    listed = [Path(name).name for name in old.get('relative_file_paths') or []]
    return [found[name] for name in listed if name in found] + sorted(
        (p for n, p in found.items() if n not in listed),
        key=lambda p: [int(s) if s.isdigit() else s for s in re.split(r'(\d+)', p.name)])


def _repair_mcap(file, hashes, custom_data):
    """Rewrite one MCAP file from its intact start unless it is complete; return bytes cut."""
    copy_dir = file.with_name(f'.{file.name}.repair')
    try:
        with open(file, 'rb') as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                raise BagError(f'cannot repair {file}: a live BagWriter (a recorder that is '
                               f'still recording?) holds it') from None
            if not _MAGIC.startswith(handle.read(len(_MAGIC))):
                raise BagError(f'cannot repair {file}: not an MCAP file (bad magic)')
            complete, data_end, kept = _scan(handle, hashes)
            if complete:
                return None
            size = os.fstat(handle.fileno()).st_size
            handle.seek(max(size - _FOOTER_SIZE, len(_MAGIC)))
            tail = handle.read()  # a footer record and the closing magic: a finished file
            if not data_end and len(tail) == _FOOTER_SIZE and tail[0] == Opcode.FOOTER \
                    and tail.endswith(_MAGIC):
                raise BagError(f'cannot repair {file}: it is a finished MCAP file whose '
                               f'data is damaged at byte {kept}; not cutting it')
            shutil.rmtree(copy_dir, ignore_errors=True)
            with BagWriter(copy_dir / file.stem, custom_data=custom_data,
                           flush_interval=None) as copy:
                _scan(handle, hashes, copy)
        os.replace(copy.storage_file, file)
        return size - kept
    except OSError as exc:
        raise BagError(f'cannot repair {file}: {exc.strerror or exc}') from None
    finally:
        shutil.rmtree(copy_dir, ignore_errors=True)


def _scan(handle, hashes, copy=None):
    """
    Read an MCAP file from its start; return ``(complete, data_end, kept)``.

    ``complete``: every record is intact; ``data_end``: the data section is; ``kept``: where
    its intact part ends.  The type hashes its channels carry go into ``hashes``, its topics
    and messages to ``copy`` if given.
    """
    handle.seek(0)
    records, kept, data_end = StreamReader(handle, validate_crcs=True).records, 0, False
    schemas, topics = {}, {}
    while True:
        try:
            record = next(records)
        except StopIteration:
            return True, data_end, kept
        except Exception:  # whatever does not parse ends the intact part
            return False, data_end, kept
        data_end |= isinstance(record, DataEnd)
        if data_end:
            continue
        kept = handle.tell()
        if isinstance(record, Channel) and record.metadata.get('topic_type_hash'):
            hashes[record.topic] = record.metadata['topic_type_hash']  # the file's own first
        if copy is None:
            continue
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.id not in topics:
            schema = schemas.get(record.schema_id)
            if schema is None:
                raise BagError(f'cannot repair {handle.name}: topic {record.topic} has no schema')
            topics[record.id] = record.topic
            copy.add_topic(record.topic, schema.name,
                           record.metadata.get('offered_qos_profiles', ''),
                           msgdef=schema.data.decode(),
                           type_hash=hashes.get(record.topic, ''))
        elif isinstance(record, Message) and record.channel_id in topics:
            copy.write(topics[record.channel_id], record.log_time, record.data,
                       publish_time_ns=record.publish_time)


def _contents(file):
    """Return ``(file_info, topics)`` of one complete MCAP file, read by rosbags."""
    try:
        with Reader(file) as reader:
            count = reader.message_count
            return (file.name, reader.start_time if count else 0,
                    reader.end_time - 1 if count else 0, count), [{
                        'name': c.topic, 'type': c.msgtype,
                        'serialization_format': c.ext.serialization_format,
                        'offered_qos_profiles': dump_qos_v9(c.ext.offered_qos_profiles),
                        'type_description_hash': c.digest, 'message_count': c.msgcount}
                        for c in reader.connections]
    except ReaderError as exc:
        raise BagError(f'cannot repair {file}: {exc}') from None


def _type_hash(topic, hashes):
    """Return a topic's type hash: its file's, else metadata.yaml's, else the Jazzy type's."""
    known = topic['type'] in jazzy_typestore().fielddefs
    return topic['type_description_hash'] or hashes.get(topic['name']) or (
        message_definition(topic['type'])[1] if known else '')
