"""
Check the bang-bang profile (3.5)-(3.9) against facts that do not depend on its formulas.

Numerical integration of the acceleration must give the velocity and of the velocity the
position; the end points, the mid-point velocity (3.8) and the acceleration (3.6) are those the
paper states; the durations are those of the paper's runs.
"""

import math

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
from scipy.integrate import cumulative_trapezoid

from twolink_dynamics.model.bang_bang_profile import (
    bang_bang_profile, duration_from_speed, sample_count)

MOTIONS = [
    # (theta0, theta_f, T): one joint, two joints, three joints with one at rest.
    ([0.3], [-1.2], 2.0),
    ([-math.pi / 4, -math.pi / 2], [math.pi / 4, math.pi / 4], 6.0),
    ([0.1, 2.0, -0.5], [0.1, -1.0, 0.25], 0.8),
]
DEG_PER_S_15 = math.radians(15.0)
DEG_PER_S_30 = math.radians(30.0)


def _grid(duration, halves=2000):
    """Uniform grid on [0, T] that holds T/2 as a sample (index ``halves``)."""
    return np.linspace(0.0, duration, 2 * halves + 1)


@pytest.mark.parametrize('theta0, theta_f, duration', MOTIONS)
def test_output_shape_is_samples_by_joints(theta0, theta_f, duration):
    """q, qd and qdd are float arrays of shape (samples, joints)."""
    t = _grid(duration, 10)
    motion = bang_bang_profile(t, theta0, theta_f, duration)
    for array in motion:
        assert array.shape == (t.size, len(theta0))
        assert array.dtype == float
    single = bang_bang_profile(0.25 * duration, theta0, theta_f, duration)
    assert single.q.shape == (1, len(theta0))


@pytest.mark.parametrize('theta0, theta_f, duration', MOTIONS)
def test_integrated_velocity_reproduces_position(theta0, theta_f, duration):
    """Trapezoid integral of qd (piecewise linear, kink at a sample) gives q, also outside."""
    t = np.concatenate([np.linspace(-0.5, 0.0, 51)[:-1], _grid(duration),
                        duration + np.linspace(0.0, 0.5, 51)[1:]])
    motion = bang_bang_profile(t, theta0, theta_f, duration)
    integral = motion.q[0] + cumulative_trapezoid(motion.qd, t, axis=0, initial=0.0)
    assert_allclose(integral, motion.q, rtol=0, atol=1e-12)


@pytest.mark.parametrize('theta0, theta_f, duration', MOTIONS)
def test_integrated_velocity_on_an_unaligned_grid(theta0, theta_f, duration):
    """Without T/2 on the grid the trapezoid error stays below a h^2 (one kink)."""
    t = np.linspace(0.0, duration, 1001) + 0.37 * duration / 1000
    t = np.concatenate([[0.0], t[t < duration], [duration]])
    motion = bang_bang_profile(t, theta0, theta_f, duration)
    accel = 4.0 * np.abs(np.subtract(theta_f, theta0)) / duration ** 2
    step = duration / 1000
    integral = motion.q[0] + cumulative_trapezoid(motion.qd, t, axis=0, initial=0.0)
    assert_array_equal(np.abs(integral - motion.q) <= accel * step ** 2 + 1e-12, True)


@pytest.mark.parametrize('theta0, theta_f, duration', MOTIONS)
def test_integrated_acceleration_reproduces_velocity(theta0, theta_f, duration):
    """Each half integrates exactly; across the switch the trapezoid is off by a h only."""
    halves = 2000
    t = _grid(duration, halves)
    step = duration / (2 * halves)
    motion = bang_bang_profile(t, theta0, theta_f, duration)
    first = slice(0, halves + 1)
    integral = motion.qd[0] + cumulative_trapezoid(motion.qdd[first], t[first], axis=0,
                                                   initial=0.0)
    assert_allclose(integral, motion.qd[first], rtol=0, atol=1e-12)
    second = slice(halves + 1, None)
    integral = motion.qd[halves + 1] + cumulative_trapezoid(
        motion.qdd[second], t[second], axis=0, initial=0.0)
    assert_allclose(integral, motion.qd[second], rtol=0, atol=1e-12)
    whole = motion.qd[0] + cumulative_trapezoid(motion.qdd, t, axis=0, initial=0.0)
    accel = 4.0 * np.abs(np.subtract(theta_f, theta0)) / duration ** 2
    assert_array_equal(np.abs(whole - motion.qd) <= accel * step + 1e-12, True)


@pytest.mark.parametrize('theta0, theta_f, duration', MOTIONS)
def test_the_papers_values(theta0, theta_f, duration):
    """q(0) = theta0, q(T) = theta_f, q(T/2) the middle, qd(T/2) = 2 dtheta/T, a = 4 dtheta/T^2."""
    theta0, theta_f = np.array(theta0), np.array(theta_f)
    dtheta = theta_f - theta0
    motion = bang_bang_profile([0.0, duration / 2.0, duration], theta0, theta_f, duration)
    assert_array_equal(motion.q[0], theta0)
    assert_allclose(motion.q[2], theta_f, rtol=0, atol=1e-15)
    assert_allclose(motion.q[1], 0.5 * (theta0 + theta_f), rtol=0, atol=1e-15)
    assert_array_equal(motion.qd[[0, 2]], 0.0)
    assert_allclose(motion.qd[1], 2.0 * dtheta / duration, rtol=1e-15, atol=0)
    t = np.linspace(0.0, duration, 101)
    motion = bang_bang_profile(t, theta0, theta_f, duration)
    accel = 4.0 * dtheta / duration ** 2
    assert_allclose(motion.qdd[t <= duration / 2], np.broadcast_to(
        accel, motion.qdd[t <= duration / 2].shape), rtol=1e-15, atol=0)
    assert_allclose(motion.qdd[t > duration / 2], np.broadcast_to(
        -accel, motion.qdd[t > duration / 2].shape), rtol=1e-15, atol=0)
    # Peak speed at T/2 and symmetric velocity: qd(t) = qd(T - t).
    assert_allclose(np.max(np.abs(motion.qd), axis=0), np.abs(2.0 * dtheta / duration),
                    rtol=1e-14)
    assert_allclose(motion.qd, motion.qd[::-1], rtol=0, atol=1e-14)


@pytest.mark.parametrize('theta0, theta_f, duration', MOTIONS)
def test_continuity_and_switching(theta0, theta_f, duration):
    """Positions and velocities are continuous at T/2 and T; qdd is left-continuous, 0 after."""
    eps = 1e-9 * duration
    half = duration / 2.0
    t = [half - eps, half, half + eps, duration - eps, duration, duration + eps, -eps, 0.0]
    motion = bang_bang_profile(t, theta0, theta_f, duration)
    accel = 4.0 * np.subtract(theta_f, theta0) / duration ** 2
    speed_bound = np.abs(2.0 * np.subtract(theta_f, theta0) / duration)
    for left, mid, right in ((0, 1, 2), (3, 4, 5)):
        assert_array_equal(np.abs(motion.q[right] - motion.q[left]) <= 2 * eps * speed_bound
                           + 1e-15, True)
        assert_array_equal(np.abs(motion.qd[right] - motion.qd[left])
                           <= 2 * eps * np.abs(accel) + 1e-15, True)
    assert_allclose(motion.qdd[0], accel, rtol=1e-15)
    assert_allclose(motion.qdd[1], accel, rtol=1e-15)
    assert_allclose(motion.qdd[2], -accel, rtol=1e-15)
    assert_allclose(motion.qdd[4], -accel, rtol=1e-15)
    assert_array_equal(motion.qdd[5], 0.0)
    assert_array_equal(motion.qdd[6], 0.0)
    assert_allclose(motion.qdd[7], accel, rtol=1e-15)


@pytest.mark.parametrize('theta0, theta_f, duration', MOTIONS)
def test_rest_outside_the_motion(theta0, theta_f, duration):
    """Before 0 the joints rest at theta0, after T at theta_f."""
    motion = bang_bang_profile([-5.0, -1e-3, duration + 1e-3, duration + 100.0],
                               theta0, theta_f, duration)
    assert_array_equal(motion.q[:2], np.broadcast_to(theta0, (2, len(theta0))))
    assert_allclose(motion.q[2:], np.broadcast_to(theta_f, (2, len(theta0))), atol=1e-15)
    assert_array_equal(motion.qd, 0.0)
    assert_array_equal(motion.qdd, 0.0)


def test_joints_share_the_duration():
    """Each joint of one motion equals the same joint moved alone in the same T."""
    theta0, theta_f, duration = [0.2, -1.0, 0.5], [1.7, -0.9, 0.5], 3.0
    t = np.linspace(-0.5, duration + 0.5, 701)
    together = bang_bang_profile(t, theta0, theta_f, duration)
    for j in range(3):
        alone = bang_bang_profile(t, [theta0[j]], [theta_f[j]], duration)
        for joint, single in zip(together, alone):
            assert_array_equal(joint[:, j], single[:, 0])
    # All joints stop at T and the joint without travel never moves.
    reached = np.abs(together.q - np.array(theta_f)) < 1e-12
    assert_array_equal(reached[t >= duration], True)
    assert not reached[(t > 0) & (t < duration)][:, :2].any()
    assert_array_equal(together.q[:, 2], 0.5)


@pytest.mark.parametrize('theta0, theta_f, duration, message', [
    ([0.0, 0.0], [1.0], 1.0, 'joints'),
    ([0.0], [1.0, 2.0], 1.0, 'joints'),
    ([], [], 1.0, 'non-empty'),
    ([0.0, math.nan], [1.0, 1.0], 1.0, 'finite'),
    ([0.0, 0.0], [1.0, math.inf], 1.0, 'finite'),
    ([0.0], [1.0], 0.0, 'duration'),
    ([0.0], [1.0], -2.0, 'duration'),
    ([0.0], [1.0], math.nan, 'duration'),
    ([0.0], [1.0], math.inf, 'duration'),
])
def test_profile_errors(theta0, theta_f, duration, message):
    """Mismatched joints, empty or non-finite angles and T <= 0 are refused."""
    with pytest.raises(ValueError, match=message):
        bang_bang_profile([0.0, 0.5], theta0, theta_f, duration)


def test_duration_of_the_papers_runs():
    """fig05 (-90 -> 45 deg at 15 deg/s average) takes 9 s, fig22 (90 deg) 6 s."""
    fig05 = ([0.0, math.radians(-90.0)], [0.0, math.radians(45.0)])
    fig22 = ([math.radians(-45.0)] * 2, [math.radians(45.0)] * 2)
    assert duration_from_speed(*fig05, average_speed=DEG_PER_S_15) == pytest.approx(9.0)
    assert duration_from_speed(*fig22, average_speed=DEG_PER_S_15) == pytest.approx(6.0)
    for motion in (fig05, fig22):
        assert duration_from_speed(*motion, peak_speed=DEG_PER_S_30) == pytest.approx(
            duration_from_speed(*motion, average_speed=DEG_PER_S_15), rel=1e-15)
    # The largest travel decides, whatever its sign or joint.
    assert duration_from_speed([0.5, 0.0], [0.4, -3.0], average_speed=1.5) == pytest.approx(2.0)


@pytest.mark.parametrize('theta0, theta_f, duration', MOTIONS)
def test_duration_gives_the_requested_speeds(theta0, theta_f, duration):
    """With T from a peak speed the fastest joint peaks at it; from an average, averages it."""
    theta0, theta_f = np.array(theta0), np.array(theta_f)
    t = np.linspace(0.0, 1.0, 2001)
    for speed in (0.2, 1.0, 4.5):
        peak_duration = duration_from_speed(theta0, theta_f, peak_speed=speed)
        motion = bang_bang_profile(t * peak_duration, theta0, theta_f, peak_duration)
        assert np.max(np.abs(motion.qd)) == pytest.approx(speed, rel=1e-12)
        average_duration = duration_from_speed(theta0, theta_f, average_speed=speed)
        motion = bang_bang_profile(t * average_duration, theta0, theta_f, average_duration)
        average = np.trapezoid(np.abs(motion.qd), t * average_duration,
                               axis=0) / average_duration
        assert np.max(average) == pytest.approx(speed, rel=1e-9)


@pytest.mark.parametrize('kwargs, message', [
    ({'theta0': [0.0, 1.0], 'theta_f': [0.0, 1.0], 'average_speed': 1.0}, 'no joint moves'),
    ({'theta0': [0.0], 'theta_f': [0.0], 'peak_speed': 1.0}, 'no joint moves'),
    ({'theta0': [0.0], 'theta_f': [1.0]}, 'exactly one'),
    ({'theta0': [0.0], 'theta_f': [1.0], 'peak_speed': 1.0, 'average_speed': 1.0},
     'exactly one'),
    ({'theta0': [0.0], 'theta_f': [1.0], 'peak_speed': 0.0}, 'speed'),
    ({'theta0': [0.0], 'theta_f': [1.0], 'average_speed': -1.0}, 'speed'),
    ({'theta0': [0.0], 'theta_f': [1.0], 'average_speed': math.nan}, 'speed'),
    ({'theta0': [0.0], 'theta_f': [1.0], 'peak_speed': math.inf}, 'speed'),
    ({'theta0': [0.0, math.nan], 'theta_f': [1.0, 1.0], 'peak_speed': 1.0}, 'finite'),
    ({'theta0': [0.0, 0.0], 'theta_f': [0.0, 1.0, 2.0], 'peak_speed': 1.0}, None),
    ({'theta0': [0.0], 'theta_f': [1.0, 2.0], 'average_speed': 1.0}, None),
])
def test_duration_errors(kwargs, message):
    """No motion, a missing/double/invalid speed, bad angles or mismatched joints: ValueError."""
    with pytest.raises(ValueError, match=message):
        duration_from_speed(**kwargs)


@pytest.mark.parametrize('duration, rate, expected', [
    (6.0, 100.0, 600),
    (1.0, 1000.0, 1000),
    (9.0, 50.0, 450),
    (0.1 + 0.2, 10.0, 3),       # 3.0000000000000004: float noise, not a fraction
    (1.0005, 1000.0, 1001),
    (2.5, 3.3, 9),              # 8.25
    (1.0, 3.0, 3),
    (0.01, 30.0, 1),            # 0.3
])
def test_sample_count(duration, rate, expected):
    """The first sample N / rate at or after the duration; non-integer products round up."""
    count = sample_count(duration, rate)
    assert isinstance(count, int)
    assert count == expected
    assert count / rate >= duration - 1e-9
    assert (count - 1) / rate < duration
