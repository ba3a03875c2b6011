"""compare_bags and the bag_tools command line."""

import math

import numpy as np
import pytest
from twolink_dynamics.analysis.bag_comparison import compare_bags, exceeds, format_comparison
from twolink_dynamics.bag import BagWriter, encode_cdr, message_class, qos_profiles_yaml
from twolink_dynamics.tools.bag_tools import main

JS = 'sensor_msgs/msg/JointState'
JT = 'trajectory_msgs/msg/JointTrajectory'
T0 = 1_700_000_000_000_000_000
N = 40


def _header(stamp):
    return message_class('std_msgs/msg/Header')(
        stamp=message_class('builtin_interfaces/msg/Time')(sec=stamp // 10**9,
                                                           nanosec=stamp % 10**9),
        frame_id='')


def _deltas(i):
    """Known per-message offset of joint2's effort in bag B: 0, 1e-6, 2e-6, 3e-6, ..."""
    return (i % 4) * 1e-6


def _write_bag(path, effort_offset=None, drop=(), extra_topic=False, position_nan=False):
    """Write a bag with joint states, effort-only feedforward and setpoint trajectories."""
    with BagWriter(path, custom_data={'case': 'compare'}) as bag:
        bag.add_topic('/joint_states', JS, qos_profiles_yaml())
        bag.add_topic('/feedforward_effort', JS, qos_profiles_yaml(depth=2000))
        bag.add_topic('/joint_setpoints', JT, qos_profiles_yaml(depth=2000))
        if extra_topic:
            bag.add_topic('/other_states', JS, qos_profiles_yaml())
        for i in range(N):
            stamp = T0 + i * 1_000_000
            bag_time = stamp + 12_345  # receive time differs from the stamp
            if i in drop:
                continue
            offset = effort_offset(i) if effort_offset else 0.0
            position = [0.01 * i, math.nan if position_nan and i == 3 else -0.02 * i]
            js = message_class(JS)(
                header=_header(stamp), name=['joint1', 'joint2'],
                position=np.array(position), velocity=np.array([0.5, -0.5]),
                effort=np.array([1.0 + i, 2.0 - i + offset]))
            bag.write('/joint_states', bag_time, encode_cdr(js))
            ff = message_class(JS)(
                header=_header(stamp), name=['joint1', 'joint2'], position=np.zeros(0),
                velocity=np.zeros(0), effort=np.array([0.1 * i, 0.2 * i + offset]))
            bag.write('/feedforward_effort', bag_time, encode_cdr(ff))
            point = message_class('trajectory_msgs/msg/JointTrajectoryPoint')(
                positions=np.array([0.1, 0.2]), velocities=np.array([1.0, 2.0]),
                accelerations=np.array([3.0 + offset, 4.0]), effort=np.zeros(0),
                time_from_start=message_class('builtin_interfaces/msg/Duration')(
                    sec=0, nanosec=0))
            traj = message_class(JT)(header=_header(stamp), joint_names=['joint1', 'joint2'],
                                     points=[point])
            bag.write('/joint_setpoints', bag_time, encode_cdr(traj))
            if extra_topic:
                bag.write('/other_states', bag_time, encode_cdr(js))
    return path


def test_identical_bags(tmp_path):
    a = _write_bag(tmp_path / 'a', position_nan=True)
    b = _write_bag(tmp_path / 'b', position_nan=True)
    result = compare_bags(a, b)
    assert set(result.topics) == {'/joint_states', '/feedforward_effort', '/joint_setpoints'}
    for topic in result.topics.values():
        assert topic.matched == N and topic.unmatched_a == topic.unmatched_b == 0
        assert topic.layout_mismatches == 0
        assert topic.max_abs == 0.0
    states = result.topics['/joint_states'].fields
    assert set(states) == {'position', 'velocity', 'effort'}
    assert set(states['effort']) == {'joint1', 'joint2'}
    assert states['position']['joint2'].count == N  # NaN == NaN
    assert set(result.topics['/feedforward_effort'].fields) == {'effort'}
    assert set(result.topics['/joint_setpoints'].fields) == \
        {'positions', 'velocities', 'accelerations'}
    assert not exceeds(result)
    assert 'within tolerance' in format_comparison(result)
    assert main(['compare', str(a), str(b)]) == 0


def test_known_difference(tmp_path, capsys):
    a = _write_bag(tmp_path / 'a')
    b = _write_bag(tmp_path / 'b', effort_offset=_deltas)
    result = compare_bags(a, b, tolerance=1e-9)
    deltas = np.array([_deltas(i) for i in range(N)])
    expected_max = deltas.max()
    expected_rms = math.sqrt(np.mean(deltas ** 2))
    for topic, fname in (('/joint_states', 'effort'), ('/feedforward_effort', 'effort'),
                         ('/joint_setpoints', 'accelerations')):
        joint = 'joint2' if fname == 'effort' else 'joint1'
        stats = result.topics[topic].fields[fname][joint]
        assert stats.count == N
        assert stats.max_abs == pytest.approx(expected_max, rel=1e-6)
        assert stats.rms == pytest.approx(expected_rms, rel=1e-6)
        other = 'joint1' if joint == 'joint2' else 'joint2'
        assert result.topics[topic].fields[fname][other].max_abs == 0.0
    assert result.topics['/joint_states'].fields['position']['joint1'].max_abs == 0.0
    assert exceeds(result)
    assert not exceeds(result, tolerance=1e-5)
    text = format_comparison(result)
    assert 'EXCEEDED' in text and '3.000e-06' in text
    capsys.readouterr()
    assert main(['compare', str(a), str(b), '--tolerance', '1e-9']) == 1
    out = capsys.readouterr().out
    assert 'EXCEEDED' in out and '/feedforward_effort' in out
    assert main(['compare', str(a), str(b), '--tolerance', '1e-3']) == 0
    assert main(['compare', str(a), str(b), '--topics', '/joint_states',
                 '--tolerance', '1e-3']) == 0


def test_unmatched_and_missing_topics(tmp_path, capsys):
    a = _write_bag(tmp_path / 'a', extra_topic=True)
    b = _write_bag(tmp_path / 'b', drop={5, 6, 7})
    result = compare_bags(a, b)
    assert result.only_in_a == ['/other_states']
    states = result.topics['/joint_states']
    assert states.matched == N - 3 and states.unmatched_a == 3 and states.unmatched_b == 0
    assert states.max_abs == 0.0
    assert exceeds(result) and not exceeds(result, allow_unmatched=True)
    assert '3 unmatched in A' in format_comparison(result)
    assert main(['compare', str(a), str(b)]) == 1
    assert main(['compare', str(a), str(b), '--allow-unmatched']) == 0
    named = compare_bags(a, b, topics=['/other_states', '/joint_states'])
    assert named.missing == ['/other_states'] and exceeds(named)


def test_layout_mismatch(tmp_path):
    a = _write_bag(tmp_path / 'a')
    b = tmp_path / 'b'
    with BagWriter(b) as bag:
        bag.add_topic('/joint_states', JS, qos_profiles_yaml())
        for i in range(N):
            stamp = T0 + i * 1_000_000
            js = message_class(JS)(
                header=_header(stamp), name=['joint1', 'joint3'],
                position=np.array([0.01 * i, -0.02 * i]), velocity=np.array([0.5, -0.5]),
                effort=np.zeros(0))
            bag.write('/joint_states', stamp, encode_cdr(js))
    result = compare_bags(a, b, topics=['/joint_states'])
    states = result.topics['/joint_states']
    assert states.layout_mismatches == N
    assert set(states.fields['position']) == {'joint1'}
    assert exceeds(result)


def test_cli_errors_and_info(tmp_path, capsys):
    a = _write_bag(tmp_path / 'a')
    assert main(['info', str(a)]) == 0
    out = capsys.readouterr().out
    assert '/feedforward_effort' in out and 'case: compare' in out and 'mcap' in out
    assert main(['compare', str(a), str(tmp_path / 'missing')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('bag_tools: error:') and err.count('\n') == 1
    assert 'Traceback' not in err
    assert main(['info', str(tmp_path)]) == 2
    assert main(['repair', str(tmp_path / 'missing')]) == 2
    assert capsys.readouterr().err.count('\n') == 2
    assert main(['compare', str(a)]) == 2  # usage error
    assert main(['frobnicate']) == 2
    assert main(['compare', str(a), str(a), '--tolerance', 'abc']) == 2
    assert main(['compare', str(a), str(a), '--tolerance', '-1']) == 2
    capsys.readouterr()
    assert main(['repair', str(a)]) == 0
    assert '/joint_setpoints: 40' in capsys.readouterr().out


def test_alignment_of_runs_started_at_different_times(tmp_path):
    """Two runs of a case, stamped start + t_k with different starts, pair up relatively."""
    a = _write_bag(tmp_path / 'a')
    later = tmp_path / 'later'
    with BagWriter(later) as bag:
        bag.add_topic('/feedforward_effort', JS, qos_profiles_yaml(depth=2000))
        for i in range(N):
            stamp = T0 + 3_600_123_456_789 + i * 1_000_000
            bag.write('/feedforward_effort', stamp, encode_cdr(message_class(JS)(
                header=_header(stamp), name=['joint1', 'joint2'], position=np.zeros(0),
                velocity=np.zeros(0), effort=np.array([0.1 * i, 0.2 * i + _deltas(i)]))))
    auto = compare_bags(a, later)
    assert auto.alignment == 'relative'
    ff = auto.topics['/feedforward_effort']
    assert ff.matched == N and ff.unmatched_a == ff.unmatched_b == 0
    assert ff.fields['effort']['joint2'].max_abs == pytest.approx(3e-6, rel=1e-6)
    exact = compare_bags(a, later, align='stamp')
    assert exact.topics['/feedforward_effort'].unmatched_a == N and exceeds(exact)
    assert compare_bags(a, a).alignment == 'stamp'
    assert main(['compare', str(a), str(later), '--tolerance', '1e-5']) == 0
    assert main(['compare', str(a), str(later), '--align', 'stamp']) == 1
