"""
Closed-form inverse dynamics of the two-link arm, eqs. (2.39)/(2.40), split by effect.

    tau1 = (I1 + m2 a2^2 c2^2 / 3) qdd1 - (2/3) m2 a2^2 s2 c2 qd1 qd2            (2.39)
    tau2 = (1/3) m2 a2^2 qdd2 + (1/3) m2 a2^2 s2 c2 qd1^2 + (1/2) m2 a2 g c2     (2.40)

with ``I1`` link 1's moment of inertia about the joint-1 axis (the paper: m1 d1^2 / 3).

A payload (a point mass mp the paper leaves for later) at distance rho from joint 2 and
angle delta from the link, in the plane of link 2, adds the same terms as a mass element
of the rod: with phi = theta2 + delta, J11 += mp rho^2 cos^2 phi, sigma11 -= 2 mp rho^2
sin phi cos phi, J22 += mp rho^2, Lambda21 += mp rho^2 sin phi cos phi, G2 += mp rho cos phi.
ACC is the inertial part (J_ii qdd_i), CENT the centripetal part (a velocity squared), COR the
Coriolis part (product of two different velocities) and GRV the gravity part; TOTAL is their
sum. CENT on joint 1, COR on joint 2 and GRV on joint 1 are identically zero.
"""

import math
from typing import NamedTuple, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .robot_params import RobotParams

PARTS = ('acc', 'cent', 'cor', 'grv', 'total')
#: Labels of the parts as the paper's figures print them.
PART_LABELS = {'acc': 'ACC', 'cent': 'CENT', 'cor': 'COR', 'grv': 'GRV', 'total': 'TOTAL'}


class TorqueSplit(NamedTuple):
    """Joint torques [N m] by effect; each field has the shape of the inputs' (..., 2)."""

    acc: np.ndarray
    cent: np.ndarray
    cor: np.ndarray
    grv: np.ndarray
    total: np.ndarray


def torque_split(params: RobotParams, q: ArrayLike, qd: ArrayLike,
                 qdd: ArrayLike) -> TorqueSplit:
    """Evaluate (2.39)/(2.40) for arrays of states of shape (..., 2), vectorised."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    qdd = np.asarray(qdd, dtype=float)
    if q.shape[-1:] != (2,) or qd.shape != q.shape or qdd.shape != q.shape:
        raise ValueError(
            f'q, qd and qdd must have the same shape (..., 2), got {q.shape}, {qd.shape}, '
            f'{qdd.shape}')
    rod = params.m2 * params.a2 ** 2 / 3.0                    # link 2 about joint 2
    s2 = np.sin(q[..., 1])
    c2 = np.cos(q[..., 1])
    cc = rod * c2 ** 2                                         # horizontal reach squared
    sc = rod * s2 * c2
    g2 = 0.5 * params.m2 * params.a2 * c2
    if params.payload_mass > 0.0:
        mp_rho_sq = params.payload_mass * params.payload_radius ** 2
        sp = np.sin(q[..., 1] + params.payload_angle)
        cp = np.cos(q[..., 1] + params.payload_angle)
        cc = cc + mp_rho_sq * cp ** 2
        sc = sc + mp_rho_sq * sp * cp
        g2 = g2 + params.payload_mass * params.payload_radius * cp
        rod = rod + mp_rho_sq
    acc = np.empty_like(q)
    cent = np.zeros_like(q)
    cor = np.zeros_like(q)
    grv = np.zeros_like(q)
    acc[..., 0] = (params.i1 + cc) * qdd[..., 0]                          # J11 qdd1
    acc[..., 1] = rod * qdd[..., 1]                                       # J22 qdd2
    cor[..., 0] = -2.0 * sc * qd[..., 0] * qd[..., 1]                    # sigma11 qd1 qd2
    cent[..., 1] = sc * qd[..., 0] ** 2                                  # Lambda21 qd1^2
    grv[..., 1] = params.g * g2                                          # G2 g
    return TorqueSplit(acc, cent, cor, grv, acc + cent + cor + grv)


def torque_split_one(params: RobotParams, q: Sequence[float], qd: Sequence[float],
                     qdd: Sequence[float]) -> Tuple[Tuple[float, float], ...]:
    """
    Evaluate :func:`torque_split` for one state, with plain floats (fast path for nodes).

    Returns a tuple of five ``(tau1, tau2)`` tuples in the order of :data:`PARTS`.
    """
    rod = params.m2 * params.a2 ** 2 / 3.0
    s2 = math.sin(q[1])
    c2 = math.cos(q[1])
    cc = rod * c2 * c2
    sc = rod * s2 * c2
    g2 = 0.5 * params.m2 * params.a2 * c2
    if params.payload_mass > 0.0:
        mp_rho_sq = params.payload_mass * params.payload_radius ** 2
        sp = math.sin(q[1] + params.payload_angle)
        cp = math.cos(q[1] + params.payload_angle)
        cc += mp_rho_sq * cp * cp
        sc += mp_rho_sq * sp * cp
        g2 += params.payload_mass * params.payload_radius * cp
        rod += mp_rho_sq
    acc = ((params.i1 + cc) * qdd[0], rod * qdd[1])
    cent = (0.0, sc * qd[0] * qd[0])
    cor = (-2.0 * sc * qd[0] * qd[1], 0.0)
    grv = (0.0, params.g * g2)
    total = (acc[0] + cent[0] + cor[0] + grv[0], acc[1] + cent[1] + cor[1] + grv[1])
    return acc, cent, cor, grv, total
