"""
A finite Fourier series per joint (the excitation motion), and its playing on the graph.

    q_j(t) = q0_j + sum_l a_jl / (w l) sin(w l t) - b_jl / (w l) cos(w l t),  w = 2 pi / period

(Swevers et al. 1997; analysis/excitation.py chooses the coefficients.) Plain numpy: the
trajectory node plays it without the identification's dependencies.
"""

import math
from typing import NamedTuple

import numpy as np

from .yaml_file import read_yaml_file


class FourierTrajectory(NamedTuple):
    """A finite Fourier series per joint: q0 (n,), a and b (n, H), period [s]."""

    joint_names: tuple
    period: float
    q0: np.ndarray
    a: np.ndarray
    b: np.ndarray

    @property
    def harmonics(self) -> int:
        """Return the number of harmonics H."""
        return self.a.shape[1]

    def evaluate(self, t):
        """Return q, qd, qdd (N, n) at the times ``t`` [s] (exact derivatives)."""
        t = np.asarray(t, dtype=float).reshape(-1, 1, 1)
        w = 2.0 * np.pi / self.period
        wl = w * np.arange(1, self.harmonics + 1)
        s, c = np.sin(wl * t), np.cos(wl * t)
        q = self.q0 + np.sum(self.a / wl * s - self.b / wl * c, axis=-1)
        qd = np.sum(self.a * c + self.b * s, axis=-1)
        qdd = np.sum(wl * (-self.a * s + self.b * c), axis=-1)
        return q, qd, qdd

    def as_dict(self) -> dict:
        """Return the trajectory as plain lists (for YAML)."""
        return {'joint_names': list(self.joint_names), 'period': float(self.period),
                'q0': self.q0.tolist(), 'a': self.a.tolist(), 'b': self.b.tolist()}

    @classmethod
    def from_dict(cls, values: dict) -> 'FourierTrajectory':
        """Build the trajectory from :meth:`as_dict`'s mapping; ValueError if malformed."""
        try:
            names = tuple(str(n) for n in values['joint_names'])
            q0 = np.asarray(values['q0'], dtype=float)
            a = np.asarray(values['a'], dtype=float)
            b = np.asarray(values['b'], dtype=float)
            period = float(values['period'])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'not a Fourier trajectory: {exc}') from None
        n = len(names)
        if q0.shape != (n,) or a.ndim != 2 or a.shape[0] != n or b.shape != a.shape \
                or not period > 0.0:
            raise ValueError(f'a Fourier trajectory needs q0 ({n}), a and b ({n}, H) and a '
                             f'period > 0, got {q0.shape}, {a.shape}, {b.shape}, {period}')
        return cls(names, period, q0, a, b)


class PlayedExcitation(NamedTuple):
    """A Fourier trajectory played ``periods`` times from t = 0, then held at rest."""

    trajectory: FourierTrajectory
    periods: int

    @property
    def duration(self) -> float:
        """Return the time [s] the motion takes: periods x period."""
        return self.periods * self.trajectory.period

    @property
    def start(self) -> list:
        """Return q(0) [rad]: the excitation starts (and ends) at rest there."""
        return self.trajectory.evaluate([0.0])[0][0].tolist()

    @property
    def goal(self) -> list:
        """Return q at the end [rad] (q(0): the series is periodic)."""
        return self.trajectory.evaluate([self.duration])[0][0].tolist()

    def evaluate(self, t):
        """Return q, qd, qdd (N, n) at ``t`` [s]; after the end, the end position at rest."""
        t = np.asarray(t, dtype=float).reshape(-1)
        q, qd, qdd = self.trajectory.evaluate(np.minimum(t, self.duration))
        after = t >= self.duration
        qd[after], qdd[after] = 0.0, 0.0
        return q, qd, qdd


def load_fourier_trajectory(path: str) -> FourierTrajectory:
    """Read the YAML excitation_trajectory writes; ValueError (one line) if it cannot."""
    values = read_yaml_file(path, 'excitation file')
    if not isinstance(values, dict):
        raise ValueError(f'the excitation file {path!r} is not a mapping of joint_names, '
                         'period, q0, a, b')
    try:
        trajectory = FourierTrajectory.from_dict(values)
    except ValueError as exc:
        raise ValueError(f'{path}: {exc}') from None
    if not all(math.isfinite(v) for v in np.concatenate(
            [trajectory.q0, trajectory.a.ravel(), trajectory.b.ravel()])):
        raise ValueError(f'{path}: the coefficients must be finite')
    return trajectory
