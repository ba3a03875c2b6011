"""
A measured recording (``/joint_states`` with position, velocity, effort) against the model.

Accelerations are estimated with a Savitzky-Golay smoothing differentiator (or, to match
dynamics_node exactly, the backward difference it uses); the model's ACC, CENT, COR, GRV and
TOTAL are computed for every sample and the residual is measured minus TOTAL.

Real recordings (ros2_control's joint_state_broadcaster) are handled as they come: joints
are picked by name (extra joints, any order, per message); jittered stamps and dropped
samples get the time-aware Savitzky-Golay filter (the same local polynomial fit on the
actual stamps, Savitzky & Golay 1964); a recording without velocity gets qd and qdd as the
first and second derivatives of the positions.
"""

import math
from typing import NamedTuple, Optional

import numpy as np

from ..bag.reader import BagReader
from ..bag.typestore import BagError, message_class
from ..bag.writer import BagWriter, qos_profiles_yaml
from ..interface import joint_columns, JointOrderError, stamp_to_ns
from ..model.torque_split import PARTS, torque_split

DIFFERENTIATORS = ('savgol', 'backward')
#: Steps that differ from the median by more than this fraction make the stamps non-uniform.
UNIFORM_TOLERANCE = 0.01


class MeasuredData(NamedTuple):
    """Samples in joint order: stamps [ns], q, qd (None: not recorded), effort (N, n)."""

    stamps_ns: np.ndarray
    q: np.ndarray
    qd: Optional[np.ndarray]
    effort: np.ndarray
    notes: tuple = ()


class Residuals(NamedTuple):
    """Model parts per sample and the residual statistics per joint."""

    qdd: np.ndarray
    split: object
    residual: np.ndarray
    rms: np.ndarray
    max_abs: np.ndarray
    dominant: list


def load_joint_states(path, topic='/joint_states', joint_names=('joint1', 'joint2')):
    """
    Read a JointState topic with position and effort (velocity optional); BagError if unfit.

    Messages are sorted by stamp; a message repeating a stamp is dropped.  ``notes`` says
    what was found: extra joints, velocity missing, repeated stamps.
    """
    with BagReader(path) as reader:
        names = {n.lstrip('/'): n for n in reader.topics}
        if topic.lstrip('/') not in names:
            raise BagError(f'bag {path} has no topic {topic}; it holds {sorted(reader.topics)}')
        full = names[topic.lstrip('/')]
        msgtype = reader.topics[full].msgtype
        if msgtype != 'sensor_msgs/msg/JointState':
            raise BagError(f'{topic} in {path} is {msgtype}, not sensor_msgs/msg/JointState')
        rows, extra, without_velocity = [], set(), 0
        for message in reader.messages([full]):
            msg = message.msg
            try:
                cols = joint_columns(msg.name, joint_names)
            except JointOrderError as exc:
                raise BagError(f'{topic} in {path}: message at {message.timestamp_ns} ns: '
                               f'{exc}') from None
            extra.update(set(msg.name) - set(joint_names))
            for field in ('position', 'velocity', 'effort'):
                count = len(getattr(msg, field))
                if count != len(msg.name) and not (field == 'velocity' and count == 0):
                    raise BagError(f'{topic} in {path}: message at {message.timestamp_ns} ns '
                                   f'has {count} {field} values for {len(msg.name)} joints '
                                   '(position and effort are needed, velocity may be empty)')
            velocity = msg.velocity[cols] if len(msg.velocity) else None
            without_velocity += velocity is None
            rows.append((stamp_to_ns(msg.header.stamp), msg.position[cols], velocity,
                         msg.effort[cols]))
    rows.sort(key=lambda r: r[0])
    unique = [r for k, r in enumerate(rows) if k == 0 or r[0] != rows[k - 1][0]]
    if len(unique) < 3:
        raise BagError(f'{topic} in {path} has {len(unique)} messages with distinct stamps; '
                       'at least 3 are needed')
    notes = []
    if extra:
        notes.append(f'joints not computed, ignored: {", ".join(sorted(extra))}')
    if len(unique) < len(rows):
        notes.append(f'{len(rows) - len(unique)} messages repeat a stamp, dropped')
    if without_velocity:
        notes.append(f'{without_velocity} of {len(rows)} messages have no velocity: qd and '
                     'qdd are derivatives of the positions')
    qd = None if without_velocity else np.array([r[2] for r in unique], dtype=float)
    return MeasuredData(np.array([r[0] for r in unique], dtype=np.int64),
                        np.array([r[1] for r in unique], dtype=float), qd,
                        np.array([r[3] for r in unique], dtype=float), tuple(notes))


def write_joint_states(path, t, q, qd, effort, names, fields=('position', 'velocity', 'effort'),
                       topic='/joint_states', start_ns=0, encode=None) -> None:
    """
    Write a recording (arrays of shape (samples, joints)) as a JointState bag.

    One message per sample; header stamp = bag time = ``start_ns`` + ``t`` [s].  ``fields``
    left out are empty, as from a driver that publishes no velocity.  The QoS is what
    ``ros2 bag record`` stores for a Fast DDS publisher.  An existing bag is replaced.
    ``encode`` turns each (rosbags) message into its bytes; default rosbags' CDR.
    """
    state, header, time = (message_class(f'{kind}/msg/{name}') for kind, name in (
        ('sensor_msgs', 'JointState'), ('std_msgs', 'Header'), ('builtin_interfaces', 'Time')))
    values = {'position': q, 'velocity': qd, 'effort': effort}
    empty = np.zeros(0)
    with BagWriter(path, overwrite=True) as writer:
        writer.add_topic(topic, 'sensor_msgs/msg/JointState',
                         qos_profiles_yaml(history='unknown', depth=0))
        for k, seconds in enumerate(t):
            stamp_ns = start_ns + int(round(seconds * 1e9))
            stamp = time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
            arrays = {f: np.ascontiguousarray(values[f][k], dtype=float) if f in fields
                      else empty for f in values}
            msg = state(header=header(stamp=stamp, frame_id=''), name=list(names), **arrays)
            if encode is None:
                writer.write_message(topic, stamp_ns, msg)
            else:
                writer.write(topic, stamp_ns, encode(msg))


def sampling_note(stamps_ns) -> str:
    """Return one line on the sampling: median step, jitter, gaps (dropped samples)."""
    steps = np.diff(np.asarray(stamps_ns, dtype=np.int64)) * 1e-9
    dt = float(np.median(steps))
    jitter = float(np.max(np.abs(steps - dt))) / dt
    dropped = int(np.sum(np.round(steps / dt) - 1.0))
    kind = 'uniform' if jitter <= UNIFORM_TOLERANCE else 'non-uniform (time-aware filter)'
    return (f'median step {dt * 1e3:.4g} ms, largest deviation {jitter:.1%} of it, about '
            f'{dropped} samples missing: {kind}')


def local_polynomial(t, x, window, polyorder, derivatives=(0, 1)):
    """
    Savitzky-Golay on arbitrary stamps: a least-squares polynomial per sample, its derivatives.

    Each sample's window is the ``window`` samples centred on it (shifted inside at the ends,
    as scipy's ``mode='interp'``); on uniform stamps this equals scipy.signal.savgol_filter.
    Returns one (N, n) array per entry of ``derivatives``.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    n = len(t)
    half = window // 2
    first = np.clip(np.arange(n) - half, 0, n - window)
    index = first[:, None] + np.arange(window)[None, :]
    scale = max(float(np.median(np.diff(t))) * half, 1e-300)
    tau = (t[index] - t[:, None]) / scale                                # (N, w)
    vandermonde = tau[:, :, None] ** np.arange(polyorder + 1)            # (N, w, p + 1)
    coefficients = np.linalg.pinv(vandermonde) @ x[index]                # (N, p + 1, n)
    return tuple(coefficients[:, d] * math.factorial(d) / scale ** d for d in derivatives)


def accelerations(data: MeasuredData, method='savgol', window=21, polyorder=3):
    """
    Estimate qdd (N, n) and the smoothed qd.

    ``savgol``: Savitzky-Golay derivative of the measured velocity over ``window`` samples
    (scipy on uniform stamps, :func:`local_polynomial` on jittered ones), or the first and
    second derivatives of the positions when the recording has no velocity (``polyorder``
    at least 3 is advised then); ``backward``: (qd_k - qd_{k-1}) / dt, 0 first, as
    dynamics_node computes it.
    """
    t = (data.stamps_ns - data.stamps_ns[0]) * 1e-9
    if method == 'backward':
        if data.qd is None:
            raise ValueError('the backward difference differentiates the measured velocity, '
                             'as dynamics_node does, and the recording has none; use savgol')
        qdd = np.zeros_like(data.qd)
        qdd[1:] = np.diff(data.qd, axis=0) / np.diff(t)[:, None]
        return data.qd, qdd
    if method != 'savgol':
        raise ValueError(f'differentiator must be one of {DIFFERENTIATORS}, got {method!r}')
    from scipy.signal import savgol_filter
    lowest = 2 if data.qd is None else 1
    if window % 2 == 0 or window <= polyorder or window > len(t) or polyorder < lowest:
        raise ValueError(f'window must be odd, > polyorder ({polyorder}) and at most the '
                         f'{len(t)} samples, got {window}; polyorder at least {lowest}')
    steps = np.diff(t)
    dt = float(np.median(steps))
    uniform = np.max(np.abs(steps - dt)) <= UNIFORM_TOLERANCE * dt
    if data.qd is None:
        angles = np.unwrap(data.q, axis=0)
        if uniform:
            return tuple(savgol_filter(angles, window, polyorder, deriv=d, delta=dt, axis=0)
                         for d in (1, 2))
        return local_polynomial(t, angles, window, polyorder, (1, 2))
    if uniform:
        qd = savgol_filter(data.qd, window, polyorder, axis=0)
        qdd = savgol_filter(data.qd, window, polyorder, deriv=1, delta=dt, axis=0)
        return qd, qdd
    return local_polynomial(t, data.qd, window, polyorder, (0, 1))


def model_residuals(robot, data: MeasuredData, qd, qdd) -> Residuals:
    """Model split (RobotParams or a DynamicsModel) per sample, residual = measured - TOTAL."""
    split = (robot.split(data.q, qd, qdd) if hasattr(robot, 'split')
             else torque_split(robot, data.q, qd, qdd))
    residual = data.effort - split.total
    rms_parts = {p: np.sqrt(np.mean(getattr(split, p) ** 2, axis=0))
                 for p in PARTS if p != 'total'}
    dominant = [max(rms_parts, key=lambda p: rms_parts[p][j]) for j in range(data.q.shape[1])]
    return Residuals(qdd, split, residual, np.sqrt(np.mean(residual ** 2, axis=0)),
                     np.max(np.abs(residual), axis=0), dominant)
