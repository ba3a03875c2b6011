"""
A measured recording (``/joint_states`` with position, velocity, effort) against the model.

Accelerations are estimated with a Savitzky-Golay smoothing differentiator (or, to match
dynamics_node exactly, the backward difference it uses); the model's ACC, CENT, COR, GRV and
TOTAL are computed for every sample and the residual is measured minus TOTAL.
"""

from typing import NamedTuple

import numpy as np

from ..bag.reader import BagReader
from ..bag.typestore import BagError
from ..interface import joint_columns, JointOrderError, stamp_to_ns
from ..model.torque_split import PARTS, torque_split

DIFFERENTIATORS = ('savgol', 'backward')


class MeasuredData(NamedTuple):
    """Samples of a recording in joint order: stamps [ns], q, qd, effort (N, 2)."""

    stamps_ns: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray


class Residuals(NamedTuple):
    """Model parts per sample and the residual statistics per joint."""

    qdd: np.ndarray
    split: object
    residual: np.ndarray
    rms: np.ndarray
    max_abs: np.ndarray
    dominant: list


def load_joint_states(path, topic='/joint_states', joint_names=('joint1', 'joint2')):
    """Read a JointState topic with position, velocity and effort; raise BagError if unfit."""
    with BagReader(path) as reader:
        names = {n.lstrip('/'): n for n in reader.topics}
        if topic.lstrip('/') not in names:
            raise BagError(f'bag {path} has no topic {topic}; it holds {sorted(reader.topics)}')
        full = names[topic.lstrip('/')]
        msgtype = reader.topics[full].msgtype
        if msgtype != 'sensor_msgs/msg/JointState':
            raise BagError(f'{topic} in {path} is {msgtype}, not sensor_msgs/msg/JointState')
        rows = []
        for message in reader.messages([full]):
            msg = message.msg
            try:
                cols = joint_columns(msg.name, joint_names)
            except JointOrderError as exc:
                raise BagError(f'{topic} in {path}: message at {message.timestamp_ns} ns: '
                               f'{exc}') from None
            for field in ('position', 'velocity', 'effort'):
                if len(getattr(msg, field)) != len(msg.name):
                    raise BagError(f'{topic} in {path}: message at {message.timestamp_ns} ns '
                                   f'has {len(getattr(msg, field))} {field} values for '
                                   f'{len(msg.name)} joints (position, velocity and effort '
                                   'are needed)')
            stamp = stamp_to_ns(msg.header.stamp)
            rows.append((stamp, msg.position[cols], msg.velocity[cols], msg.effort[cols]))
    if len(rows) < 3:
        raise BagError(f'{topic} in {path} has {len(rows)} messages; at least 3 are needed')
    rows.sort(key=lambda r: r[0])
    return MeasuredData(np.array([r[0] for r in rows], dtype=np.int64),
                        *(np.array([r[i] for r in rows], dtype=float) for i in (1, 2, 3)))


def accelerations(data: MeasuredData, method='savgol', window=21, polyorder=3):
    """
    Estimate qdd (N, 2) and the smoothed qd.

    ``savgol``: Savitzky-Golay derivative of the measured velocity over ``window`` samples
    (uniform sampling required); ``backward``: (qd_k - qd_{k-1}) / dt, 0 first, as
    dynamics_node computes it.
    """
    t = (data.stamps_ns - data.stamps_ns[0]) * 1e-9
    if method == 'backward':
        qdd = np.zeros_like(data.qd)
        qdd[1:] = np.diff(data.qd, axis=0) / np.diff(t)[:, None]
        return data.qd, qdd
    if method != 'savgol':
        raise ValueError(f'differentiator must be one of {DIFFERENTIATORS}, got {method!r}')
    from scipy.signal import savgol_filter
    steps = np.diff(t)
    dt = float(np.median(steps))
    if dt <= 0 or np.max(np.abs(steps - dt)) > 0.01 * dt:
        raise ValueError('Savitzky-Golay needs uniformly sampled data; the stamps vary by '
                         f'{np.max(np.abs(steps - dt)) / max(dt, 1e-300):.1%} of the step')
    if window % 2 == 0 or window <= polyorder or window > len(t):
        raise ValueError(f'window must be odd, > polyorder ({polyorder}) and at most the '
                         f'{len(t)} samples, got {window}')
    qd = savgol_filter(data.qd, window, polyorder, axis=0)
    qdd = savgol_filter(data.qd, window, polyorder, deriv=1, delta=dt, axis=0)
    return qd, qdd


def model_residuals(robot, data: MeasuredData, qd, qdd) -> Residuals:
    """Model split for every sample, residual = measured - TOTAL, and its statistics."""
    split = torque_split(robot, data.q, qd, qdd)
    residual = data.effort - split.total
    rms_parts = {p: np.sqrt(np.mean(getattr(split, p) ** 2, axis=0))
                 for p in PARTS if p != 'total'}
    dominant = [max(rms_parts, key=lambda p: rms_parts[p][j]) for j in range(2)]
    return Residuals(qdd, split, residual, np.sqrt(np.mean(residual ** 2, axis=0)),
                     np.max(np.abs(residual), axis=0), dominant)
