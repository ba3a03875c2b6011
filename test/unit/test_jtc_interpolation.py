"""
Check the JTC interpolation against independent references, without ROS.

References: ``scipy.interpolate.CubicHermiteSpline`` for the cubic case, a quintic solved from
its six boundary conditions with ``numpy.linalg.solve`` for the quintic case and
``numpy.interp`` for the linear cases; the paper's bang-bang runs for the annotator.
"""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
from scipy.interpolate import CubicHermiteSpline

from twolink_dynamics.model.bang_bang_profile import bang_bang_profile, sample_count
from twolink_dynamics.model.dynamics_model import PaperArmModel
from twolink_dynamics.model.jtc_interpolation import (
    annotate, fill_accelerations, linear_effort_error, point_states, resample, sample_jtc,
    StartState)
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split

RNG = np.random.default_rng(13)
TIMES = np.array([0.0, 0.4, 0.7, 1.5, 1.6, 2.5])
POS = RNG.uniform(-1.0, 1.0, (TIMES.size, 3))
VEL = RNG.uniform(-2.0, 2.0, (TIMES.size, 3))
ACC = RNG.uniform(-5.0, 5.0, (TIMES.size, 3))
EFF = RNG.uniform(-10.0, 10.0, (TIMES.size, 3))
# Sample times inside the trajectory, including every point but the last.
T_IN = np.sort(np.concatenate([TIMES[:-1], RNG.uniform(TIMES[0], TIMES[-1], 200)]))
MODEL = PaperArmModel(RobotParams())


def quintic_reference(t, times, pos, vel, acc):
    """Solve each segment's quintic from its six boundary conditions, evaluate q, qd, qdd."""
    out = np.zeros((3, t.size, pos.shape[1]))
    for k, time in enumerate(t):
        i = np.searchsorted(times, time, side='right') - 1
        t0, t1 = times[i], times[i + 1]

        def rows(x):
            return [[x ** p for p in range(6)],
                    [p * x ** (p - 1) if p else 0.0 for p in range(6)],
                    [p * (p - 1) * x ** (p - 2) if p > 1 else 0.0 for p in range(6)]]

        matrix = np.array(rows(0.0) + rows(t1 - t0))    # local time, well conditioned
        for j in range(pos.shape[1]):
            rhs = [pos[i, j], vel[i, j], acc[i, j], pos[i + 1, j], vel[i + 1, j], acc[i + 1, j]]
            coef = np.linalg.solve(matrix, rhs)
            for d in range(3):
                out[d, k, j] = np.dot(rows(time - t0)[d], coef)
    return out


def test_positions_only_is_linear():
    sample = sample_jtc(TIMES, POS, t=T_IN)
    for j in range(POS.shape[1]):
        assert_allclose(sample.q[:, j], np.interp(T_IN, TIMES, POS[:, j]), rtol=0, atol=1e-13)
    index = np.searchsorted(TIMES, T_IN, side='right') - 1
    slopes = np.diff(POS, axis=0) / np.diff(TIMES)[:, None]
    assert_allclose(sample.qd, slopes[index], rtol=1e-13, atol=1e-13)
    assert_array_equal(sample.qdd, 0.0)
    assert_array_equal(sample.effort, 0.0)


def test_velocities_give_cubic_hermite():
    sample = sample_jtc(TIMES, POS, VEL, t=T_IN)
    spline = CubicHermiteSpline(TIMES, POS, VEL)
    assert_allclose(sample.q, spline(T_IN), rtol=0, atol=1e-12)
    assert_allclose(sample.qd, spline(T_IN, 1), rtol=0, atol=1e-11)
    assert_allclose(sample.qdd, spline(T_IN, 2), rtol=0, atol=1e-9)


def test_accelerations_give_quintic():
    sample = sample_jtc(TIMES, POS, VEL, ACC, t=T_IN)
    q, qd, qdd = quintic_reference(T_IN, TIMES, POS, VEL, ACC)
    assert_allclose(sample.q, q, rtol=0, atol=1e-12)
    assert_allclose(sample.qd, qd, rtol=0, atol=1e-10)
    assert_allclose(sample.qdd, qdd, rtol=0, atol=1e-8)


@pytest.mark.parametrize('fields', [(None, None), (VEL, None), (VEL, ACC)],
                         ids=['linear', 'cubic', 'quintic'])
def test_effort_is_linear_whatever_the_position_spline(fields):
    sample = sample_jtc(TIMES, POS, *fields, EFF, t=T_IN)
    for j in range(EFF.shape[1]):
        assert_allclose(sample.effort[:, j], np.interp(T_IN, TIMES, EFF[:, j]),
                        rtol=0, atol=1e-12)


@pytest.mark.parametrize('fields,smooth', [((None, None), 0), ((VEL, None), 1),
                                           ((VEL, ACC), 2)], ids=['linear', 'cubic', 'quintic'])
def test_continuity_at_the_points(fields, smooth):
    eps = 1e-10
    left = sample_jtc(TIMES, POS, *fields, EFF, t=TIMES[1:-1] - eps)
    right = sample_jtc(TIMES, POS, *fields, EFF, t=TIMES[1:-1])
    parts = ('q', 'qd', 'qdd')
    for d in range(smooth + 1):
        assert_allclose(getattr(left, parts[d]), getattr(right, parts[d]), rtol=0, atol=1e-4)
    assert_allclose(left.effort, right.effort, rtol=0, atol=1e-4)
    if smooth < 2:   # the next derivative jumps at random data
        jump = np.abs(getattr(left, parts[smooth + 1]) - getattr(right, parts[smooth + 1]))
        assert np.max(jump) > 1e-2
    # Every point is passed with its own values, at the instant of the point.
    assert_allclose(right.q, POS[1:-1], rtol=0, atol=1e-15)
    assert_allclose(right.effort, EFF[1:-1], rtol=0, atol=1e-15)


def test_after_the_last_point_jtc_holds_it_with_zeros_for_missing_fields():
    t = np.array([TIMES[-1], TIMES[-1] + 3.0])
    held = sample_jtc(TIMES, POS, VEL, t=t)
    assert_array_equal(held.q, POS[[-1, -1]])
    assert_array_equal(held.qd, VEL[[-1, -1]])
    assert_array_equal(held.qdd, 0.0)
    assert_array_equal(held.effort, 0.0)
    full = sample_jtc(TIMES, POS, VEL, ACC, EFF, t=t)
    assert_array_equal(full.qdd, ACC[[-1, -1]])
    assert_array_equal(full.effort, EFF[[-1, -1]])


def test_before_the_first_point_jtc_starts_from_the_measured_state():
    times = TIMES + 1.0
    start = StartState(0.2, RNG.uniform(-1.0, 1.0, 3))
    t = np.linspace(0.2, 1.0, 9)[:-1]
    sample = sample_jtc(times, POS, VEL, None, EFF, t=t, start=start)
    # The start's missing velocity is zero-filled, so the first segment is cubic too ...
    spline = CubicHermiteSpline([0.2, 1.0], [start.positions, POS[0]], [np.zeros(3), VEL[0]])
    assert_allclose(sample.q, spline(t), rtol=0, atol=1e-12)
    assert_allclose(sample.qdd, spline(t, 2), rtol=0, atol=1e-10)
    # ... and its missing effort is zero, ramped linearly to the first point's.
    assert_allclose(sample.effort, np.outer((t - 0.2) / 0.8, EFF[0]), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match='start state'):
        sample_jtc(times, POS, VEL, t=t)
    with pytest.raises(ValueError, match='start.time'):
        sample_jtc(times, POS, VEL, t=[0.1], start=start)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='accelerations without velocities'):
        sample_jtc(TIMES, POS, None, ACC, t=T_IN)
    with pytest.raises(ValueError, match='strictly increasing'):
        sample_jtc(TIMES[[0, 2, 1, 3, 4, 5]], POS, t=T_IN)
    with pytest.raises(ValueError, match='shape'):
        sample_jtc(TIMES, POS, VEL[:, :2], t=T_IN)
    with pytest.raises(ValueError, match='finite'):
        sample_jtc(TIMES, np.where(POS > 0.9, np.nan, POS), t=T_IN)


def test_fill_accelerations_is_the_cubic_spline_right_hand_side_last_point_left():
    filled = fill_accelerations(TIMES, POS, VEL)
    spline = CubicHermiteSpline(TIMES, POS, VEL)
    ends = np.diff(TIMES)
    for i in range(TIMES.size - 1):
        right_piece = spline.c[:, i, :]            # local power basis of segment i
        assert_allclose(filled[i], 2.0 * right_piece[1], rtol=1e-12, atol=1e-12)
    last = spline.c[:, -1, :]
    assert_allclose(filled[-1], 6.0 * last[0] * ends[-1] + 2.0 * last[1], rtol=1e-12,
                    atol=1e-12)
    # What JTC commands at each point but the last is exactly the filled value.
    assert_allclose(sample_jtc(TIMES, POS, VEL, t=TIMES[:-1]).qdd, filled[:-1],
                    rtol=0, atol=1e-12)
    # The filled trajectory is then interpolated as a quintic through the same points.
    quintic = sample_jtc(TIMES, POS, VEL, filled, t=TIMES[:-1])
    assert_allclose(quintic.qdd, filled[:-1], rtol=0, atol=1e-15)


def test_point_states_positions_only_take_one_sided_slopes():
    q, qd, qdd = point_states(TIMES, POS)
    slopes = np.diff(POS, axis=0) / np.diff(TIMES)[:, None]
    assert_array_equal(q, POS)
    assert_allclose(qd, np.vstack([slopes, slopes[-1:]]), rtol=1e-14)
    assert_array_equal(qdd, 0.0)


def test_resample_grid_and_values():
    grid = resample(TIMES, POS, VEL, None, 0.3)
    assert grid.times[-1] == TIMES[-1]
    assert_allclose(np.diff(grid.times[:-1]), 0.3, rtol=0, atol=1e-12)
    assert 0.0 < grid.times[-1] - grid.times[-2] <= 0.3 + 1e-12
    spline = CubicHermiteSpline(TIMES, POS, VEL)
    assert_allclose(grid.q, spline(grid.times), rtol=0, atol=1e-12)
    assert_allclose(grid.qd, spline(grid.times, 1), rtol=0, atol=1e-11)
    assert_allclose(grid.qdd[:-1], spline(grid.times[:-1], 2), rtol=0, atol=1e-9)
    assert_allclose(grid.qdd[-1], fill_accelerations(TIMES, POS, VEL)[-1], rtol=0, atol=1e-12)
    exact = resample(TIMES, POS, VEL, None, 0.5)    # 2.5 s is a grid point, not doubled
    assert_allclose(exact.times, [0.0, 0.5, 1.0, 1.5, 2.0, 2.5], rtol=0, atol=1e-12)


def paper_points(case):
    """Sample a paper run at 100 Hz with its exact accelerations: times, q, qd, qdd."""
    n = sample_count(case.duration, 100.0)
    t = np.arange(n + 1) / 100.0
    motion = bang_bang_profile(t, case.start_positions, case.goal_positions, case.duration)
    return t, motion.q, motion.qd, motion.qdd


@pytest.mark.parametrize('name', list(PAPER_CASES))
def test_annotate_paper_runs_equals_torque_split(name):
    t, q, qd, qdd = paper_points(PAPER_CASES[name])
    parts = annotate(t, q, qd, qdd, MODEL)
    reference = torque_split(RobotParams(), q, qd, qdd)
    for field in reference._fields:
        assert_allclose(getattr(parts, field), getattr(reference, field), rtol=0, atol=1e-12)


PERIODS = (0.1, 0.05, 0.01)


def halves(case):
    """Split a paper run at T/2 into its two constant-acceleration halves."""
    t, q, qd, qdd = paper_points(case)
    half = int(np.flatnonzero(np.isclose(t, 0.5 * case.duration))[0])
    second_qdd = qdd[half:].copy()
    second_qdd[0] = qdd[half + 1]                 # the right-hand value at the switch
    return [(t[:half + 1], q[:half + 1], qd[:half + 1], qdd[:half + 1]),
            (t[half:], q[half:], qd[half:], second_qdd)]


def resampled_error(points, period):
    grid = resample(*points, period)
    return linear_effort_error(grid.times, grid.q, grid.qd, grid.qdd, MODEL)


@pytest.mark.parametrize('name', list(PAPER_CASES))
def test_linear_effort_error_shrinks_with_the_period_between_switches(name):
    errors = np.array([max(np.max(resampled_error(part, period))
                           for part in halves(PAPER_CASES[name])) for period in PERIODS])
    if errors[0] < 1e-9:       # joint 2 at rest: TOTAL is linear in time, round-off only
        assert np.all(errors < 1e-9)
        return
    assert errors[0] > errors[1] > errors[2]
    # Second order: a tenth of the period gives about a hundredth of the error.
    assert errors[2] < errors[0] / 50.0
    assert errors[0] < 6e-3 and errors[2] < 6e-5


@pytest.mark.parametrize('name', list(PAPER_CASES))
def test_linear_effort_error_at_the_acceleration_switch_does_not_shrink(name):
    case = PAPER_CASES[name]
    t, q, qd, qdd = paper_points(case)
    half = int(np.flatnonzero(np.isclose(t, 0.5 * case.duration))[0])
    jump = np.max(np.abs(MODEL.split(q[half], qd[half], qdd[half]).acc
                         - MODEL.split(q[half], qd[half], -qdd[half]).acc))
    errors = [np.max(resampled_error((t, q, qd, qdd), period)) for period in PERIODS]
    # The ACC jump at T/2 falls inside one segment at every period: the bound is the jump.
    assert all(0.9 * jump < error < 1.1 * jump for error in errors)


BRUTE_FORCE_CASES = {
    'fig36_0.1s': tuple(resample(*paper_points(PAPER_CASES['fig36']), 0.1)),
    'random_cubic': (TIMES, POS[:, :2], VEL[:, :2], None),
    'random_quintic': (TIMES, POS[:, :2], VEL[:, :2], ACC[:, :2]),
}


@pytest.mark.parametrize('name', list(BRUTE_FORCE_CASES))
def test_linear_effort_error_matches_a_brute_force_measurement(name):
    times, q, qd, qdd = BRUTE_FORCE_CASES[name]
    state = point_states(times, q, qd, qdd)
    totals = torque_split(RobotParams(), *state).total
    dense = np.linspace(times[0], times[-1], 20001)[:-1]
    path = sample_jtc(times, q, qd, qdd, t=dense)
    exact = torque_split(RobotParams(), path.q, path.qd, path.qdd).total
    linear = np.column_stack([np.interp(dense, times, totals[:, j]) for j in range(2)])
    brute = np.max(np.abs(linear - exact), axis=0)
    measured = linear_effort_error(times, q, qd, qdd, MODEL, samples_per_segment=400)
    assert_allclose(measured, brute, rtol=1e-2, atol=1e-9)
