"""
Feedforward for a whole JointTrajectory as joint_trajectory_controller (JTC) plays it, no ROS.

A trajectory arrives as per-point lists (joint names, ``time_from_start`` in integer ns,
positions, velocities, accelerations); :func:`trajectory_arrays` refuses what JTC or the model
cannot use with a :class:`TrajectoryRejected` carrying a reason key.  :func:`annotate` then

1. keeps the points, or with ``resample_period`` samples JTC's path of them on the grid of
   :func:`.jtc_interpolation.resample` (the first point + k * period, and the last point);
2. fills missing accelerations by JTC's cubic spline (:func:`.jtc_interpolation.point_states`);
   a trajectory with positions only stays positions only (JTC interpolates it linearly);
3. ends at rest: when the last point's velocities are zero (as JTC requires by default, within
   float epsilon) or absent, its acceleration is 0 and its effort is the model at
   (q, 0, 0), i.e. gravity: JTC repeats the last point, effort included, after the end;
4. splits the torque at every point with the model (ACC, CENT, COR, GRV, TOTAL);
5. measures how far JTC's linear effort between the points is from the exact TOTAL of JTC's
   own path (q, qd, qdd of its splines), :data:`SAMPLES_PER_SEGMENT` samples per segment.

Arrays inside are in the model's joint order; the result is in the trajectory's order.
"""

import math
from typing import NamedTuple, Optional, Sequence, Tuple, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .jtc_interpolation import point_states, resample, sample_jtc

if TYPE_CHECKING:
    from .dynamics_model import DynamicsModel

__all__ = ['Annotation', 'MAX_POINTS', 'REASONS', 'REST_VELOCITY', 'SAMPLES_PER_SEGMENT',
           'TrajectoryArrays', 'TrajectoryRejected', 'annotate', 'path_effort_error',
           'trajectory_arrays']

#: Why a trajectory is refused; each is one count on /diagnostics.
REASONS = ('empty_trajectory', 'no_joint_names', 'duplicate_joint', 'unknown_joint',
           'missing_joint', 'non_increasing_time', 'no_positions', 'mixed_lengths',
           'accelerations_without_velocities', 'non_finite', 'too_many_points',
           'non_finite_result', 'effort_error_bound')
#: JTC's test for a stopped last point (``allow_nonzero_velocity_at_trajectory_end``).
REST_VELOCITY = float(np.finfo(np.float32).eps)
#: Samples per segment of the linear-effort check.
SAMPLES_PER_SEGMENT = 20
#: Most points a resampled trajectory may have.
MAX_POINTS = 200_000


class TrajectoryRejected(ValueError):
    """A trajectory cannot be annotated; ``reason`` is one of :data:`REASONS`."""

    def __init__(self, reason: str, text: str):
        super().__init__(text)
        self.reason = reason


class TrajectoryArrays(NamedTuple):
    """A checked trajectory: times (N,) [ns, int64], fields (N, n) in the model's order."""

    joint_names: Tuple[str, ...]
    order: np.ndarray
    times_ns: np.ndarray
    positions: np.ndarray
    velocities: Optional[np.ndarray]
    accelerations: Optional[np.ndarray]


class Annotation(NamedTuple):
    """The annotated trajectory, every array in the trajectory's joint order."""

    joint_names: Tuple[str, ...]
    times_ns: np.ndarray
    positions: np.ndarray
    velocities: Optional[np.ndarray]
    accelerations: Optional[np.ndarray]
    parts: dict
    effort_error: np.ndarray
    input_points: int
    rest_at_end: bool


def _field(name, values, count, n, optional):
    """Stack one per-point field into (N, n); None when every point leaves it empty."""
    lengths = [len(v) for v in values]
    if optional and not any(lengths):
        return None
    if not any(lengths):
        raise TrajectoryRejected('no_positions', 'the points have no positions')
    bad = next((i for i, length in enumerate(lengths) if length != n), None)
    if bad is not None:
        allowed = f'{n} (one per joint)' + (' at every point, or 0 at every point'
                                            if optional else '')
        raise TrajectoryRejected(
            'mixed_lengths', f'point {bad} has {lengths[bad]} {name} for {n} joints; '
            f'give {allowed}')
    array = np.array([list(v) for v in values], dtype=float).reshape(count, n)
    if not np.all(np.isfinite(array)):
        i, j = np.argwhere(~np.isfinite(array))[0]
        raise TrajectoryRejected('non_finite', f'{name} of point {i} is {array[i, j]} for '
                                 f'joint {j}')
    return array


def trajectory_arrays(joint_names: Sequence[str], times_ns: Sequence[int],
                      positions: Sequence[Sequence[float]],
                      velocities: Sequence[Sequence[float]],
                      accelerations: Sequence[Sequence[float]],
                      model_joints: Sequence[str]) -> TrajectoryArrays:
    """Check a trajectory's per-point lists against the model's joints; return its arrays."""
    names = tuple(joint_names)
    count = len(times_ns)
    if count == 0:
        raise TrajectoryRejected('empty_trajectory', 'the trajectory has no points')
    if not names:
        raise TrajectoryRejected('no_joint_names', 'joint_names is empty')
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise TrajectoryRejected('duplicate_joint', f'joint(s) {duplicates} named twice')
    unknown = [name for name in names if name not in model_joints]
    if unknown:
        raise TrajectoryRejected('unknown_joint', f'joint(s) {unknown} are not joints of the '
                                 f'model {list(model_joints)}')
    missing = [name for name in model_joints if name not in names]
    if missing:
        raise TrajectoryRejected('missing_joint', f'joint(s) {missing} of the model are not in '
                                 f'the trajectory; the feedforward needs every joint')
    times = np.array([int(t) for t in times_ns], dtype=np.int64)
    steps = np.diff(times)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise TrajectoryRejected(
            'non_increasing_time', f'time_from_start of point {i + 1} ({times[i + 1] * 1e-9:.9f}'
            f' s) is not after point {i} ({times[i] * 1e-9:.9f} s)')
    n = len(names)
    q = _field('positions', positions, count, n, optional=False)
    qd = _field('velocities', velocities, count, n, optional=True)
    qdd = _field('accelerations', accelerations, count, n, optional=True)
    if qdd is not None and qd is None:
        raise TrajectoryRejected('accelerations_without_velocities',
                                 'accelerations without velocities: JTC would command zero '
                                 'positions; give velocities too or drop the accelerations')
    order = np.array([names.index(name) for name in model_joints])
    pick = (lambda a: None if a is None else a[:, order])
    return TrajectoryArrays(names, order, times, q[:, order], pick(qd), pick(qdd))


def path_effort_error(times: ArrayLike, positions: ArrayLike, velocities: Optional[ArrayLike],
                      accelerations: Optional[ArrayLike], efforts: ArrayLike,
                      model: 'DynamicsModel',
                      samples_per_segment: int = SAMPLES_PER_SEGMENT) -> np.ndarray:
    """
    Return, per joint, the largest |JTC's linear effort - exact TOTAL on JTC's path|.

    Like :func:`.jtc_interpolation.linear_effort_error`, but for the efforts given (which
    may differ from the point states' TOTAL at a resting last point).
    """
    times = np.asarray(times, dtype=float)
    if times.size < 2:
        return np.zeros(np.shape(positions)[1])
    fractions = np.arange(samples_per_segment) / samples_per_segment
    dense = (times[:-1, None] + np.diff(times)[:, None] * fractions[None, :]).ravel()
    path = sample_jtc(times, positions, velocities, accelerations, efforts, t=dense)
    exact = np.asarray(model.split(path.q, path.qd, path.qdd).total)
    return np.max(np.abs(path.effort - exact), axis=0)


def annotate(arrays: TrajectoryArrays, model: 'DynamicsModel', resample_period: float = 0.0,
             max_effort_error: float = math.inf) -> Annotation:
    """Annotate checked ``arrays`` with the model's parts at every point (see the module)."""
    times_ns = arrays.times_ns
    times = times_ns * 1e-9
    q, qd, qdd = arrays.positions, arrays.velocities, arrays.accelerations
    if resample_period > 0.0:
        count = int((times_ns[-1] - times_ns[0]) * 1e-9 / resample_period) + 2
        if count > MAX_POINTS:
            raise TrajectoryRejected(
                'too_many_points', f'resampling {(times_ns[-1] - times_ns[0]) * 1e-9:g} s '
                f'every {resample_period:g} s gives {count} points, more than {MAX_POINTS}')
        grid = resample(times, q, qd, qdd, resample_period)
        out_ns = np.round(grid.times * 1e9).astype(np.int64)
        out_ns[0], out_ns[-1] = times_ns[0], times_ns[-1]
        times, times_ns, q = grid.times, out_ns, grid.q
        qd, qdd = (None, None) if qd is None else (grid.qd, grid.qdd)
    state_q, state_qd, state_qdd = (np.array(a) for a in point_states(times, q, qd, qdd))
    if qd is not None:
        qdd = state_qdd.copy()
    rest = qd is None or bool(np.all(np.abs(qd[-1]) <= REST_VELOCITY))
    if rest:
        if qd is None:
            state_qd[-1] = 0.0
        state_qdd[-1] = 0.0
        if qdd is not None:
            qdd[-1] = 0.0
    parts = model.split(state_q, state_qd, state_qdd)
    parts = {name: np.asarray(value, dtype=float) for name, value in parts._asdict().items()}
    if not all(np.all(np.isfinite(value)) for value in parts.values()):
        raise TrajectoryRejected('non_finite_result', 'the model gives a non-finite torque '
                                 'on this trajectory')
    error = path_effort_error(times, q, qd, qdd, parts['total'], model)
    if np.max(error) > max_effort_error:
        j = int(np.argmax(error))
        raise TrajectoryRejected(
            'effort_error_bound', f'linear effort between the points is up to {error[j]:.4g} '
            f'N m from the exact feedforward on joint {model.joint_names[j]!r}, more than '
            f'max_effort_error {max_effort_error:g} N m (a smaller resample_period helps '
            'between acceleration steps, not at them)')
    back = np.argsort(arrays.order)
    unpick = (lambda a: None if a is None else a[:, back])
    return Annotation(arrays.joint_names, times_ns, q[:, back], unpick(qd), unpick(qdd),
                      {name: value[:, back] for name, value in parts.items()}, error[back],
                      arrays.times_ns.size, rest)
