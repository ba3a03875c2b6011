"""
Turn a stream of stamped joint setpoints into validated states with accelerations.

Plain Python, no ROS: the dynamics node feeds it the fields of each message. Accelerations
come from a backward difference of consecutive velocities and stamps,
``qdd_k = (qd_k - qd_{k-1}) / (t_k - t_{k-1})``, and are 0 on the first sample of a stream.
A stamp that goes backwards, or a gap longer than ``max_gap``, starts a new stream.
"""

import math
from typing import List, NamedTuple, Optional, Sequence, Tuple

from ..interface import joint_columns, JointOrderError

#: Reasons a sample is rejected; each is counted separately.
REJECT_REASONS = (
    'missing_joint', 'duplicate_name', 'length_mismatch', 'missing_position',
    'missing_velocity', 'missing_acceleration', 'non_finite', 'repeated_stamp',
    'bad_point_count', 'non_finite_result', 'multiple_publishers', 'acceleration_limit',
    'effort_limit',
)


class Rejected(Exception):
    """A sample that cannot be used; ``reason`` is one of REJECT_REASONS."""

    def __init__(self, reason, text):
        super().__init__(text)
        self.reason = reason


class JointSample(NamedTuple):
    """One validated state of the two joints in configured order (SI units)."""

    stamp_ns: int
    q: tuple
    qd: tuple
    qdd: tuple
    new_stream: bool


def joint_indices(names: Sequence[str], joint_names: Sequence[str]) -> List[int]:
    """Index in ``names`` of every configured joint; extra names are ignored."""
    try:
        return joint_columns(names, joint_names)
    except JointOrderError as exc:
        raise Rejected(exc.reason, str(exc)) from None


def pick(values: Sequence[float], indices: Sequence[int], field: str,
         n_names: int) -> Tuple[float, ...]:
    """Pick the configured joints' entries of one array field; check length and finiteness."""
    if len(values) == 0:
        raise Rejected(f'missing_{field}', f'message has no {field} values')
    if len(values) != n_names:
        raise Rejected('length_mismatch',
                       f'{field} has {len(values)} values for {n_names} names')
    picked = tuple(float(values[i]) for i in indices)
    if not all(map(math.isfinite, picked)):
        raise Rejected('non_finite', f'{field} is not finite: {list(picked)}')
    return picked


class SetpointStream:
    """Validates samples and differentiates velocity; one instance per input topic."""

    def __init__(self, joint_names: Sequence[str], max_gap: float):
        self.joint_names = list(joint_names)
        self.max_gap_ns = int(round(float(max_gap) * 1e9))
        self._last_stamp_ns: Optional[int] = None
        self._last_qd = None
        self._last_names = None
        self._last_indices = None

    @property
    def last_stamp_ns(self) -> Optional[int]:
        """Stamp of the previous accepted sample, None at the start of a stream."""
        return self._last_stamp_ns

    def reset(self) -> None:
        """Forget the previous sample: the next one starts a new stream."""
        self._last_stamp_ns = None
        self._last_qd = None

    def _check_stamp(self, stamp_ns):
        if self._last_stamp_ns is None:
            return True
        if stamp_ns == self._last_stamp_ns:
            raise Rejected('repeated_stamp',
                           f"stamp {stamp_ns} ns repeats the previous sample's stamp")
        return stamp_ns < self._last_stamp_ns or stamp_ns - self._last_stamp_ns > self.max_gap_ns

    def _indices(self, names):
        """Index of each configured joint in ``names``, reused while the names repeat."""
        if names != self._last_names:
            self._last_indices = joint_indices(names, self.joint_names)
            self._last_names = list(names)
        return self._last_indices

    def from_joint_state(self, stamp_ns: int, names: Sequence[str], position: Sequence[float],
                         velocity: Sequence[float]) -> JointSample:
        """Validate one JointState's fields; acceleration by backward difference."""
        indices = self._indices(names)
        q = pick(position, indices, 'position', len(names))
        qd = pick(velocity, indices, 'velocity', len(names))
        new_stream = self._check_stamp(stamp_ns)
        if new_stream:
            qdd = (0.0,) * len(qd)
        else:
            dt = (stamp_ns - self._last_stamp_ns) * 1e-9
            qdd = tuple((v - v0) / dt for v, v0 in zip(qd, self._last_qd))
        return JointSample(stamp_ns, q, qd, qdd, new_stream)

    def from_trajectory_point(self, stamp_ns: int, names: Sequence[str],
                              position: Sequence[float], velocity: Sequence[float],
                              acceleration: Sequence[float]) -> JointSample:
        """Validate one trajectory point's fields, keeping its exact accelerations."""
        indices = self._indices(names)
        q = pick(position, indices, 'position', len(names))
        qd = pick(velocity, indices, 'velocity', len(names))
        qdd = pick(acceleration, indices, 'acceleration', len(names))
        new_stream = self._check_stamp(stamp_ns)
        return JointSample(stamp_ns, q, qd, qdd, new_stream)

    def accept(self, sample: JointSample) -> None:
        """Make ``sample`` the previous one of the stream (call once it was used)."""
        self._last_stamp_ns = sample.stamp_ns
        self._last_qd = sample.qd


def check_limits(values: Sequence[float], limits: Sequence[float], joint_names: Sequence[str],
                 reason: str, what: str, unit: str) -> None:
    """Raise Rejected(``reason``) if any |value| is over its joint's limit."""
    over = [f'{name} |{value:.6g}| > {limit:.6g} {unit}'
            for name, value, limit in zip(joint_names, values, limits) if abs(value) > limit]
    if over:
        raise Rejected(reason, f'{what} over the limit: {", ".join(over)}')
