"""Crash safety: flushed data survives SIGKILL, and repair_bag makes the bag readable."""

import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from twolink_dynamics.bag import (
    BagError, BagReader, BagWriter, encode_cdr, jazzy_typestore, message_class, qos_profiles_yaml,
    read_messages, repair_bag,
)
import yaml

REPO = Path(__file__).resolve().parents[2]
JS = 'sensor_msgs/msg/JointState'
DA = 'diagnostic_msgs/msg/DiagnosticArray'
T0 = 1_700_000_000_000_000_000
STEP_NS = 2_000_000          # the child writes at most one message per 2 ms ...
RATE = 10**9 // STEP_NS      # ... so 1 s of data is at most RATE messages
FLUSH_PERIOD = 0.5

CHILD = r"""
import os
import sys
import time

import numpy as np
from twolink_dynamics.bag import BagWriter, encode_cdr, message_class, qos_profiles_yaml

bag, log_path = sys.argv[1], sys.argv[2]
T0, STEP_NS, FLUSH_PERIOD = int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
JointState = message_class('sensor_msgs/msg/JointState')
Header = message_class('std_msgs/msg/Header')
Time = message_class('builtin_interfaces/msg/Time')
log = open(log_path, 'w', buffering=1)  # one write() per line: survives SIGKILL
writer = BagWriter(bag, flush_interval=None, custom_data={'producer': 'sigkill child'})
writer.add_topic('/feedforward_effort', 'sensor_msgs/msg/JointState',
                 qos_profiles_yaml(depth=2000))
n = 0
last_flush = time.monotonic()
while True:
    stamp = T0 + n * STEP_NS
    msg = JointState(
        header=Header(stamp=Time(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id=''),
        name=['joint1', 'joint2'], position=np.zeros(0), velocity=np.zeros(0),
        effort=np.array([n * 1e-3, -2.0 * n]))
    writer.write('/feedforward_effort', stamp, encode_cdr(msg))
    n += 1
    log.write(f'w {n}\n')
    if time.monotonic() - last_flush >= FLUSH_PERIOD:
        writer.flush()
        log.write(f'f {n}\n')
        os.fsync(log.fileno())
        last_flush = time.monotonic()
    time.sleep(STEP_NS * 1e-9)
"""


def _log_counts(log_path):
    written = flushed = 0
    flushes = 0
    for line in Path(log_path).read_text().splitlines():
        kind, _, value = line.partition(' ')
        if kind == 'w' and value.isdigit():
            written = int(value)
        elif kind == 'f' and value.isdigit():
            flushed = int(value)
            flushes += 1
    return written, flushed, flushes


def _run_and_kill(tmp_path, flushes_before_kill=4):
    """Start the writing child, SIGKILL it mid-recording; return (bag, written, flushed)."""
    script = tmp_path / 'child.py'
    script.write_text(CHILD)
    bag = tmp_path / 'run'
    log = tmp_path / 'child.log'
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    proc = subprocess.Popen(
        [sys.executable, str(script), str(bag), str(log), str(T0), str(STEP_NS),
         str(FLUSH_PERIOD)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and proc.poll() is None:
            if log.exists() and _log_counts(log)[2] >= flushes_before_kill:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.stderr.read().decode()
        assert _log_counts(log)[2] >= flushes_before_kill, 'child did not flush in time'
        time.sleep(random.uniform(0.0, FLUSH_PERIOD))  # anywhere between two flushes
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    written, flushed, _ = _log_counts(log)
    return bag, written, flushed


def test_sigkill_then_repair(tmp_path):
    bag, written, flushed = _run_and_kill(tmp_path)
    assert flushed > 0
    with pytest.raises(BagError, match='repair'):
        BagReader(bag)  # no footer, no summary: not readable as it is
    report = repair_bag(bag)
    recovered = report.counts['/feedforward_effort']
    # everything flushed is back, nothing that was never written, and at most ~1 s lost
    assert flushed <= recovered <= written
    assert written - recovered <= RATE, (written, flushed, recovered)
    # the recovered messages are exactly the first ones written, in order
    msgs = list(read_messages(bag))
    assert len(msgs) == recovered == report.message_count
    stamps = np.array([m.timestamp_ns for m in msgs])
    np.testing.assert_array_equal(stamps, T0 + np.arange(recovered) * STEP_NS)
    for i in (0, recovered // 2, recovered - 1):
        msg = msgs[i].msg
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamps[i]
        assert list(msg.effort) == [i * 1e-3, -2.0 * i] and len(msg.position) == 0
    with BagReader(bag) as reader:
        assert reader.custom_data == {'producer': 'sigkill child'}
        assert reader.version == 9 and reader.storage == 'mcap'
    with Reader(bag) as reader:  # rosbags directly
        assert reader.message_count == recovered
        assert sum(1 for _ in reader.messages()) == recovered
    with open(bag / 'run.mcap', 'rb') as handle:  # the independent mcap reader
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        assert reader.get_summary().statistics.message_count == recovered
        decoded = [d for _, _, _, d in reader.iter_decoded_messages()]
    assert len(decoded) == recovered
    assert list(decoded[-1].effort) == [(recovered - 1) * 1e-3, -2.0 * (recovered - 1)]
    # repairing again changes nothing
    again = repair_bag(bag)
    assert again.counts == report.counts and not again.rebuilt


def _header(stamp):
    return message_class('std_msgs/msg/Header')(stamp=message_class('builtin_interfaces/msg/Time')(
        sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id='')


def _joint_state(stamp, value):
    return message_class(JS)(header=_header(stamp), name=['joint1', 'joint2'],
                             position=np.zeros(0), velocity=np.zeros(0),
                             effort=np.array([value, 1.0]))


def _write(bag, count, flush_every=None):
    writer = BagWriter(bag, flush_interval=None, custom_data={'case': 'fig10'})
    writer.add_topic('/ff', JS, qos_profiles_yaml())
    writer.add_topic('/diagnostics', DA, qos_profiles_yaml(depth=10))
    status = message_class('diagnostic_msgs/msg/DiagnosticStatus')(
        level=0, name='x', message='', hardware_id='', values=[])
    for i in range(count):
        stamp = T0 + i * STEP_NS
        writer.write('/ff', stamp, encode_cdr(_joint_state(stamp, float(i))))
        if i % 7 == 0:
            writer.write('/diagnostics', stamp, encode_cdr(
                message_class(DA)(header=_header(stamp), status=[status])))
        if flush_every and (i + 1) % flush_every == 0:
            writer.flush()
    return writer


def test_flush_puts_everything_on_disk(tmp_path):
    """A copy taken right after flush() (as after a crash) holds every message."""
    writer = _write(tmp_path / 'run', 300, flush_every=100)
    crashed = tmp_path / 'crashed'
    shutil.copytree(tmp_path / 'run', crashed)
    writer.write_message('/ff', T0 + 10**9, message_class(JS)(
        header=message_class('std_msgs/msg/Header')(
            stamp=message_class('builtin_interfaces/msg/Time')(sec=0, nanosec=0),
            frame_id=''),
        name=[], position=np.zeros(0), velocity=np.zeros(0), effort=np.zeros(0)))
    writer.close()
    (crashed / 'run.mcap').rename(crashed / 'crashed.mcap')
    (crashed / 'metadata.yaml').unlink()  # neither metadata.yaml nor summary
    report = repair_bag(crashed)
    assert report.counts == {'/ff': 300, '/diagnostics': 43}
    assert report.dropped_bytes == 0 and report.rebuilt == ['crashed.mcap']
    msgs = list(read_messages(crashed, topics='/ff'))
    assert [m.msg.effort[0] for m in msgs] == [float(i) for i in range(300)]
    info = yaml.safe_load((crashed / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['relative_file_paths'] == ['crashed.mcap']
    assert len(list(read_messages(tmp_path / 'run'))) == 344  # the original closed normally


def test_repair_any_truncation(tmp_path):
    """Cut a complete bag at many places: repair always yields a readable prefix."""
    writer = _write(tmp_path / 'full', 600, flush_every=150)
    writer.close()
    full = (tmp_path / 'full' / 'full.mcap').read_bytes()
    all_msgs = list(read_messages(tmp_path / 'full'))
    with open(tmp_path / 'full' / 'full.mcap', 'rb') as handle:
        chunks = make_reader(handle).get_summary().chunk_indexes
    assert len(chunks) >= 4
    rng = random.Random(5)
    cuts = {0, 5, 8, 20, len(full) - 1, len(full) - 40, len(full) - 100}
    cuts |= {rng.randrange(len(full)) for _ in range(25)}
    for chunk in chunks:  # inside a chunk, right after it, inside its message indexes
        end = chunk.chunk_start_offset + chunk.chunk_length
        cuts |= {chunk.chunk_start_offset + 30, end, end + 3, end + chunk.message_index_length
                 - 1, end + chunk.message_index_length}
    for cut in sorted(cuts):
        bag = tmp_path / f'cut{cut}'
        bag.mkdir()
        (bag / f'cut{cut}.mcap').write_bytes(full[:cut])
        report = repair_bag(bag)
        msgs = list(read_messages(bag))
        assert len(msgs) == report.message_count
        assert [(m.topic, m.timestamp_ns) for m in msgs] == \
            [(m.topic, m.timestamp_ns) for m in all_msgs[:len(msgs)]], cut
        with open(bag / f'cut{cut}.mcap', 'rb') as handle:
            reader = make_reader(handle)
            assert sum(1 for _ in reader.iter_messages()) == len(msgs)
        if cut >= len(full) - 100:  # only the summary was lost
            assert len(msgs) == len(all_msgs)


def test_repair_complete_bag_and_stale_metadata(tmp_path):
    writer = _write(tmp_path / 'run', 50)
    writer.close()
    before = (tmp_path / 'run' / 'run.mcap').read_bytes()
    meta = tmp_path / 'run' / 'metadata.yaml'
    stale = yaml.safe_load(meta.read_text())
    stale['rosbag2_bagfile_information']['message_count'] = 3
    meta.write_text(yaml.safe_dump(stale))
    report = repair_bag(tmp_path / 'run')
    assert report.rebuilt == [] and report.message_count == 58
    assert (tmp_path / 'run' / 'run.mcap').read_bytes() == before  # file left as it was
    info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 58 and info['custom_data'] == {'case': 'fig10'}


def test_repair_refuses_a_sqlite3_bag(tmp_path):
    """A db3 bag (rosbags' public Writer) is left alone: ros2 bag reindex is its tool."""
    bag = tmp_path / 'run'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        ff = writer.add_connection('/ff', JS, typestore=jazzy_typestore())
        for i in range(10):
            writer.write(ff, T0 + i, encode_cdr(_joint_state(T0 + i, float(i))))
    (bag / 'metadata.yaml').unlink()
    before = (bag / 'run.db3').read_bytes()
    with pytest.raises(BagError, match='ros2 bag reindex'):
        repair_bag(bag)
    assert (bag / 'run.db3').read_bytes() == before and not (bag / 'metadata.yaml').exists()


def test_repair_errors(tmp_path):
    with pytest.raises(BagError, match='does not exist'):
        repair_bag(tmp_path / 'missing')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='no .mcap file'):
        repair_bag(tmp_path / 'empty')
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'junk.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(BagError, match='not an MCAP file'):
        repair_bag(tmp_path / 'junk')


def test_repair_refuses_to_cut_a_finished_but_damaged_file(tmp_path):
    writer = _write(tmp_path / 'run', 600, flush_every=150)
    writer.close()
    path = tmp_path / 'run' / 'run.mcap'
    data = bytearray(path.read_bytes())
    with open(path, 'rb') as handle:
        first = make_reader(handle).get_summary().chunk_indexes[0]
    data[first.chunk_start_offset + 60] ^= 0xFF  # inside the first chunk's records
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match='damaged'):
        repair_bag(tmp_path / 'run')
    assert path.read_bytes() == bytes(data)


def test_repair_keeps_off_a_bag_that_is_being_written(tmp_path):
    """A live writer's bag is refused, untouched; once the writer is gone it is repaired."""
    writer = _write(tmp_path / 'run', 120, flush_every=50)
    before = (tmp_path / 'run' / 'run.mcap').read_bytes()
    with pytest.raises(BagError, match='live BagWriter'):
        repair_bag(tmp_path / 'run')
    assert (tmp_path / 'run' / 'run.mcap').read_bytes() == before
    writer.abort()  # as a killed recorder: the lock goes with the file
    assert repair_bag(tmp_path / 'run').counts == {'/ff': 100, '/diagnostics': 15}


def test_repair_takes_a_type_hash_from_the_file(tmp_path):
    """A type outside Jazzy keeps the hash its channel carries when metadata.yaml is lost."""
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg('float64 value\n', 'twolink_test_msgs/msg/Value'))
    value = store.types['twolink_test_msgs/msg/Value']
    expected = store.hash_rihs01('twolink_test_msgs/msg/Value')
    for name, complete in (('closed', True), ('killed', False)):
        writer = BagWriter(tmp_path / name, flush_interval=None, typestore=store)
        writer.add_topic('/v', 'twolink_test_msgs/msg/Value', qos_profiles_yaml())
        for i in range(20):
            writer.write_message('/v', T0 + i, value(value=float(i)))
        writer.flush()
        writer.close() if complete else writer.abort()
        (tmp_path / name / 'metadata.yaml').unlink()
        report = repair_bag(tmp_path / name)
        assert report.counts == {'/v': 20} and bool(report.rebuilt) is not complete
        info = yaml.safe_load((tmp_path / name / 'metadata.yaml').read_text())
        (topic,) = info['rosbag2_bagfile_information']['topics_with_message_count']
        assert topic['topic_metadata']['type_description_hash'] == expected, name
        values = [m.msg.value for m in read_messages(tmp_path / name)]
        assert values == [float(i) for i in range(20)]
