"""
compare_measured on recordings shaped like a real arm's (/joint_states, rclpy bytes).

The offline result is checked against the closed form, against dynamics_node fed the same
bag by bag_player, and the command's errors for unusable bags.
"""

from measured_bags import START_NS, write_joint_states_bag
import numpy as np
import pytest

from twolink_dynamics.analysis.measured import (accelerations, load_joint_states,
                                                local_polynomial, model_residuals,
                                                write_joint_states)
from twolink_dynamics.bag.reader import BagReader
from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split
from twolink_dynamics.tools import compare_measured

ROBOT = RobotParams()


def smooth_motion(rate=100.0, seconds=6.0):
    t = np.arange(int(seconds * rate) + 1) / rate
    q = np.stack([0.6 * np.sin(0.9 * t), -0.4 + 0.5 * np.sin(1.4 * t + 0.2)], -1)
    qd = np.stack([0.54 * np.cos(0.9 * t), 0.7 * np.cos(1.4 * t + 0.2)], -1)
    qdd = np.stack([-0.486 * np.sin(0.9 * t), -0.98 * np.sin(1.4 * t + 0.2)], -1)
    return t, q, qd, qdd


def test_write_joint_states_reads_back_as_written(tmp_path):
    """Stamps, fields and QoS as written; rclpy's bytes of the same recording read the same."""
    t, q, qd, _ = smooth_motion(seconds=0.5)
    effort = q * 3.0 - 1.0
    order = [1, 0]                                        # a non-contiguous column view
    ours, theirs = str(tmp_path / 'ours'), str(tmp_path / 'rclpy')
    write_joint_states(ours, t, q[:, order], qd[:, order], effort[:, order], ['b', 'a'],
                       fields=('position', 'effort'), start_ns=START_NS)
    write_joint_states_bag(theirs, t, q[:, order], qd[:, order], effort[:, order],
                           names=['b', 'a'], fields=('position', 'effort'))
    with BagReader(ours) as a, BagReader(theirs) as b:
        (qos,) = a.topics['/joint_states'].offered_qos_profiles
        assert qos['history'] == 'unknown' and qos['depth'] == 0  # as ros2 bag record stores
        assert b.topics['/joint_states'].offered_qos_profiles == [qos]
        pairs = list(zip(a.messages(), b.messages()))
    assert len(pairs) == len(t)
    for k, (mine, other) in enumerate(pairs):
        assert mine.timestamp_ns == other.timestamp_ns == START_NS + round(t[k] * 1e9)
        stamp = mine.msg.header.stamp
        assert stamp.sec * 10**9 + stamp.nanosec == mine.timestamp_ns
        assert mine.msg.header.stamp == other.msg.header.stamp
        assert list(mine.msg.name) == ['b', 'a'] and len(mine.msg.velocity) == 0
        np.testing.assert_array_equal(mine.msg.position, q[k, order])
        np.testing.assert_array_equal(mine.msg.position, other.msg.position)
        np.testing.assert_array_equal(mine.msg.effort, other.msg.effort)
    data = load_joint_states(ours, joint_names=['a', 'b'])
    np.testing.assert_array_equal(data.q, q)
    np.testing.assert_array_equal(data.effort, effort)
    assert data.qd is None and 'no velocity' in ' '.join(data.notes)


def test_savgol_residual_of_the_exact_model_is_small(tmp_path, capsys):
    t, q, qd, qdd = smooth_motion()
    effort = torque_split(ROBOT, q, qd, qdd).total + 0.01   # a known 0.01 N m offset
    bag = str(tmp_path / 'arm')
    write_joint_states_bag(bag, t, q, qd, effort)
    data = load_joint_states(bag)
    qd_s, qdd_s = accelerations(data, 'savgol', 21, 3)
    interior = slice(10, -10)
    np.testing.assert_allclose(qdd_s[interior], qdd[interior], atol=1e-4)
    result = model_residuals(ROBOT, data, qd_s, qdd_s)
    np.testing.assert_allclose(result.rms, 0.01, rtol=0.05)
    assert result.dominant == ['acc', 'grv']
    assert compare_measured.main([bag, '--plots', str(tmp_path / 'plots')]) == 0
    out = capsys.readouterr().out
    assert '| joint1 |' in out and 'GRV' in out
    assert (tmp_path / 'plots' / 'measured_tau2_vs_t.png').stat().st_size > 10_000


@pytest.mark.parametrize('fields, topic, message', [
    (('position', 'velocity', 'effort'), '/arm/joint_states', 'has no topic /joint_states'),
    (('position', 'velocity'), '/joint_states', 'effort'),
    (('velocity', 'effort'), '/joint_states', 'position'),
])
def test_unusable_bags_get_a_clear_error(fields, topic, message, tmp_path, capsys):
    t, q, qd, qdd = smooth_motion(seconds=0.5)
    bag = str(tmp_path / 'arm')
    write_joint_states_bag(bag, t, q, qd, q, topic=topic, fields=fields)
    assert compare_measured.main([bag]) == 2
    err = capsys.readouterr().err
    assert message in err and 'Traceback' not in err
    assert compare_measured.main([str(tmp_path / 'missing')]) == 2


def test_time_aware_savgol_equals_scipy_on_uniform_stamps():
    from scipy.signal import savgol_filter
    t, q, qd, qdd = smooth_motion()
    got = local_polynomial(t, qd, 21, 3, (0, 1))
    np.testing.assert_allclose(got[0], savgol_filter(qd, 21, 3, axis=0), atol=1e-12)
    np.testing.assert_allclose(got[1], savgol_filter(qd, 21, 3, deriv=1, delta=0.01, axis=0),
                               atol=1e-9)


def test_jittered_recording_without_velocity_and_with_extra_joints(tmp_path, capsys):
    rng = np.random.default_rng(1)
    t = smooth_motion(rate=500.0)[0]
    t = t + rng.uniform(-0.4e-3, 0.4e-3, len(t))                # jittered stamps
    t = t[np.sort(rng.choice(len(t), int(0.95 * len(t)), replace=False))]   # 5 % dropped
    q1, qd1, qdd1 = 0.6 * np.sin(0.9 * t), 0.54 * np.cos(0.9 * t), -0.486 * np.sin(0.9 * t)
    q = np.stack([q1, -0.4 + 0.5 * np.sin(1.4 * t + 0.2)], -1)
    qd = np.stack([qd1, 0.7 * np.cos(1.4 * t + 0.2)], -1)
    qdd = np.stack([qdd1, -0.98 * np.sin(1.4 * t + 0.2)], -1)
    effort = torque_split(ROBOT, q, qd, qdd).total
    bag = str(tmp_path / 'arm')
    extra = np.full((len(t), 1), 0.5)
    write_joint_states_bag(bag, t, *(np.hstack([extra, x[:, ::-1]]) for x in (q, qd, effort)),
                           names=('gripper', 'joint2', 'joint1'), fields=('position', 'effort'))
    data = load_joint_states(bag)
    assert data.qd is None and any('no velocity' in note for note in data.notes)
    qd_s, qdd_s = accelerations(data, 'savgol', 31, 4)
    interior = slice(20, -20)
    np.testing.assert_allclose(qd_s[interior], qd[interior], atol=1e-5)
    np.testing.assert_allclose(qdd_s[interior], qdd[interior], atol=1e-3)
    assert compare_measured.main([bag, '--window', '31', '--polyorder', '4']) == 0
    out = capsys.readouterr().out
    assert 'non-uniform' in out and 'gripper' in out
    assert compare_measured.main([bag, '--differentiator', 'backward']) == 2
    assert 'has none' in capsys.readouterr().err
