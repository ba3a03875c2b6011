"""
Excitation trajectories for identification: finite Fourier series with optimised coefficients.

Each joint follows the periodic series of Swevers, Ganseman, Tukel, de Schutter & van
Brussel (1997), with base pulsation ``w = 2 pi / period`` and H harmonics::

    q_j(t) = q0_j + sum_l a_jl / (w l) sin(w l t) - b_jl / (w l) cos(w l t)

The coefficients are constrained so that the motion starts (and, being periodic, ends) at
rest at q0 with zero acceleration: sum_l b_jl / l = 0, sum_l a_jl = 0, sum_l l b_jl = 0.
Every candidate is scaled per joint so that its largest excursion from q0 and its largest
speed just reach the allowed ones (position limits minus a margin, a fraction of the
velocity limits): the motion always uses the range it may, and the optimiser
(scipy.optimize.minimize, Powell's method from the best of a few random starts) shapes it to
minimise the condition number of the column-scaled base regressor plus friction columns.
"""

from typing import NamedTuple, Optional, Sequence

import numpy as np
import scipy.linalg
import scipy.optimize

from .identification import IdentificationError
from .urdf_identification import scaled_condition_number
from ..model.fourier_trajectory import FourierTrajectory

__all__ = ['Excitation', 'FourierTrajectory', 'Limits', 'check_within', 'motion_limits',
           'optimise_excitation', 'rest_constraint_basis', 'sample', 'scaled_into_limits']

#: Samples per period on which position and velocity limits are checked.
LIMIT_SAMPLES = 2000


def rest_constraint_basis(harmonics: int) -> np.ndarray:
    """Return a basis (2H, 2H - 3) of the (a, b) of one joint that start at rest at q0."""
    if harmonics < 2:
        raise ValueError(f'starting at rest needs at least 2 harmonics, got {harmonics}')
    order = np.arange(1, harmonics + 1, dtype=float)
    zeros = np.zeros(harmonics)
    constraints = np.array([np.concatenate([zeros, 1.0 / order]),     # q(0) = q0
                            np.concatenate([np.ones(harmonics), zeros]),   # qd(0) = 0
                            np.concatenate([zeros, order])])         # qdd(0) = 0
    return scipy.linalg.null_space(constraints)


class Limits(NamedTuple):
    """What the motion may use per joint: centre q0, excursion [rad or m], speed."""

    q0: np.ndarray
    excursion: np.ndarray
    speed: np.ndarray


def motion_limits(model, q0=None, max_excursion: float = 1.0, velocity_fraction: float = 0.5,
                  margin: float = 0.05) -> Limits:
    """
    Return the limits of the excitation from the URDF's position and velocity limits.

    ``q0``: centre (default: the middle of each joint's range, 0 if unbounded); the
    excursion is the distance to the nearer limit minus ``margin`` [rad], at most
    ``max_excursion``; the speed is ``velocity_fraction`` of the URDF's velocity limit
    (max_excursion / s where there is none).
    """
    lower, upper = np.array(model.position_limits).T
    if q0 is None:
        q0 = np.where(np.isfinite(lower) & np.isfinite(upper), (lower + upper) / 2.0, 0.0)
    q0 = np.asarray(q0, dtype=float)
    if q0.shape != (model.n,) or not np.all(np.isfinite(q0)):
        raise ValueError(f'q0 needs {model.n} finite values, got {q0.tolist()}')
    room = np.minimum(q0 - lower, upper - q0) - margin
    if np.any(room <= 0.0):
        bad = [n for n, r in zip(model.joint_names, room) if r <= 0.0]
        raise ValueError(f'q0 is within {margin} of a position limit of {", ".join(bad)}')
    speed = np.array(model.velocity_limits) * velocity_fraction
    speed = np.where(np.isfinite(speed), speed, max_excursion)
    return Limits(q0, np.minimum(room, max_excursion), speed)


def _shape(z, basis, n, harmonics):
    coefficients = (basis @ z.reshape(n, -1).T).T          # (n, 2H)
    return coefficients[:, :harmonics], coefficients[:, harmonics:]


def scaled_into_limits(trajectory: FourierTrajectory, limits: Limits) -> FourierTrajectory:
    """Scale each joint's coefficients so that its excursion or speed just reaches its limit."""
    t = np.linspace(0.0, trajectory.period, LIMIT_SAMPLES, endpoint=False)
    q, qd, _ = trajectory.evaluate(t)
    excursion = np.max(np.abs(q - trajectory.q0), axis=0)
    speed = np.max(np.abs(qd), axis=0)
    with np.errstate(divide='ignore'):
        factor = np.minimum(limits.excursion / excursion, limits.speed / speed)
    factor = np.where(np.isfinite(factor), factor, 0.0)[:, None]
    return trajectory._replace(q0=limits.q0, a=trajectory.a * factor, b=trajectory.b * factor)


class Excitation(NamedTuple):
    """The optimised trajectory and the condition number it reaches."""

    trajectory: FourierTrajectory
    condition_number: float
    initial_condition_number: float


def optimise_excitation(model, base, period: float = 10.0, harmonics: int = 5,
                        limits: Optional[Limits] = None, samples: int = 100,
                        starts: int = 8, evaluations: int = 300, friction: bool = True,
                        seed: int = 0) -> Excitation:
    """
    Return the Fourier trajectory that minimises the scaled condition number of the regressor.

    ``samples`` states per period enter the regressor (at least as many rows as base
    parameters are needed); ``starts`` random coefficient sets, the best one refined by
    Powell's method within ``evaluations`` evaluations.  The result is within ``limits``.
    """
    limits = motion_limits(model) if limits is None else limits
    n = model.n
    basis = rest_constraint_basis(harmonics)
    t = np.linspace(0.0, period, samples, endpoint=False)
    if samples * n <= len(base.names) + 2 * n * friction:
        raise IdentificationError(f'{samples} samples of {n} joints cannot condition '
                                  f'{len(base.names)} base parameters; use more samples')

    def trajectory(z):
        a, b = _shape(z, basis, n, harmonics)
        return scaled_into_limits(FourierTrajectory(tuple(model.joint_names), period,
                                                    limits.q0, a, b), limits)

    def objective(z):
        q, qd, qdd = trajectory(z).evaluate(t)
        return np.log(scaled_condition_number(model, base, q, qd, qdd, friction))

    rng = np.random.default_rng(seed)
    candidates = [rng.normal(0.0, 1.0, n * basis.shape[1]) for _ in range(max(starts, 1))]
    values = [objective(z) for z in candidates]
    best = int(np.argmin(values))
    initial = float(np.exp(values[best]))
    z = candidates[best]
    if evaluations > 0:
        result = scipy.optimize.minimize(objective, z, method='Powell',
                                         options={'maxfev': evaluations, 'xtol': 1e-3})
        if result.fun < values[best]:
            z = result.x
    final = trajectory(z)
    q, qd, qdd = final.evaluate(t)
    return Excitation(final, scaled_condition_number(model, base, q, qd, qdd, friction),
                      initial)


def sample(trajectory: FourierTrajectory, rate: float, periods: float = 1.0):
    """Return t, q, qd, qdd at ``rate`` [Hz] over ``periods`` periods, both ends included."""
    count = int(round(periods * trajectory.period * rate))
    t = np.arange(count + 1) / rate
    return (t,) + trajectory.evaluate(t)


def check_within(trajectory: FourierTrajectory, model, joint_names: Sequence[str] = ()) -> list:
    """Return one sentence per joint whose motion leaves its URDF position or velocity limits."""
    t = np.linspace(0.0, trajectory.period, LIMIT_SAMPLES, endpoint=False)
    q, qd, _ = trajectory.evaluate(t)
    lower, upper = np.array(model.position_limits).T
    speed = np.array(model.velocity_limits)
    problems = []
    for j, name in enumerate(joint_names or model.joint_names):
        if q[:, j].min() < lower[j] or q[:, j].max() > upper[j]:
            problems.append(f'{name} moves over [{q[:, j].min():.4g}, {q[:, j].max():.4g}] '
                            f'outside its limits [{lower[j]:.4g}, {upper[j]:.4g}]')
        if np.abs(qd[:, j]).max() > speed[j]:
            problems.append(f'{name} reaches {np.abs(qd[:, j]).max():.4g}, over its velocity '
                            f'limit {speed[j]:.4g}')
    return problems
