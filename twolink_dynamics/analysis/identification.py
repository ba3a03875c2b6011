"""
Least-squares identification of the base parameters of (2.39)/(2.40) from measured data.

The torques are linear in a small set of base parameters::

    tau1 = I1 qdd1 + A (c2^2 qdd1 - 2 s2 c2 qd1 qd2) + fv1 qd1 + fc1 sign(qd1)
    tau2 = A (qdd2 + s2 c2 qd1^2) + B c2             + fv2 qd2 + fc2 sign(qd2)

with I1 link 1's axial inertia, A = m2 a2^2/3 + mp a2^2 and B = g (m2 a2/2 + mp a2) (a tip
payload mp merges into A and B), and optional viscous (fv) and Coulomb (fc) friction.
"""

from typing import NamedTuple

import numpy as np

from ..model.robot_params import RobotParams

BASE_PARAMETERS = ('I1', 'A', 'B')
FRICTION_PARAMETERS = ('fv1', 'fv2', 'fc1', 'fc2')
DESCRIPTIONS = {
    'I1': 'link-1 axial inertia [kg m^2]',
    'A': 'm2 a2^2/3 + mp a2^2 [kg m^2]',
    'B': 'g (m2 a2/2 + mp a2) [N m]',
    'fv1': 'viscous friction, joint 1 [N m s/rad]',
    'fv2': 'viscous friction, joint 2 [N m s/rad]',
    'fc1': 'Coulomb friction, joint 1 [N m]',
    'fc2': 'Coulomb friction, joint 2 [N m]',
}
#: A regressor column whose RMS is below this fraction of the largest is "not excited".
EXCITATION_THRESHOLD = 1e-6


class IdentificationError(ValueError):
    """The data cannot identify the requested parameters (too few samples, bad shapes)."""


class Fit(NamedTuple):
    """Estimates with standard errors; parameters the data did not excite are listed apart."""

    names: tuple
    estimates: dict
    std_errors: dict
    not_excited: tuple
    condition_number: float
    rms_residual_before: np.ndarray
    rms_residual_after: np.ndarray
    samples: int


def base_parameters(params: RobotParams) -> dict:
    """Return the base parameters I1, A, B that a robot parameter set implies."""
    mp = params.payload_mass
    reach = params.payload_radius
    return {'I1': params.i1,
            'A': params.m2 * params.a2 ** 2 / 3.0 + mp * reach ** 2,
            'B': params.g * (params.m2 * params.a2 / 2.0 + mp * reach)}


def regressor(q, qd, qdd, friction=True):
    """Return the regressor Y (N, 2, p) with tau = Y theta, columns as ``parameter_names``."""
    q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
    if q.ndim != 2 or q.shape[1] != 2 or qd.shape != q.shape or qdd.shape != q.shape:
        raise IdentificationError(f'q, qd, qdd must be (N, 2) arrays, got {q.shape}, '
                                  f'{qd.shape}, {qdd.shape}')
    s2, c2 = np.sin(q[:, 1]), np.cos(q[:, 1])
    n = len(q)
    columns = [
        np.stack([qdd[:, 0], np.zeros(n)], -1),                                 # I1
        np.stack([c2 ** 2 * qdd[:, 0] - 2 * s2 * c2 * qd[:, 0] * qd[:, 1],
                  qdd[:, 1] + s2 * c2 * qd[:, 0] ** 2], -1),                     # A
        np.stack([np.zeros(n), c2], -1),                                        # B
    ]
    if friction:
        zero = np.zeros(n)
        columns += [np.stack([qd[:, 0], zero], -1), np.stack([zero, qd[:, 1]], -1),
                    np.stack([np.sign(qd[:, 0]), zero], -1),
                    np.stack([zero, np.sign(qd[:, 1])], -1)]
    return np.stack(columns, -1)


def parameter_names(friction=True):
    return BASE_PARAMETERS + (FRICTION_PARAMETERS if friction else ())


def fit(q, qd, qdd, tau, friction=True, prior: RobotParams = None, min_speed=0.0) -> Fit:
    """
    Fit the base (and friction) parameters to measured torques ``tau`` (N, 2).

    Columns the data does not excite (RMS below EXCITATION_THRESHOLD of the largest) are
    left out and named in ``not_excited``; ``prior`` (the nominal robot) gives the
    residual before the fit. With friction, a joint's equation is left out of the fit where
    that joint moves slower than ``min_speed`` [rad/s]: around a velocity reversal Coulomb
    friction is not sign(qd) fc (stiction, sampling), and those samples would bias it.
    """
    tau = np.asarray(tau, dtype=float)
    y = regressor(q, qd, qdd, friction)
    if tau.shape != y.shape[:2]:
        raise IdentificationError(f'tau must be {y.shape[:2]}, got {tau.shape}')
    names = parameter_names(friction)
    keep = np.ones(tau.shape, dtype=bool)
    if friction and min_speed > 0.0:
        keep = np.abs(np.asarray(qd, dtype=float)) >= min_speed
    matrix = y[keep]
    target = tau[keep]
    column_rms = np.sqrt(np.mean(matrix ** 2, axis=0))
    excited = column_rms > EXCITATION_THRESHOLD * max(column_rms.max(), 1e-300)
    used = [n for n, e in zip(names, excited) if e]
    if len(target) <= len(used):
        raise IdentificationError(f'{len(tau)} samples cannot identify {len(used)} parameters')
    sub = matrix[:, excited]
    scale = column_rms[excited]
    theta_scaled, *_ = np.linalg.lstsq(sub / scale, target, rcond=None)
    theta = theta_scaled / scale
    residual = target - sub @ theta
    dof = len(target) - len(used)
    sigma2 = float(residual @ residual) / dof
    covariance = sigma2 * np.linalg.pinv(sub.T @ sub)
    std = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    condition = float(np.linalg.cond(sub / scale))
    if prior is not None:
        nominal = base_parameters(prior)
        theta_prior = np.array([nominal.get(n, 0.0) for n in names])
        before = tau - y @ theta_prior
    else:
        before = tau
    after = tau - y[..., excited] @ theta
    return Fit(tuple(used), dict(zip(used, theta.tolist())), dict(zip(used, std.tolist())),
               tuple(n for n, e in zip(names, excited) if not e), condition,
               np.sqrt(np.mean(before ** 2, axis=0)), np.sqrt(np.mean(after ** 2, axis=0)),
               len(tau))


def identified_robot(nominal: RobotParams, result: Fit) -> RobotParams:
    """
    Return robot parameters that reproduce the identified I1, A, B, keeping a2, d1, m1, g.

    A and B determine m2 and a tip payload mp (two linear equations, a2 known):
    m2 a2^2/3 + mp a2^2 = A and m2 a2/2 + mp a2 = B / g. Unidentified values stay nominal.
    """
    values = nominal.as_dict()
    values.update(payload_offset_x=0.0, payload_offset_y=0.0)
    estimates = result.estimates
    if 'I1' in estimates:
        values['link1_axial_inertia'] = max(estimates['I1'], 0.0)
    if 'A' in estimates and 'B' in estimates and nominal.g > 0.0:
        a2 = nominal.a2
        system = np.array([[a2 ** 2 / 3.0, a2 ** 2], [a2 / 2.0, a2]])
        m2, mp = np.linalg.solve(system, [estimates['A'], estimates['B'] / nominal.g])
        if m2 > 0.0:
            values['m2'] = float(m2)
            values['payload_mass'] = float(max(mp, 0.0))
    return RobotParams(**values)
