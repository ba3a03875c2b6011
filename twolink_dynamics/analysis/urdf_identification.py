"""
Least-squares identification of the base inertial parameters and friction of a URDF chain.

The joint torques are linear in the standard inertial parameters of the moving bodies
(Atkeson, An & Hollerbach 1986), ten per body in Pinocchio's order: m, m c (first moment)
and the rotational inertia about the joint frame's origin (``Inertia.toDynamicParameters``)::

    tau = Y(q, qd, qdd) theta                  (pin.computeJointTorqueRegressor)

Not every column of Y is independent.  The base parameters are chosen numerically (Gautier
1990; Gautier & Khalil 1990): Y stacked over random states, ``W P = Q [R1 R2]`` by QR with
column pivoting, rank r, gives ``beta = theta_1 + R1^-1 R2 theta_2`` (the r independent
parameters theta_1 with the dependent theta_2 grouped into them, ``beta = K theta``) and
``tau = Y_1 beta``.  Friction adds ``fv_j qd_j + fc_j sign(qd_j)`` per joint.

A written URDF needs every link inertial, which beta does not fix.  The choice here: keep
the nominal values in every direction beta cannot see (the null space of K) and move the
identified change into the rest, ``theta = theta_nom + K^+ (beta - K theta_nom)`` (the
smallest change, in scaled units, that reproduces beta; K^+ the pseudo-inverse); where that
leaves a link physically impossible, the smallest step along the null space (beta
unchanged) that makes every link's pseudo-inertia positive definite.
"""

from typing import NamedTuple, Optional, Sequence
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin
import scipy.linalg
import scipy.optimize

from .identification import EXCITATION_THRESHOLD, IdentificationError
from ..model.urdf_audit import link_inertias

#: Pinocchio's order of a body's ten standard parameters (toDynamicParameters).
PARAMETER_KINDS = ('m', 'mx', 'my', 'mz', 'Ixx', 'Ixy', 'Iyy', 'Ixz', 'Iyz', 'Izz')
#: Units of each kind.
KIND_UNITS = ('kg',) + ('kg m',) * 3 + ('kg m^2',) * 6
#: A pivot of R below this fraction of the largest marks the rank (W is column-scaled).
RANK_TOLERANCE = 1e-9
#: Coefficients of K smaller than this are rounding noise and set to 0.
COEFFICIENT_TOLERANCE = 1e-10


class BaseParameterSet(NamedTuple):
    """The base parameters of a model: beta = K theta, named by their independent parameter."""

    parameter_names: tuple      # every standard parameter, 'Izz[link]', regressor order
    links: tuple                # the link whose inertial carries each body's parameters
    independent: np.ndarray     # indices (into parameter_names) of theta_1, beta's order
    combination: np.ndarray     # K (r, 10 nb)
    theta_nominal: np.ndarray   # the model's standard parameters
    unidentifiable: tuple       # standard parameters with no effect on any torque

    @property
    def names(self) -> tuple:
        """Return the names of the base parameters (their independent parameter)."""
        return tuple(self.parameter_names[i] for i in self.independent)

    @property
    def nominal(self) -> np.ndarray:
        """Return the nominal model's base parameters K theta_nom."""
        return self.combination @ self.theta_nominal

    def combination_text(self, index: int, digits: int = 4) -> str:
        """Return base parameter ``index`` as its sum, e.g. 'Izz[a] + 0.425 mx[b]'."""
        row = self.combination[index]
        lead = self.independent[index]
        terms = [self.parameter_names[lead]]
        for k in np.flatnonzero(row):
            if k == lead:
                continue
            sign = '-' if row[k] < 0 else '+'
            terms.append(f'{sign} {abs(row[k]):.{digits}g} {self.parameter_names[k]}')
        return ' '.join(terms)


class UrdfFit(NamedTuple):
    """Estimates with standard errors; base parameters the data did not excite named apart."""

    names: tuple                # fitted: base parameters, then fv_<joint>, fc_<joint>
    estimates: dict
    std_errors: dict
    nominal: dict               # nominal base parameters (friction: 0)
    not_excited: tuple          # base parameters (and friction terms) left out, nominal kept
    condition_number: float     # of the column-scaled regressor that was fitted
    rms_residual_before: np.ndarray
    rms_residual_after: np.ndarray
    samples: int
    base: BaseParameterSet
    joint_names: tuple

    def base_vector(self) -> np.ndarray:
        """Return beta: the estimates, nominal where not excited."""
        return np.array([self.estimates.get(n, self.nominal[n]) for n in self.base.names])

    def friction(self, kind: str) -> np.ndarray:
        """Return the fitted 'fv' or 'fc' per joint (0 where not fitted)."""
        return np.array([self.estimates.get(f'{kind}_{j}', 0.0) for j in self.joint_names])


def _body_links(model) -> tuple:
    """Return the link each body of the reduced Pinocchio model is (the joint's child)."""
    pmodel = model.pinocchio_model
    links = []
    for k in range(1, pmodel.njoints):
        children = [f.name for f in pmodel.frames
                    if f.type == pin.FrameType.BODY and f.parentJoint == k
                    and pmodel.frames[f.parentFrame].type == pin.FrameType.JOINT]
        links.append(children[0] if children else pmodel.names[k])
    return tuple(links)


def regressor(model, q, qd, qdd) -> np.ndarray:
    """Return Y (N, n, 10 nb) of a UrdfChainModel with tau = Y theta (mimic joints mapped)."""
    q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
    if q.shape[1:] != (model.n,) or qd.shape != q.shape or qdd.shape != q.shape:
        raise IdentificationError(f'q, qd, qdd must be (N, {model.n}) arrays, got {q.shape}, '
                                  f'{qd.shape}, {qdd.shape}')
    pmodel = model.pinocchio_model
    data = pmodel.createData()
    a = model.velocity_map
    v, acc = qd @ a.T, qdd @ a.T
    out = np.empty((len(q), pmodel.nv, 10 * (pmodel.njoints - 1)))
    for k in range(len(q)):
        out[k] = pin.computeJointTorqueRegressor(
            pmodel, data, model.pinocchio_configuration(q[k]), v[k], acc[k])
    return np.einsum('vj,kvp->kjp', a, out)


def standard_parameters(model) -> np.ndarray:
    """Return theta (10 nb) of the model's bodies (Pinocchio's toDynamicParameters)."""
    pmodel = model.pinocchio_model
    return np.concatenate([pmodel.inertias[k].toDynamicParameters()
                           for k in range(1, pmodel.njoints)])


def random_states(model, count: int, seed: int = 0):
    """Return ``count`` random states within the position limits (+-pi where unbounded)."""
    rng = np.random.default_rng(seed)
    limits = np.array([(max(lo, -np.pi), min(hi, np.pi)) if np.isfinite(hi - lo) and
                       hi - lo < 2 * np.pi else (-np.pi, np.pi)
                       for lo, hi in model.position_limits])
    q = rng.uniform(limits[:, 0], limits[:, 1], (count, model.n))
    return q, rng.normal(0.0, 1.0, q.shape), rng.normal(0.0, 1.0, q.shape)


def base_parameter_set(model, states: int = 0, seed: int = 0) -> BaseParameterSet:
    """
    Choose the base parameters numerically: QR with column pivoting of Y over random states.

    ``states``: number of random states (default 10 nb / n + 20, more rows than columns).
    Columns are scaled to unit norm before the QR so that the units do not pick the pivots.
    """
    pmodel = model.pinocchio_model
    bodies = pmodel.njoints - 1
    links = _body_links(model)
    names = tuple(f'{kind}[{link}]' for link in links for kind in PARAMETER_KINDS)
    states = states or (10 * bodies) // model.n + 20
    w = regressor(model, *random_states(model, states, seed)).reshape(-1, 10 * bodies)
    norms = np.linalg.norm(w, axis=0)
    zero = norms <= RANK_TOLERANCE * norms.max()
    scale = np.where(zero, 1.0, norms)
    _, r, pivots = scipy.linalg.qr(w / scale, mode='economic', pivoting=True)
    diagonal = np.abs(np.diag(r))
    rank = int(np.sum(diagonal > RANK_TOLERANCE * diagonal[0]))
    independent, dependent = pivots[:rank], pivots[rank:]
    grouping = scipy.linalg.solve_triangular(r[:rank, :rank], r[:rank, rank:])
    grouping = grouping * scale[dependent][None, :] / scale[independent][:, None]
    grouping[np.abs(grouping) < COEFFICIENT_TOLERANCE] = 0.0
    combination = np.zeros((rank, 10 * bodies))
    combination[np.arange(rank), independent] = 1.0
    combination[:, dependent] = grouping
    order = np.argsort(independent)       # beta in the order of the standard parameters
    return BaseParameterSet(names, links, independent[order], combination[order],
                            standard_parameters(model),
                            tuple(names[i] for i in np.flatnonzero(zero)))


def friction_names(joint_names) -> tuple:
    """Return 'fv_<joint>' for every joint, then 'fc_<joint>'."""
    return tuple(f'fv_{j}' for j in joint_names) + tuple(f'fc_{j}' for j in joint_names)


def full_regressor(model, base: BaseParameterSet, q, qd, qdd, friction=True) -> np.ndarray:
    """Return [Y_1 | qd | sign(qd)] (N, n, r + 2n): base parameters, then friction."""
    y = regressor(model, q, qd, qdd)[..., base.independent]
    if not friction:
        return y
    qd = np.asarray(qd, dtype=float)
    eye = np.eye(model.n)
    return np.concatenate([y, qd[:, :, None] * eye, np.sign(qd)[:, :, None] * eye], axis=-1)


def fit_urdf(model, base: BaseParameterSet, q, qd, qdd, tau, friction=True,
             min_speed=0.0) -> UrdfFit:
    """
    Fit the base parameters (and friction) to measured torques ``tau`` (N, n) by least squares.

    Columns the data does not excite (RMS below EXCITATION_THRESHOLD of the largest) are left
    out, named in ``not_excited`` and kept nominal.  With friction, a joint's equation is
    left out where that joint moves slower than ``min_speed`` [rad/s] (velocity reversals).
    Standard errors: sigma^2 (Y^T Y)^-1 with sigma^2 the residual variance.
    """
    tau = np.asarray(tau, dtype=float)
    y = full_regressor(model, base, q, qd, qdd, friction)
    if tau.shape != y.shape[:2]:
        raise IdentificationError(f'tau must be {y.shape[:2]}, got {tau.shape}')
    names = base.names + (friction_names(model.joint_names) if friction else ())
    nominal = dict(zip(base.names, base.nominal.tolist()))
    prior = np.concatenate([base.nominal, np.zeros(len(names) - len(base.names))])
    keep = np.ones(tau.shape, dtype=bool)
    if friction and min_speed > 0.0:
        keep = np.abs(np.asarray(qd, dtype=float)) >= min_speed
    matrix, target = y[keep], tau[keep]
    column_rms = np.sqrt(np.mean(matrix ** 2, axis=0)) if len(target) else np.zeros(len(names))
    excited = column_rms > EXCITATION_THRESHOLD * max(column_rms.max(), 1e-300)
    if len(target) <= excited.sum():
        raise IdentificationError(f'{len(tau)} samples cannot identify {excited.sum()} '
                                  'parameters')
    # Unexcited columns stay at their prior: subtract their (tiny) contribution.
    target = target - matrix[:, ~excited] @ prior[~excited]
    sub, scale = matrix[:, excited], column_rms[excited]
    theta_scaled, *_ = np.linalg.lstsq(sub / scale, target, rcond=None)
    theta = theta_scaled / scale
    residual = target - sub @ theta
    sigma2 = float(residual @ residual) / (len(target) - len(theta))
    covariance = sigma2 * np.linalg.pinv(sub.T @ sub)
    std = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    estimate = prior.copy()
    estimate[excited] = theta
    used = [n for n, e in zip(names, excited) if e]
    return UrdfFit(tuple(used), dict(zip(used, theta.tolist())), dict(zip(used, std.tolist())),
                   {**nominal, **dict.fromkeys(names[len(base.names):], 0.0)},
                   tuple(n for n, e in zip(names, excited) if not e),
                   float(np.linalg.cond(sub / scale)),
                   np.sqrt(np.mean((tau - y @ prior) ** 2, axis=0)),
                   np.sqrt(np.mean((tau - y @ estimate) ** 2, axis=0)), len(tau), base,
                   tuple(model.joint_names))


def identified_standard_parameters(base: BaseParameterSet, beta) -> np.ndarray:
    """
    Return theta with K theta = beta, nominal in K's null space (the documented choice).

    theta = theta_nom + S (K S)^+ (beta - K theta_nom), S the nominal scale of each
    parameter kind (so that kg, kg m and kg m^2 weigh alike).
    """
    theta = base.theta_nominal
    kinds = np.arange(len(theta)) % 10
    groups = [(0,), (1, 2, 3), (4, 5, 6, 7, 8, 9)]
    scale = np.ones(len(theta))
    for group in groups:
        members = np.isin(kinds, group)
        size = np.max(np.abs(theta[members])) if members.any() else 0.0
        scale[members] = size if size > 0.0 else 1.0
    weighted = base.combination * scale
    change = np.linalg.pinv(weighted) @ (np.asarray(beta, dtype=float) - base.nominal)
    return theta + scale * change


def pseudo_inertia(params) -> np.ndarray:
    """Return the 4x4 pseudo-inertia [[S, h], [h^T, m]] of 10 parameters (Wensing 2017)."""
    m, h = params[0], params[1:4]
    xx, xy, yy, xz, yz, zz = params[4:]
    rotational = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    second = 0.5 * np.trace(rotational) * np.eye(3) - rotational
    return np.block([[second, h[:, None]], [h[None, :], np.array([[m]])]])


def physical_standard_parameters(base: BaseParameterSet, theta, own) -> np.ndarray:
    """
    Move theta along K's null space (beta unchanged) until every link is physical.

    ``own`` (nb, 10): the parameters of the link each body's change goes to.  If a link's
    pseudo-inertia has a negative eigenvalue, the smallest scaled null-space step that
    makes each at least 1e-6 of its trace is found by SLSQP (Wensing, Kim & Slotine 2017:
    physical consistency is J positive definite); theta is returned unchanged otherwise.
    """
    change = theta - base.theta_nominal

    def smallest(values, margin):
        links = own + values.reshape(-1, 10)
        matrices = [pseudo_inertia(p) for p in links]
        return np.array([np.linalg.eigvalsh(j)[0] - margin * max(np.trace(j), 1e-12)
                         for j in matrices])

    if np.all(smallest(change, 0.0) > 0.0):
        return theta
    null = scipy.linalg.null_space(base.combination)
    if null.shape[1] == 0:
        return theta
    scale = np.maximum(np.abs(base.theta_nominal), 1e-3)
    result = scipy.optimize.minimize(
        lambda z: float(np.sum((null @ z / scale) ** 2)), np.zeros(null.shape[1]),
        method='SLSQP', constraints=[{'type': 'ineq',
                                      'fun': lambda z: smallest(change + null @ z, 1e-6)}],
        options={'maxiter': 200})
    if np.all(smallest(change + null @ result.x, 0.0) > 0.0):
        return theta + null @ result.x
    return theta


def _inertial_element(inertia: 'pin.Inertia') -> ElementTree.Element:
    element = ElementTree.Element('inertial')
    lever = inertia.lever
    ElementTree.SubElement(element, 'origin', xyz=' '.join(f'{v:.17g}' for v in lever),
                           rpy='0 0 0')
    ElementTree.SubElement(element, 'mass', value=f'{inertia.mass:.17g}')
    i = inertia.inertia
    ElementTree.SubElement(element, 'inertia', ixx=f'{i[0, 0]:.17g}', ixy=f'{i[0, 1]:.17g}',
                           ixz=f'{i[0, 2]:.17g}', iyy=f'{i[1, 1]:.17g}',
                           iyz=f'{i[1, 2]:.17g}', izz=f'{i[2, 2]:.17g}')
    return element


def identified_urdf(urdf_text: str, model, result: UrdfFit,
                    comment: Optional[str] = None) -> str:
    """
    Return the URDF with the identified inertials and friction (``<dynamics>``).

    Each body's change (identified minus nominal standard parameters,
    :func:`identified_standard_parameters`) is added to the inertial of the link its joint
    moves (the link frame is the joint frame); links hung on it by fixed or locked joints
    keep theirs, so the body sums to the identified parameters.  Viscous and Coulomb
    friction go into the joints' ``<dynamics damping friction>`` (a negative estimate as 0).
    """
    base = result.base
    own = dict(link_inertias(pin.buildModelFromXML(urdf_text)))
    theta = identified_standard_parameters(base, result.base_vector())
    theta = physical_standard_parameters(base, theta, np.array(
        [own[link].toDynamicParameters() for link in base.links]))
    change = (theta - base.theta_nominal).reshape(-1, 10)
    root = ElementTree.fromstring(urdf_text)
    links = {link.get('name'): link for link in root.findall('link')}
    for link_name, delta in zip(base.links, change):
        link = links[link_name]
        params = own[link_name].toDynamicParameters() + delta
        if not params[0] > 0.0:
            raise IdentificationError(f'the identified mass of link {link_name!r} is '
                                      f'{params[0]:.6g} kg, not positive; the recording '
                                      'cannot give a usable description')
        inertial = link.find('inertial')
        position = list(link).index(inertial) if inertial is not None else 0
        if inertial is not None:
            link.remove(inertial)
        link.insert(position, _inertial_element(pin.Inertia.FromDynamicParameters(params)))
    joints = {joint.get('name'): joint for joint in root.findall('joint')}
    for name, fv, fc in zip(result.joint_names, result.friction('fv'), result.friction('fc')):
        joint = joints[name]
        dynamics = joint.find('dynamics')
        if dynamics is None:
            dynamics = ElementTree.SubElement(joint, 'dynamics')
        dynamics.set('damping', f'{max(fv, 0.0):.17g}')     # URDF readers refuse < 0
        dynamics.set('friction', f'{max(fc, 0.0):.17g}')
    if comment:
        root.insert(0, ElementTree.Comment(' ' + comment.replace('--', '- -') + ' '))
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding='unicode') + '\n'


def predicted_torques(model, result: UrdfFit, q, qd, qdd, friction=True) -> np.ndarray:
    """Return the identified model's torques Y_1 beta (+ friction) at the states."""
    y = full_regressor(model, result.base, q, qd, qdd, friction)
    vector = result.base_vector()
    if friction:
        vector = np.concatenate([vector, result.friction('fv'), result.friction('fc')])
    return y @ vector


def scaled_condition_number(model, base: BaseParameterSet, q, qd, qdd,
                            friction=True) -> float:
    """Return the condition number of the column-scaled stacked regressor of the states."""
    y = full_regressor(model, base, q, qd, qdd, friction).reshape(-1, len(base.names)
                                                                  + 2 * model.n * friction)
    rms = np.sqrt(np.mean(y ** 2, axis=0))
    if np.any(rms <= 0.0):
        return float('inf')
    return float(np.linalg.cond(np.linalg.qr(y / rms, mode='r')))


def standard_parameter_table(base: BaseParameterSet, indices: Sequence[int]) -> list:
    """Return (name, unit) of standard parameters by index (for reports)."""
    return [(base.parameter_names[i], KIND_UNITS[i % 10]) for i in indices]
