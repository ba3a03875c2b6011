"""
Interpolation of joint_trajectory_controller (JTC) between trajectory points, without ROS.

This follows ros2_controllers, branch ``jazzy``, tag 4.42.1 (commit aacd842600a0),
``joint_trajectory_controller/src/trajectory.cpp``; effort interpolation exists since 4.22.0
(PR #1200) and the functions below are the same there except for the start-state rule:

* ``Trajectory::sample`` (lines 109-254): a sample time ``t`` with ``t0 <= t < t1`` uses the
  segment from point ``i`` (time ``t0``) to point ``i + 1`` (``t1``), so at a point shared by
  two segments JTC evaluates the right-hand segment at its start (lines 181-197).  Before the
  first point it interpolates from the "state before the trajectory" (the measured state at
  ``time_before_traj_msg_``) to the first point (lines 147-170), and it returns nothing before
  that time (lines 136-140).  From the last point's time on, the whole motion has played out
  and JTC holds the last point, with zeros for its empty velocities, accelerations and
  effort (lines 208-253).
* ``Trajectory::set_point_before_trajectory_msg`` (lines 50-76, added after 4.22.0): velocities
  and accelerations missing in the start state are zero-filled when the first point has them,
  so the first segment has the same degree as the others.
* ``Trajectory::interpolate_between_points`` (lines 256-407): linear positions when either end
  has no velocities (velocity = slope, acceleration 0, lines 315-333); cubic Hermite when both
  ends have velocities but not both accelerations (lines 334-364); quintic when both have
  both (lines 365-406); effort linear between the two ends' efforts (lines 296-313).  With
  accelerations but no velocities none of the three branches runs and JTC outputs zero
  positions; this module refuses such input instead.
* ``Trajectory::deduce_from_derivatives`` (lines 409-452): an empty effort becomes zeros, on
  both ends of a segment, so a missing effort is 0 N m (also before the first point).

The polynomial coefficients below are JTC's, term for term, with ``T`` the segment duration and
``s = t - t0``.  JTC compares times in integer nanoseconds; here times are floats [s].
"""

from typing import NamedTuple, Optional, Tuple, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from .dynamics_model import DynamicsModel
    from .torque_split import TorqueSplit

__all__ = ['JtcSample', 'Resampled', 'StartState', 'annotate', 'fill_accelerations',
           'linear_effort_error', 'point_states', 'resample', 'sample_jtc']


class JtcSample(NamedTuple):
    """What JTC commands at the sample times: arrays of shape (len(t), n)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    effort: np.ndarray


class StartState(NamedTuple):
    """The measured state JTC starts from (``state_before_traj_msg_``) and its time [s]."""

    time: float
    positions: np.ndarray
    velocities: Optional[np.ndarray] = None
    accelerations: Optional[np.ndarray] = None
    effort: Optional[np.ndarray] = None


class Resampled(NamedTuple):
    """A trajectory on a new time grid: times (m,), q, qd, qdd of shape (m, n)."""

    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def _check_times(times) -> np.ndarray:
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size == 0:
        raise ValueError(f'times must be a non-empty 1-D array, got shape {times.shape}')
    if not np.all(np.isfinite(times)):
        raise ValueError('times must be finite')
    if np.any(np.diff(times) <= 0.0):
        raise ValueError('times must be strictly increasing')
    return times


def _check_field(name, value, shape) -> Optional[np.ndarray]:
    if value is None:
        return None
    value = np.asarray(value, dtype=float)
    if value.shape != shape:
        raise ValueError(f'{name} must have shape {shape}, got {value.shape}')
    if not np.all(np.isfinite(value)):
        raise ValueError(f'{name} must be finite')
    return value


def _check_points(times, positions, velocities, accelerations, efforts=None):
    times = _check_times(times)
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[0] != times.size or positions.shape[1] == 0:
        raise ValueError(
            f'positions must have shape ({times.size}, n), got {positions.shape}')
    shape = positions.shape
    positions = _check_field('positions', positions, shape)
    velocities = _check_field('velocities', velocities, shape)
    accelerations = _check_field('accelerations', accelerations, shape)
    efforts = _check_field('efforts', efforts, shape)
    if accelerations is not None and velocities is None:
        raise ValueError('accelerations without velocities: JTC would output zero positions '
                         '(no branch of interpolate_between_points applies)')
    return times, positions, velocities, accelerations, efforts


def _evaluate(duration, s, p0, p1, v0, v1, a0, a1, e0, e1):
    """Evaluate JTC's segment polynomials; arrays broadcast to (m, n), s = time since start."""
    t1 = s
    t2 = t1 * s
    t3 = t2 * s
    t4 = t3 * s
    t5 = t4 * s
    big_t1 = duration
    big_t2 = big_t1 * duration
    big_t3 = big_t2 * duration
    big_t4 = big_t3 * duration
    big_t5 = big_t4 * duration
    if e0 is None:
        effort = np.zeros(np.broadcast(s, p0).shape)
    else:
        effort = e0 + t1 * ((e1 - e0) / big_t1)
    if v0 is None:
        c1 = (p1 - p0) / big_t1
        q = p0 + t1 * c1
        qd = np.broadcast_to(c1, q.shape).copy()
        qdd = np.zeros_like(q)
    elif a0 is None:
        c0 = p0
        c1 = v0
        c2 = (-3.0 * p0 + 3.0 * p1 - 2.0 * v0 * big_t1 - v1 * big_t1) / big_t2
        c3 = (2.0 * p0 - 2.0 * p1 + v0 * big_t1 + v1 * big_t1) / big_t3
        q = c0 + t1 * c1 + t2 * c2 + t3 * c3
        qd = c1 + t1 * 2.0 * c2 + t2 * 3.0 * c3
        qdd = 2.0 * c2 + t1 * 6.0 * c3
    else:
        c0 = p0
        c1 = v0
        c2 = 0.5 * a0
        c3 = (-20.0 * p0 + 20.0 * p1 - 3.0 * a0 * big_t2 + a1 * big_t2
              - 12.0 * v0 * big_t1 - 8.0 * v1 * big_t1) / (2.0 * big_t3)
        c4 = (30.0 * p0 - 30.0 * p1 + 3.0 * a0 * big_t2 - 2.0 * a1 * big_t2
              + 16.0 * v0 * big_t1 + 14.0 * v1 * big_t1) / (2.0 * big_t4)
        c5 = (-12.0 * p0 + 12.0 * p1 - a0 * big_t2 + a1 * big_t2
              - 6.0 * v0 * big_t1 - 6.0 * v1 * big_t1) / (2.0 * big_t5)
        q = c0 + t1 * c1 + t2 * c2 + t3 * c3 + t4 * c4 + t5 * c5
        qd = c1 + t1 * 2.0 * c2 + t2 * 3.0 * c3 + t3 * 4.0 * c4 + t4 * 5.0 * c5
        qdd = 2.0 * c2 + t1 * 6.0 * c3 + t2 * 12.0 * c4 + t3 * 20.0 * c5
    return q, qd, qdd, effort


def _take(field, index):
    return None if field is None else field[index]


def sample_jtc(times: ArrayLike, positions: ArrayLike, velocities: Optional[ArrayLike] = None,
               accelerations: Optional[ArrayLike] = None, efforts: Optional[ArrayLike] = None,
               t: Optional[ArrayLike] = None,
               start: Optional[StartState] = None) -> JtcSample:
    """
    Sample the trajectory at the times ``t`` [s] as JTC's ``Trajectory::sample`` does.

    ``times`` (N,) are the points' times, strictly increasing; ``positions`` and the optional
    ``velocities``, ``accelerations``, ``efforts`` have shape (N, n).  Samples before
    ``times[0]`` need ``start`` (JTC's measured state at the start); samples before
    ``start.time`` raise, as JTC returns nothing there.
    """
    if t is None:
        raise TypeError('sample_jtc needs the sample times t')
    times, positions, velocities, accelerations, efforts = _check_points(
        times, positions, velocities, accelerations, efforts)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise ValueError('t must be a finite 1-D array of sample times')
    shape = (t.size, positions.shape[1])
    q = np.zeros(shape)
    qd = np.zeros(shape)
    qdd = np.zeros(shape)
    effort = np.zeros(shape)

    before = t < times[0]
    if np.any(before):
        if start is None:
            raise ValueError('samples before the first point need the start state (start=)')
        if np.any(t[before] < start.time):
            raise ValueError('samples before start.time: JTC samples nothing there')
        if not times[0] > start.time:
            raise ValueError('start.time must be before the first point')
        n = positions.shape[1]
        p0 = _check_field('start.positions', start.positions, (n,))
        zeros = np.zeros(n)
        v0 = _check_field('start.velocities', start.velocities, (n,))
        a0 = _check_field('start.accelerations', start.accelerations, (n,))
        e0 = _check_field('start.effort', start.effort, (n,))
        # set_point_before_trajectory_msg: zero-fill what the first point has and the start not.
        if v0 is None and velocities is not None:
            v0 = zeros
        if a0 is None and accelerations is not None:
            a0 = zeros
        v1, a1, e1 = (_take(velocities, 0), _take(accelerations, 0), _take(efforts, 0))
        has_velocity = v0 is not None and v1 is not None
        has_accel = has_velocity and a0 is not None and a1 is not None
        if not has_velocity and a0 is not None and a1 is not None:
            raise ValueError('start has accelerations without velocities')
        # deduce_from_derivatives: an empty effort is zeros, on both ends.
        e0 = zeros if e0 is None else e0
        e1 = zeros if e1 is None else e1
        s = (t[before] - start.time)[:, None]
        parts = _evaluate(times[0] - start.time, s, p0, positions[0],
                          v0 if has_velocity else None, v1 if has_velocity else None,
                          a0 if has_accel else None, a1 if has_accel else None, e0, e1)
        for out, part in zip((q, qd, qdd, effort), parts):
            out[before] = part

    after = t >= times[-1]
    q[after] = positions[-1]
    for out, field in ((qd, velocities), (qdd, accelerations), (effort, efforts)):
        if field is not None:
            out[after] = field[-1]

    inside = ~before & ~after
    if np.any(inside):
        index = np.searchsorted(times, t[inside], side='right') - 1
        s = (t[inside] - times[index])[:, None]
        duration = (times[index + 1] - times[index])[:, None]
        parts = _evaluate(duration, s, positions[index], positions[index + 1],
                          _take(velocities, index), _take(velocities, index + 1),
                          _take(accelerations, index), _take(accelerations, index + 1),
                          _take(efforts, index), _take(efforts, index + 1))
        for out, part in zip((q, qd, qdd, effort), parts):
            out[inside] = part
    return JtcSample(q, qd, qdd, effort)


def fill_accelerations(times: ArrayLike, positions: ArrayLike,
                       velocities: Optional[ArrayLike]) -> np.ndarray:
    """
    Return the accelerations JTC's cubic Hermite spline implies at each point, shape (N, n).

    At a point shared by two segments the spline's acceleration jumps; this takes the
    right-hand segment's value at its start, which is what JTC commands at that instant
    (it picks the segment with ``t0 <= t < t1``).  The last point has no right-hand segment
    and takes the last segment's value at its end, the limit JTC's command reaches on arrival
    (after it JTC holds the point, with 0 for empty accelerations).  One point: zeros.
    """
    if velocities is None:
        raise ValueError('fill_accelerations needs velocities (a cubic spline)')
    times, positions, velocities, _, _ = _check_points(times, positions, velocities, None)
    result = np.zeros_like(positions)
    if times.size < 2:
        return result
    duration = np.diff(times)[:, None]
    _, _, start_acc, _ = _evaluate(duration, 0.0, positions[:-1], positions[1:],
                                   velocities[:-1], velocities[1:], None, None, None, None)
    _, _, end_acc, _ = _evaluate(duration[-1:], duration[-1:], positions[-2:-1],
                                 positions[-1:], velocities[-2:-1], velocities[-1:],
                                 None, None, None, None)
    result[:-1] = start_acc
    result[-1] = end_acc[0]
    return result


def point_states(times: ArrayLike, positions: ArrayLike, velocities: Optional[ArrayLike] = None,
                 accelerations: Optional[ArrayLike] = None
                 ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return (q, qd, qdd) at the points, shape (N, n), consistent with JTC's interpolation.

    Given fields are used as they are (JTC passes through every point with them).  Missing
    accelerations come from :func:`fill_accelerations`; with positions only, the velocity is
    the right-hand segment's slope (the last point: the last segment's) and qdd is 0.
    """
    times, positions, velocities, accelerations, _ = _check_points(
        times, positions, velocities, accelerations)
    if velocities is None:
        qd = np.zeros_like(positions)
        if times.size > 1:
            slopes = np.diff(positions, axis=0) / np.diff(times)[:, None]
            qd[:-1] = slopes
            qd[-1] = slopes[-1]
        return positions, qd, np.zeros_like(positions)
    if accelerations is None:
        accelerations = fill_accelerations(times, positions, velocities)
    return positions, velocities, accelerations


def annotate(times: ArrayLike, positions: ArrayLike, velocities: Optional[ArrayLike],
             accelerations: Optional[ArrayLike], model: 'DynamicsModel') -> 'TorqueSplit':
    """
    Split the torques at every point of a trajectory with ``model.split``.

    The state at each point is :func:`point_states`'s; the result is the model's NamedTuple
    (acc, cent, cor, grv, total), arrays of shape (N, n).  ``total`` is the effort to publish.
    """
    q, qd, qdd = point_states(times, positions, velocities, accelerations)
    return model.split(q, qd, qdd)


def resample(times: ArrayLike, positions: ArrayLike, velocities: Optional[ArrayLike],
             accelerations: Optional[ArrayLike], period: float) -> Resampled:
    """
    Sample the JTC path of a trajectory on a grid ``times[0] + k * period`` plus the last point.

    q, qd, qdd come from :func:`sample_jtc` on the input as given; the last point keeps
    :func:`point_states`'s values.  Grid times closer than ``1e-6 * period`` to the last
    point are dropped so no sliver segment remains.
    """
    times, positions, velocities, accelerations, _ = _check_points(
        times, positions, velocities, accelerations)
    period = float(period)
    if not np.isfinite(period) or period <= 0.0:
        raise ValueError(f'period must be a finite number > 0, got {period!r}')
    count = int(np.floor((times[-1] - times[0]) / period)) + 1
    grid = times[0] + period * np.arange(count)
    grid = grid[grid < times[-1] - 1e-6 * period]
    inner = sample_jtc(times, positions, velocities, accelerations, t=grid)
    q_end, qd_end, qdd_end = (part[-1:] for part in point_states(
        times, positions, velocities, accelerations))
    return Resampled(np.append(grid, times[-1]), np.vstack([inner.q, q_end]),
                     np.vstack([inner.qd, qd_end]), np.vstack([inner.qdd, qdd_end]))


def linear_effort_error(times: ArrayLike, positions: ArrayLike,
                        velocities: Optional[ArrayLike], accelerations: Optional[ArrayLike],
                        model: 'DynamicsModel', samples_per_segment: int = 20) -> np.ndarray:
    """
    Return, per joint, the largest |linear TOTAL between points - exact TOTAL on the JTC path|.

    The points carry TOTAL from :func:`annotate`; JTC's linear effort and its path (q, qd, qdd
    by :func:`sample_jtc`) are compared on ``samples_per_segment`` equal steps per segment.
    """
    samples_per_segment = int(samples_per_segment)
    if samples_per_segment < 1:
        raise ValueError('samples_per_segment must be at least 1')
    times, positions, velocities, accelerations, _ = _check_points(
        times, positions, velocities, accelerations)
    totals = np.asarray(annotate(times, positions, velocities, accelerations, model).total)
    if times.size < 2:
        return np.zeros(positions.shape[1])
    fractions = np.arange(samples_per_segment) / samples_per_segment
    dense = (times[:-1, None] + np.diff(times)[:, None] * fractions[None, :]).ravel()
    path = sample_jtc(times, positions, velocities, accelerations, totals, t=dense)
    exact = np.asarray(model.split(path.q, path.qd, path.qdd).total)
    return np.max(np.abs(path.effort - exact), axis=0)
