"""The PD + feedforward law, the matching of inputs by stamp, and the hold on stale inputs."""

import pytest

from twolink_dynamics.control.pd_feedforward import (
    EffortController, joint_vector, pd_feedforward, StampedBuffer)

MS = 1_000_000


def controller(**kwargs):
    events = []
    law = EffortController((100.0, 50.0), (10.0, 5.0), max_age=0.05,
                           on_event=lambda state, text: events.append((state, text)), **kwargs)
    return law, events


def test_pd_feedforward_law():
    effort = pd_feedforward((100.0, 50.0), (10.0, 5.0), (1.0, 2.0), (0.5, -0.5), (0.9, 2.2),
                            (0.4, -0.3), (3.0, -4.0))
    assert effort == pytest.approx((100 * 0.1 + 10 * 0.1 + 3.0, 50 * -0.2 + 5 * -0.2 - 4.0))


def test_tracking_matches_feedforward_by_setpoint_stamp():
    law, events = controller()
    for k in range(5):
        law.add_setpoint(k * 10 * MS, (0.1 * k, 0.2), (1.0, 0.0))
        law.add_feedforward(k * 10 * MS, (float(k), -float(k)))
    command = law.update(30 * MS, (0.3, 0.2), (1.0, 0.0))
    assert command.state == 'tracking' and command.feedforward == (3.0, -3.0)
    assert command.effort == pytest.approx((3.0, -3.0))
    # Between setpoints: the newest one before, moved on by its velocity; its feedforward.
    command = law.update(35 * MS, (0.3, 0.2), (1.0, 0.0))
    assert command.feedforward == (3.0, -3.0)
    assert command.effort[0] == pytest.approx(100.0 * 0.005 + 3.0)
    assert events == [('tracking', 'tracking the setpoints with feedforward')]


def test_feedforward_lagging_one_sample_uses_the_previous_one():
    law, _ = controller()
    law.add_setpoint(0, (0.0, 0.0), (0.0, 0.0))
    law.add_feedforward(0, (1.0, 2.0))
    law.add_setpoint(10 * MS, (0.0, 0.0), (0.0, 0.0))
    assert law.update(10 * MS, (0.0, 0.0), (0.0, 0.0)).feedforward == (1.0, 2.0)


def test_no_setpoint_holds_where_the_arm_is_with_zero_feedforward():
    law, events = controller()
    command = law.update(0, (0.5, -0.5), (0.0, 0.0))
    assert command.state == 'no_setpoint' and command.feedforward == (0.0, 0.0)
    assert command.effort == (0.0, 0.0)
    command = law.update(MS, (0.6, -0.5), (0.1, 0.0))     # drifted: PD pulls back to 0.5
    assert command.effort == pytest.approx((100.0 * -0.1 + 10.0 * -0.1, 0.0))
    assert [e[0] for e in events] == ['no_setpoint']


def test_stale_setpoints_hold_and_report_once():
    law, events = controller()
    law.add_setpoint(0, (1.0, 1.0), (2.0, 2.0))
    law.add_feedforward(0, (5.0, 5.0))
    assert law.update(0, (1.0, 1.0), (2.0, 2.0)).state == 'tracking'
    for t in (60, 70, 80):
        command = law.update(t * MS, (1.1, 1.2), (0.0, 0.0))
        assert command.state == 'stale_setpoint'
        # Held at the position where the hold began, never driven by the old setpoint.
        assert command.feedforward == (0.0, 0.0)
        assert command.effort == pytest.approx((0.0, 0.0))
    assert [e[0] for e in events] == ['tracking', 'stale_setpoint']
    assert 'joint setpoints stopped arriving' in events[-1][1]
    assert law.counts['stale_setpoint'] == 3


def test_stale_feedforward_holds_with_zero_feedforward_and_recovers():
    law, events = controller()
    for k in range(20):
        law.add_setpoint(k * 10 * MS, (0.0, 0.0), (0.0, 0.0))
        if k < 5:
            law.add_feedforward(k * 10 * MS, (7.0, 7.0))
    assert law.update(40 * MS, (0.0, 0.0), (0.0, 0.0)).feedforward == (7.0, 7.0)
    command = law.update(150 * MS, (0.2, 0.0), (0.0, 0.0))
    assert command.state == 'stale_feedforward'
    assert command.feedforward == (0.0, 0.0) and command.effort == (0.0, 0.0)
    assert 'feedforward_effort stopped arriving' in events[-1][1]
    law.add_feedforward(190 * MS, (1.0, 1.0))
    command = law.update(190 * MS, (0.2, 0.0), (0.0, 0.0))
    assert command.state == 'tracking' and command.feedforward == (1.0, 1.0)
    assert [e[0] for e in events] == ['tracking', 'stale_feedforward', 'tracking']


def test_missing_feedforward_and_pd_only_mode():
    law, events = controller()
    law.add_setpoint(0, (0.1, 0.0), (0.0, 0.0))
    assert law.update(0, (0.0, 0.0), (0.0, 0.0)).state == 'no_feedforward'
    pd_only, _ = controller(use_feedforward=False)
    pd_only.add_setpoint(0, (0.1, 0.0), (0.0, 0.0))
    pd_only.add_feedforward(0, (9.0, 9.0))
    command = pd_only.update(0, (0.0, 0.0), (0.0, 0.0))
    assert command.state == 'tracking' and command.feedforward == (0.0, 0.0)
    assert command.effort == pytest.approx((10.0, 0.0))


def test_stamped_buffer_restarts_on_backward_stamp():
    buffer = StampedBuffer(depth=3)
    for t in (1, 2, 3, 4):
        buffer.add(t, t)
    assert len(buffer) == 3 and buffer.at_or_before(1) is None
    assert buffer.at_or_before(3) == (3, 3)
    buffer.add(2, 'restart')
    assert len(buffer) == 1 and buffer.newest() == (2, 'restart')
    buffer.add(2, 'replaced')
    assert len(buffer) == 1 and buffer.newest() == (2, 'replaced')


@pytest.mark.parametrize('kwargs', [
    {'kp': (1.0,), 'kd': (1.0, 1.0)},
    {'kp': (-1.0, 1.0), 'kd': (1.0, 1.0)},
    {'kp': (1.0, 1.0), 'kd': (float('nan'), 1.0)},
    {'kp': (1.0, 1.0), 'kd': (1.0, 1.0), 'max_age': 0.0},
])
def test_bad_gains_are_refused(kwargs):
    with pytest.raises(ValueError):
        EffortController(**kwargs)


def test_six_joint_law_and_hold():
    kp, kd = (400.0, 1000.0, 300.0, 90.0, 100.0, 7.0), (40.0, 100.0, 30.0, 9.0, 10.0, 0.7)
    law = EffortController(kp, kd, max_age=0.05, n=6)
    q_des, qd_des = (0.1, -1.5, 1.5, -1.5, -1.5, 0.2), (0.5, 0.1, -0.2, 0.3, 0.0, 1.0)
    feedforward = (1.0, 30.0, 10.0, 2.0, 0.5, 0.1)
    law.add_setpoint(0, q_des, qd_des)
    law.add_feedforward(0, feedforward)
    q, qd = (0.0, -1.4, 1.6, -1.5, -1.4, 0.0), (0.4, 0.0, 0.0, 0.3, 0.1, 0.9)
    command = law.update(0, q, qd)
    expected = [p * (a - b) + d * (c - e) + f for p, d, a, b, c, e, f in
                zip(kp, kd, q_des, q, qd_des, qd, feedforward)]
    assert command.state == 'tracking' and command.effort == pytest.approx(expected)
    held = law.update(100 * MS, q, (0.0,) * 6)           # stale setpoint: hold where it is
    assert held.state == 'stale_setpoint' and held.effort == (0.0,) * 6
    assert held.feedforward == (0.0,) * 6


@pytest.mark.parametrize('kp, kd, n', [
    ((1.0,) * 6, (1.0,) * 5, None), ((1.0,) * 6, (1.0,) * 6, 7), ((), (), None),
    ((1.0, float('inf')), (1.0, 1.0), 2), (('a', 1.0), (1.0, 1.0), 2),
])
def test_gains_of_the_wrong_length_or_value_are_refused(kp, kd, n):
    with pytest.raises(ValueError, match='k[pd]'):
        EffortController(kp, kd, n=n)


def test_joint_vector_defaults_and_refusals():
    assert joint_vector('kp', None, 3, 0.0, 100.0) == (100.0, 100.0, 100.0)
    assert joint_vector('kp', [1, 2], 2, 0.0) == (1.0, 2.0)
    with pytest.raises(ValueError, match="'kp' needs 3 finite values >= 0"):
        joint_vector("'kp'", [1.0, 2.0], 3, 0.0)
    with pytest.raises(ValueError, match='needs 2 finite values'):
        joint_vector('q0', [0.0, float('nan')], 2)
