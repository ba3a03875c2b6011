"""Bag writing and reading: round trips, rosbag2 format details, Fast CDR bytes, errors."""

import json
import os
from pathlib import Path
import subprocess
import sys

from hypothesis import given, settings, strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.serde import SerdeError
from twolink_dynamics.bag import (
    BagError, BagReader, BagWriter, CdrDecodeError, decode_cdr, encode_cdr,
    fastcdr_estimated_size, jazzy_typestore, message_class, message_definition,
    qos_profiles_yaml, read_messages,
)
import yaml

JS = 'sensor_msgs/msg/JointState'
JT = 'trajectory_msgs/msg/JointTrajectory'
DA = 'diagnostic_msgs/msg/DiagnosticArray'
T0 = 1_700_000_000_000_000_000
QOS = qos_profiles_yaml(depth=2000)

Time = message_class('builtin_interfaces/msg/Time')
Duration = message_class('builtin_interfaces/msg/Duration')
Header = message_class('std_msgs/msg/Header')


def header(stamp_ns, frame_id=''):
    return Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
                  frame_id=frame_id)


def joint_state(stamp_ns, position=(), velocity=(), effort=(), names=('joint1', 'joint2')):
    return message_class(JS)(header=header(stamp_ns), name=list(names),
                             position=np.array(position, dtype=float),
                             velocity=np.array(velocity, dtype=float),
                             effort=np.array(effort, dtype=float))


def trajectory(stamp_ns, positions, velocities=(), accelerations=(), effort=()):
    point = message_class('trajectory_msgs/msg/JointTrajectoryPoint')(
        positions=np.array(positions, dtype=float),
        velocities=np.array(velocities, dtype=float),
        accelerations=np.array(accelerations, dtype=float),
        effort=np.array(effort, dtype=float),
        time_from_start=Duration(sec=0, nanosec=1_000_000))
    return message_class(JT)(header=header(stamp_ns), joint_names=['joint1', 'joint2'],
                             points=[point])


def diagnostics(stamp_ns, level, values):
    status = message_class('diagnostic_msgs/msg/DiagnosticStatus')(
        level=level, name='twolink: feedforward', message='ok', hardware_id='sim',
        values=[message_class('diagnostic_msgs/msg/KeyValue')(key=k, value=v)
                for k, v in values])
    return message_class(DA)(header=header(stamp_ns), status=[status])


def sample_messages():
    """(topic, msgtype, timestamp, msg) of a small run, in write order (not time order)."""
    out = []
    for i in range(30):
        t = T0 + i * 1_000_000
        out.append(('/joint_setpoints', JT, t, trajectory(
            t, [0.1 * i, -0.2 * i], [1.0, 2.0], [0.5 * i, 0.0])))
        out.append(('/feedforward_effort', JS, t, joint_state(t, effort=[i * 1e-3, -i])))
        out.append(('/joint_states', JS, t, joint_state(
            t, position=[0.1 * i, 0.2], velocity=[1.0, -1.0], effort=[3.0, i])))
        if i % 10 == 0:
            out.append(('/diagnostics', DA, t, diagnostics(
                t, 0, [('max_effort', f'{i}.0'), ('case', 'fig05')])))
    # two late messages: the reader must still return bag time order
    out.append(('/joint_states', JS, T0 + 500, joint_state(T0 + 500, [9.0, 9.0])))
    out.append(('/feedforward_effort', JS, T0 - 7, joint_state(T0 - 7, effort=[5.0, 5.0])))
    return out


def write_sample_bag(path, storage='mcap', custom_data=None):
    """Write the sample messages with BagWriter, or a sqlite3 bag with rosbags' Writer."""
    messages = sample_messages()
    if storage == 'sqlite3':
        write_sqlite3_bag(path, messages, custom_data)
        return messages
    with BagWriter(path, custom_data=custom_data) as bag:
        for topic, msgtype in {(m[0], m[1]) for m in messages}:
            bag.add_topic(topic, msgtype, QOS)
        for topic, msgtype, t, msg in messages:
            bag.write(topic, t, encode_cdr(msg, msgtype))
    return messages


def write_sqlite3_bag(path, messages, custom_data=None):
    """Write ``(topic, msgtype, t, msg)`` to a sqlite3 bag with rosbags' public Writer."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as bag:
        connections = {topic: bag.add_connection(topic, msgtype, typestore=jazzy_typestore(),
                                                 offered_qos_profiles=parse_qos(QOS))
                       for topic, msgtype in sorted({(m[0], m[1]) for m in messages})}
        for key, value in (custom_data or {}).items():
            bag.set_custom_data(key, value)
        for topic, msgtype, t, msg in messages:
            bag.write(connections[topic], t, encode_cdr(msg, msgtype))


def _fields(msg):
    """Return the field names of a rosbags message as its type defines them."""
    return [name for name, _ in jazzy_typestore().fielddefs[msg.__msgtype__][1]
            if name != 'structure_needs_at_least_one_member']


def assert_same_message(a, b):
    """Compare two rosbags messages (or numpy arrays / lists / scalars) recursively."""
    if hasattr(a, '__dataclass_fields__'):
        assert type(a).__name__ == type(b).__name__
        for name in _fields(a):
            assert_same_message(getattr(a, name), getattr(b, name))
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, np.asarray(b))
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same_message(x, y)
    else:
        assert a == b


def time_sorted(messages):
    return sorted(messages, key=lambda m: m[2])


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip(tmp_path, storage):
    bag = tmp_path / 'run'
    written = write_sample_bag(bag, storage, {'case': 'fig05'})
    read = list(read_messages(bag))
    assert [m.timestamp_ns for m in read] == sorted(m[2] for m in written)
    expected = {(m[0], m[2]): m for m in written}
    assert len(read) == len(expected)
    for topic, msgtype, t, msg in read:
        w_topic, w_type, w_t, w_msg = expected[(topic, t)]
        assert msgtype == w_type
        assert_same_message(w_msg, msg)
    with BagReader(bag) as reader:
        assert reader.storage == storage and reader.version == 9
        assert reader.custom_data == {'case': 'fig05'}
        assert {t.name: t.message_count for t in reader.topics.values()} == {
            '/diagnostics': 3, '/feedforward_effort': 31, '/joint_setpoints': 30,
            '/joint_states': 31}
        assert reader.topics['/joint_setpoints'].msgtype == JT
        assert reader.duration_ns == (T0 + 29_000_000) - (T0 - 7)
    # only some topics
    only = list(read_messages(bag, topics=['/diagnostics']))
    assert [m.topic for m in only] == ['/diagnostics'] * 3
    assert only[0].msg.status[0].values[1].value == 'fig05'
    assert (bag / f'run{".mcap" if storage == "mcap" else ".db3"}').is_file()


def test_independent_mcap_reader(tmp_path):
    bag = tmp_path / 'run'
    written = time_sorted(write_sample_bag(bag))
    with open(bag / 'run.mcap', 'rb') as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(written)
        for schema in summary.schemas.values():
            assert schema.encoding == 'ros2msg'
            assert schema.data.decode() == message_definition(schema.name)[0]
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert channel.metadata['offered_qos_profiles'] == QOS
            assert channel.metadata['topic_type_hash'] == \
                message_definition(summary.schemas[channel.schema_id].name)[1]
        decoded = list(reader.iter_decoded_messages())
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert [m[2].log_time for m in decoded] == [m[2] for m in written]
    for (schema, channel, message, value), (topic, msgtype, t, msg) in zip(decoded, written):
        assert channel.topic == topic
        assert schema.name == msgtype
        if msgtype == JS:
            assert list(value.effort) == list(msg.effort)
            assert list(value.position) == list(msg.position)
            assert list(value.name) == list(msg.name)
        elif msgtype == JT:
            assert list(value.points[0].accelerations) == list(msg.points[0].accelerations)
            assert value.points[0].time_from_start.nanosec == 1_000_000
        else:
            assert value.status[0].values[0].key == 'max_effort'
        assert value.header.stamp.sec * 10**9 + value.header.stamp.nanosec == t
    stored = yaml.safe_load(meta['rosbag2']['serialized_metadata'])
    assert stored['version'] == 9 and stored['message_count'] == len(written)


def _share_type_hash(msgtype):
    """Return the RIHS01 hash of ``msgtype`` from an installed ROS share/ folder, if any."""
    package, _, name = msgtype.split('/')
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes + [sys.prefix]:
        path = Path(prefix, 'share', package, 'msg', f'{name}.json')
        if path.is_file():
            hashes = json.loads(path.read_text())['type_hashes']
            return next(h['hash_string'] for h in hashes if h['type_name'] == msgtype)
    return None


def test_metadata_yaml(tmp_path):
    bag = tmp_path / 'run'
    custom = {'case': 'fig05', 'params': json.dumps({'dt': 0.001, 'links': [1, 2]})}
    written = write_sample_bag(bag, custom_data=custom)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == os.environ.get('ROS_DISTRO', 'jazzy')
    assert info['relative_file_paths'] == ['run.mcap']
    assert info['message_count'] == len(written)
    assert info['custom_data'] == custom
    assert info['compression_mode'] == '' and info['compression_format'] == ''
    assert info['files'][0]['path'] == 'run.mcap'
    assert info['files'][0]['message_count'] == len(written)
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert set(topics) == {'/joint_setpoints', '/feedforward_effort', '/joint_states',
                           '/diagnostics'}
    qos = yaml.safe_load(QOS)
    for entry in topics.values():
        meta = entry['topic_metadata']
        assert meta['serialization_format'] == 'cdr'
        assert meta['offered_qos_profiles'] == qos
        assert meta['type_description_hash'].startswith('RIHS01_')
        official = _share_type_hash(meta['type'])
        if official is not None:
            assert meta['type_description_hash'] == official
    assert qos[0]['history'] == 'keep_last' and qos[0]['depth'] == 2000
    assert qos[0]['reliability'] == 'reliable' and qos[0]['durability'] == 'volatile'
    assert qos[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    # rosbags' own reader agrees
    with Reader(bag) as reader:
        assert reader.message_count == len(written)
        assert reader.storage.metadata.custom == custom


def test_qos_profiles_yaml_layout():
    text = qos_profiles_yaml('best_effort', 'transient_local', 'keep_all', 1)
    assert text.splitlines()[:4] == ['- history: keep_all', '  depth: 1',
                                     '  reliability: best_effort',
                                     '  durability: transient_local']
    assert text.splitlines()[-1] == '  avoid_ros_namespace_conventions: false'
    with pytest.raises(BagError):
        qos_profiles_yaml('reliably')
    with pytest.raises(BagError):
        qos_profiles_yaml(depth=-1)


def test_write_message_and_flush_interval(tmp_path):
    bag = tmp_path / 'run'
    with BagWriter(bag, flush_interval=0.0) as writer:
        writer.add_topic('/ff', JS)
        writer.write_message('/ff', T0, joint_state(T0, effort=[1.0, 2.0]))
        # flush_interval=0: that write flushed, so the message is on disk already
        info = yaml.safe_load((bag / 'metadata.yaml').read_text())
        assert info['rosbag2_bagfile_information']['message_count'] == 1
        assert writer.message_counts == {'/ff': 1}
    (msg,) = list(read_messages(bag))
    assert list(msg.msg.effort) == [1.0, 2.0]
    with pytest.raises(BagError, match='closed'):
        writer.write('/ff', T0, b'')


def test_writer_rejects_bad_use(tmp_path):
    with BagWriter(tmp_path / 'run') as writer:
        writer.add_topic('/ff', JS, QOS)
        with pytest.raises(BagError, match='already added'):
            writer.add_topic('/ff', JS, QOS)
        with pytest.raises(BagError, match='not added'):
            writer.write('/nope', T0, b'\x00\x01\x00\x00')
        with pytest.raises(BagError, match='timestamp'):
            writer.write('/ff', -1, b'\x00\x01\x00\x00')
        with pytest.raises(BagError, match='unknown message type'):
            writer.add_topic('/x', 'no_pkg/msg/Nothing', QOS)
        with pytest.raises(BagError, match='offered_qos_profiles'):
            writer.add_topic('/y', JS, '- history: [')
        with pytest.raises(BagError, match='str to str'):
            writer.set_custom_data('dt', 0.001)


# -- Fast CDR bytes ---------------------------------------------------------------------


def _rclpy_cases():
    """(msgtype, rclpy message) pairs with empty arrays, built lazily (rclpy is optional)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    def js(**kw):
        msg = JointState(name=['joint1', 'joint2'], **kw)
        msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
        msg.header.frame_id = 'base'
        return msg

    def jt(**kw):
        msg = JointTrajectory(joint_names=['joint1', 'joint2'],
                              points=[JointTrajectoryPoint(**kw)])
        msg.points[0].time_from_start.nanosec = 1000
        return msg

    status = DiagnosticStatus(level=b'\x01', name='ff', message='', hardware_id='',
                              values=[KeyValue(key='a', value='1')])
    return {
        'effort_only_joint_state': (JS, js(effort=[1.5, -2.25])),
        'position_only_joint_state': (JS, js(position=[0.5, 0.25])),
        'empty_joint_state': (JS, JointState()),
        'no_velocity_joint_state': (JS, js(position=[1.0, 2.0], effort=[3.0, 4.0])),
        'positions_only_trajectory': (JT, jt(positions=[0.1, 0.2])),
        'no_velocity_trajectory': (JT, jt(positions=[0.1, 0.2], accelerations=[1.0, 1.0])),
        'empty_trajectory': (JT, JointTrajectory()),
        'diagnostics_empty_values': (DA, DiagnosticArray(status=[DiagnosticStatus()])),
        'diagnostics': (DA, DiagnosticArray(status=[status])),
    }


CASES = ['effort_only_joint_state', 'position_only_joint_state', 'empty_joint_state',
         'no_velocity_joint_state', 'positions_only_trajectory', 'no_velocity_trajectory',
         'empty_trajectory', 'diagnostics_empty_values', 'diagnostics']


def _to_plain(msg):
    """Turn an rclpy or rosbags message into nested dicts / lists for comparison."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {k: _to_plain(getattr(msg, k)) for k in msg.get_fields_and_field_types()}
    if hasattr(msg, '__dataclass_fields__'):
        return {name: _to_plain(getattr(msg, name)) for name in _fields(msg)}
    if isinstance(msg, bytes):
        return int.from_bytes(msg, 'little')
    if isinstance(msg, (list, tuple, np.ndarray)) or type(msg).__name__ == 'array':
        return [_to_plain(x) for x in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    return msg


@pytest.mark.parametrize('case', CASES)
def test_decode_fastcdr_bytes_from_rclpy(case):
    serialization = pytest.importorskip('rclpy.serialization')
    msgtype, ros_msg = _rclpy_cases()[case]
    raw = serialization.serialize_message(ros_msg)
    decoded = decode_cdr(raw, msgtype)
    assert _to_plain(decoded) == _to_plain(ros_msg)
    # rclpy's length is exactly the Fast CDR estimate we compute
    assert fastcdr_estimated_size(decoded) == len(raw)
    surplus = len(raw) - len(encode_cdr(decoded))
    assert surplus % 4 == 0 and 0 <= surplus <= 16


def test_rosbags_alone_rejects_effort_only_joint_state():
    """The regression this layer exists for: plain rosbags cannot read these bytes."""
    serialization = pytest.importorskip('rclpy.serialization')
    cases = _rclpy_cases()
    rejected = []
    for case in CASES:
        msgtype, ros_msg = cases[case]
        raw = serialization.serialize_message(ros_msg)
        try:
            jazzy_typestore().deserialize_cdr(raw, msgtype)
        except SerdeError:
            rejected.append(case)
        decode_cdr(raw, msgtype)  # ours never fails on them
    assert 'effort_only_joint_state' in rejected
    assert 'position_only_joint_state' in rejected
    assert 'positions_only_trajectory' in rejected
    # the effort-only JointState carries 8 bytes more than its content
    msgtype, ros_msg = cases['effort_only_joint_state']
    raw = serialization.serialize_message(ros_msg)
    assert len(raw) - len(encode_cdr(decode_cdr(raw, msgtype))) == 8


def test_encode_cdr_is_read_by_rclpy():
    serialization = pytest.importorskip('rclpy.serialization')
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory
    msg = joint_state(T0 + 5, effort=[1.0, -1.0])
    back = serialization.deserialize_message(encode_cdr(msg), JointState)
    assert _to_plain(back) == _to_plain(msg)
    traj = trajectory(T0, [1.0, 2.0], [], [3.0, 4.0])
    back = serialization.deserialize_message(encode_cdr(traj), JointTrajectory)
    assert _to_plain(back) == _to_plain(traj)


floats = st.lists(st.floats(allow_nan=False, width=64), max_size=3)


@settings(max_examples=150, deadline=None)
@given(names=st.lists(st.text('abcxyz_', max_size=6), max_size=3), frame=st.text('ab', max_size=5),
       position=floats, velocity=floats, effort=floats)
def test_decode_random_rclpy_joint_states(names, frame, position, velocity, effort):
    serialization = pytest.importorskip('rclpy.serialization')
    from sensor_msgs.msg import JointState
    msg = JointState(name=names, position=position, velocity=velocity, effort=effort)
    msg.header.frame_id = frame
    raw = serialization.serialize_message(msg)
    decoded = decode_cdr(raw, JS)
    assert _to_plain(decoded) == _to_plain(msg)
    assert fastcdr_estimated_size(decoded) == len(raw)


@settings(max_examples=100, deadline=None)
@given(points=st.lists(st.tuples(floats, floats, floats, floats), max_size=3))
def test_decode_random_rclpy_trajectories(points):
    serialization = pytest.importorskip('rclpy.serialization')
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    msg = JointTrajectory(joint_names=['joint1'], points=[
        JointTrajectoryPoint(positions=p, velocities=v, accelerations=a, effort=e)
        for p, v, a, e in points])
    raw = serialization.serialize_message(msg)
    decoded = decode_cdr(raw, JT)
    assert _to_plain(decoded) == _to_plain(msg)
    assert fastcdr_estimated_size(decoded) == len(raw)


def test_decode_cdr_still_rejects_garbage():
    raw = encode_cdr(joint_state(T0, effort=[1.0, 2.0]))
    decode_cdr(raw + b'\x00' * 3, JS)  # 4-byte padding is fine
    with pytest.raises(CdrDecodeError, match='after its content'):
        decode_cdr(raw + b'\x00' * 16, JS)
    with pytest.raises(CdrDecodeError):
        decode_cdr(raw[:-5], JS)
    with pytest.raises(CdrDecodeError, match='encapsulation'):
        decode_cdr(b'\x07\x07' + raw[2:], JS)
    with pytest.raises(CdrDecodeError):
        decode_cdr(raw, DA)
    with pytest.raises(CdrDecodeError, match='unknown message type'):
        decode_cdr(raw, 'no_pkg/msg/Nothing')
    with pytest.raises(CdrDecodeError, match='16 bytes after its content'):
        decode_cdr(raw + b'\x00' * 16, JS)


def test_reader_decodes_fastcdr_bytes_in_a_bag(tmp_path):
    serialization = pytest.importorskip('rclpy.serialization')
    msgtype, ros_msg = _rclpy_cases()['effort_only_joint_state']
    raw = serialization.serialize_message(ros_msg)
    with BagWriter(tmp_path / 'run') as writer:
        writer.add_topic('/ff', msgtype, QOS)
        writer.write('/ff', T0, raw)
    (msg,) = list(read_messages(tmp_path / 'run'))
    assert list(msg.msg.effort) == [1.5, -2.25] and len(msg.msg.position) == 0
    with Reader(tmp_path / 'run') as reader:  # the bytes are stored as rclpy made them
        ((_, _, data),) = list(reader.messages())
        assert bytes(data) == bytes(raw)


# -- paths and failures -------------------------------------------------------------------


def test_overwrite_refusal(tmp_path):
    bag = tmp_path / 'run'
    write_sample_bag(bag)
    with pytest.raises(BagError, match='already holds a bag') as info:
        BagWriter(bag)
    assert str(bag) in str(info.value)
    assert len(list(read_messages(bag))) == len(sample_messages())  # untouched
    with BagWriter(bag, overwrite=True) as writer:
        writer.add_topic('/ff', JS)
        writer.write_message('/ff', T0, joint_state(T0, effort=[1.0, 1.0]))
    assert len(list(read_messages(bag))) == 1
    # a directory that is not a bag is never removed, an empty one is fine
    other = tmp_path / 'notes'
    other.mkdir()
    (other / 'todo.txt').write_text('keep me')
    with pytest.raises(BagError, match='not a bag'):
        BagWriter(other, overwrite=True)
    assert (other / 'todo.txt').read_text() == 'keep me'
    empty = tmp_path / 'empty'
    empty.mkdir()
    BagWriter(empty).close()
    with BagReader(empty) as reader:
        assert reader.message_count == 0


@pytest.mark.parametrize('where', ['under_file', 'proc'])
def test_unwritable_path(tmp_path, where):
    if where == 'under_file':
        blocker = tmp_path / 'plain_file'
        blocker.write_text('x')
        path = blocker / 'bag'
    else:
        path = Path('/proc/twolink_bag_test')
    with pytest.raises(BagError, match='cannot create bag') as info:
        BagWriter(path)
    assert str(path) in str(info.value)
    assert '\n' not in str(info.value)


def _write_to_dev_full(writer):
    """Point the descriptor of the writer's storage file at /dev/full: real ENOSPC."""
    with open('/dev/full', 'wb') as full:
        os.dup2(full.fileno(), writer._file.fileno())


def test_full_disk_dev_full(tmp_path):
    """Real ENOSPC from the kernel: the storage file's descriptor now writes to /dev/full."""
    if not os.path.exists('/dev/full'):
        pytest.skip('no /dev/full')
    bag = tmp_path / 'run'
    writer = BagWriter(bag, flush_interval=None, fsync=False)
    writer.add_topic('/ff', JS, QOS)
    writer.write_message('/ff', T0, joint_state(T0, effort=[1.0, 2.0]))
    _write_to_dev_full(writer)
    with pytest.raises(BagError, match='disk full') as info:
        writer.flush()
    assert str(bag) in str(info.value)
    with pytest.raises(BagError, match='failed earlier'):
        writer.write_message('/ff', T0 + 1, joint_state(T0, effort=[1.0, 2.0]))
    writer.close()  # releases the file without raising again
    writer.close()


def test_full_disk_on_write(tmp_path):
    """ENOSPC raised by the file's write while a full chunk is written out."""
    if not os.path.exists('/dev/full'):
        pytest.skip('no /dev/full')
    bag = tmp_path / 'run'
    writer = BagWriter(bag, flush_interval=None)
    writer.add_topic('/ff', JS, QOS)
    raw = encode_cdr(joint_state(T0, effort=np.zeros(2)))
    _write_to_dev_full(writer)
    with pytest.raises(BagError, match='disk full') as info:
        for i in range(100_000):  # the 1 MiB chunk fills and is written out
            writer.write('/ff', T0 + i, raw)
    assert str(bag) in str(info.value)
    assert 'No space left on device' in str(info.value)
    writer.close()


# -- reader errors --------------------------------------------------------------------------


def test_reader_errors(tmp_path):
    with pytest.raises(BagError, match='does not exist'):
        BagReader(tmp_path / 'missing')
    folder = tmp_path / 'folder'
    folder.mkdir()
    (folder / 'readme.txt').write_text('hello')
    with pytest.raises(BagError, match='not a bag'):
        BagReader(folder)
    with pytest.raises(BagError, match='not a bag'):
        BagReader(folder / 'readme.txt')
    bag = tmp_path / 'run'
    write_sample_bag(bag)
    with pytest.raises(BagError, match='no topic /nope'):
        list(read_messages(bag, topics=['/nope']))
    # corrupt storage file
    data = bytearray((bag / 'run.mcap').read_bytes())
    data[:8] = b'GARBAGE!'
    (bag / 'run.mcap').write_bytes(bytes(data))
    with pytest.raises(BagError, match='cannot read bag') as info:
        BagReader(bag)
    assert '\n' not in str(info.value)
    # bad metadata.yaml
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2')
    with pytest.raises(BagError, match='metadata.yaml'):
        BagReader(bag)
    # storage file without metadata.yaml: an interrupted recording
    (bag / 'metadata.yaml').unlink()
    with pytest.raises(BagError, match='repair'):
        BagReader(bag)


def test_reader_reads_bag_of_unknown_type(tmp_path):
    """Types outside the Jazzy store come from the message definition stored in the bag."""
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    text = 'float64[] values\nstring label\n'
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(text, 'twolink_test_msgs/msg/Sample'))
    sample = store.types['twolink_test_msgs/msg/Sample'](
        values=np.array([1.0, 2.0]), label='x')
    with BagWriter(tmp_path / 'run', typestore=store) as writer:
        writer.add_topic('/s', 'twolink_test_msgs/msg/Sample', QOS)
        writer.write_message('/s', T0, sample)
    (msg,) = list(read_messages(tmp_path / 'run'))
    assert list(msg.msg.values) == [1.0, 2.0] and msg.msg.label == 'x'


def test_library_imports_no_ros(tmp_path):
    """The bag layer and bag_tools stay usable on machines without ROS."""
    code = ('import sys\n'
            'import twolink_dynamics.bag, twolink_dynamics.tools.bag_tools\n'
            'bad = sorted(m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "rosidl_runtime_py", "sensor_msgs", "std_msgs"))\n'
            'assert not bad, bad\n')
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    subprocess.run([sys.executable, '-c', code], check=True, env=env, cwd=tmp_path)
