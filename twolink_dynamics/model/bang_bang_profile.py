"""
Bang-bang joint motion of the paper, eqs. (3.5)-(3.9).

Every joint of a motion moves from ``theta0`` to ``theta_f`` in the same time ``T``: constant
acceleration ``+a`` for the first half and ``-a`` for the second, with ``a = 4 dtheta / T^2``
(3.6) and peak speed ``V = 2 dtheta / T`` at ``t = T/2`` (3.8).

At the switching instants the acceleration is taken from the left (``+a`` at ``t = T/2``,
``-a`` at ``t = T``, ``0`` after ``T``), which is what a backward difference of the sampled
velocity gives; before ``t = 0`` the joint rests at ``theta0`` and after ``T`` at ``theta_f``.
"""

from typing import NamedTuple, Optional

import numpy as np
from numpy.typing import ArrayLike


class JointMotion(NamedTuple):
    """Positions [rad], velocities [rad/s] and accelerations [rad/s^2], shape (samples, joints)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def _as_joint_vector(name, value):
    vector = np.atleast_1d(np.asarray(value, dtype=float))
    if vector.ndim != 1 or vector.size == 0:
        raise ValueError(f'{name} must be a non-empty list of joint values')
    if not np.all(np.isfinite(vector)):
        raise ValueError(f'{name} must be finite, got {vector.tolist()}')
    return vector


def bang_bang_profile(t: ArrayLike, theta0: ArrayLike, theta_f: ArrayLike,
                      duration: float) -> JointMotion:
    """Evaluate eqs. (3.5)-(3.9) at the times ``t`` [s] for all joints at once."""
    theta0 = _as_joint_vector('theta0', theta0)
    theta_f = _as_joint_vector('theta_f', theta_f)
    if theta0.shape != theta_f.shape:
        raise ValueError(
            f'theta0 has {theta0.size} joints but theta_f has {theta_f.size}')
    duration = float(duration)
    if not np.isfinite(duration) or duration <= 0.0:
        raise ValueError(f'duration must be a finite number > 0, got {duration!r}')
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    dtheta = theta_f - theta0
    accel = 4.0 * dtheta / duration ** 2                                  # (3.6)
    first = (t >= 0.0) & (t <= 0.5 * duration)
    second = (t > 0.5 * duration) & (t <= duration)
    after = t > duration
    tc = np.clip(t, 0.0, duration)
    remaining = duration - tc
    q = np.where(tc <= 0.5 * duration,
                 theta0 + 0.5 * accel * tc ** 2,                          # (3.7)
                 theta_f - 0.5 * accel * remaining ** 2)                  # (3.9)
    qd = np.where(tc <= 0.5 * duration, accel * tc, accel * remaining)    # (3.5), (3.8)
    qd = np.where(after | (t < 0.0), 0.0, qd)
    qdd = np.where(first, accel, np.where(second, -accel, 0.0))
    qdd = np.broadcast_to(qdd, q.shape).copy()
    return JointMotion(q, qd, qdd)


def duration_from_speed(theta0: ArrayLike, theta_f: ArrayLike,
                        peak_speed: Optional[float] = None,
                        average_speed: Optional[float] = None) -> float:
    """
    Duration T [s] so the joint with the largest travel moves at the given speed [rad/s].

    Peak speed: ``T = 2 |dtheta| / V`` (3.8); average speed: ``T = |dtheta| / V_avg``. The
    paper's runs use 30 deg/s peak, 15 deg/s average.
    """
    if (peak_speed is None) == (average_speed is None):
        raise ValueError('give exactly one of peak_speed and average_speed')
    theta0 = _as_joint_vector('theta0', theta0)
    theta_f = _as_joint_vector('theta_f', theta_f)
    if theta0.shape != theta_f.shape:
        raise ValueError(f'theta0 has {theta0.size} joints but theta_f has {theta_f.size}')
    travel = float(np.max(np.abs(theta_f - theta0)))
    speed = float(peak_speed if peak_speed is not None else average_speed)
    if not np.isfinite(speed) or speed <= 0.0:
        raise ValueError(f'speed must be a finite number > 0, got {speed!r}')
    if travel == 0.0:
        raise ValueError('no joint moves: the duration cannot follow from a speed')
    return (2.0 if peak_speed is not None else 1.0) * travel / speed


def sample_count(duration: float, rate: float) -> int:
    """Index N of the last sample t_N = N / rate, the first sample at or after ``duration``."""
    product = float(duration) * float(rate)
    nearest = round(product)
    if abs(product - nearest) <= 1e-9 * max(1.0, product):
        return int(nearest)
    return int(np.ceil(product))
