"""
Physical consistency of the links' inertial parameters (pseudo-inertia matrices, (2.27)).

The pseudo-inertia matrix of a link in its own frame is ``J = integral of r r^T dm`` with
``r = (x, y, z, 1)``::

    J = [[S, m c], [m c^T, m]],   S = integral of (x, y, z)^T (x, y, z) dm

(``S`` is the second-moment matrix about the frame origin, ``c`` the centre of mass).  A real
body has ``J`` positive semidefinite (PSD).  Equivalently: ``m > 0``, and the second moments
about the centre of mass ``S - m c c^T`` are PSD, which is the same as the triangle
inequalities of the principal moments of inertia about the centre of mass
(``I_a <= I_b + I_c``) together with the centre of mass lying inside the body's
second-moment ellipsoid (``m c^T S^-1 c <= 1``).

Frames are those of (2.1)/(2.2).  In frame 1 the joint-1 axis is the y1 axis (y1 = -z0) and
link 1 runs from the origin of frame 1 up to the base, along +y1, with its centre of mass at
``(0, d1/2, 0)`` (the paper's G1).  In frame 2 (at the tip of link 2) link 2 runs along -x2
with its centre of mass at ``(-a2/2, 0, 0)``.

The bodies this package's robot implies (:func:`robot_bodies`):

- link 2: a uniform thin rod along x2, the paper's (2.29);
- link 1: a uniform solid cylinder coaxial with the joint-1 axis, length d1, radius
  ``sqrt(2 i1 / m1)`` (its centre of mass on the axis at ``(0, d1/2, 0)``), whose moment of
  inertia about the joint-1 axis is ``i1`` (:attr:`RobotParams.i1`, ``m1 d1^2 / 3`` by
  default).  The paper's (2.28) as printed puts the rod's second moment on z1 while its
  centre of mass is on y1, which no body can have; (2.39) only sees the moment about the
  axis, so the cylinder gives the same torques (:func:`lagrangian_torques` shows it).
"""

import math
from typing import (Any, Dict, Iterable, List, Mapping, NamedTuple, Optional, Sequence, Tuple,
                    Union)

import numpy as np
from numpy.typing import ArrayLike
import yaml

from .robot_params import PARAMETER_DOCS, RobotParams

__all__ = [
    'AuditResult', 'LinkAudit', 'audit_matrices', 'audit_pseudo_inertia', 'audit_robot',
    'cylinder_link1',
    'lagrangian_torques', 'load_pseudo_inertia_file', 'paper_j1', 'paper_j2',
    'pseudo_inertia', 'robot_bodies', 'rod_link2', 'torque_equivalence',
]

_AXES = ('x', 'y', 'z')


class LinkAudit(NamedTuple):
    """Audit of one pseudo-inertia matrix; ``findings`` empty when it is a valid body."""

    name: str
    ok: bool
    findings: list
    matrix: np.ndarray
    eigenvalues: Optional[np.ndarray]


class AuditResult(NamedTuple):
    """Outcome of :func:`audit_robot` or of a pseudo-inertia file: ok, plain-words findings."""

    ok: bool
    findings: list
    notes: list = []
    links: tuple = ()


def pseudo_inertia(mass: float, com: ArrayLike, second_moment: ArrayLike) -> np.ndarray:
    """Return the 4x4 pseudo-inertia matrix of mass, centre of mass and S about the origin."""
    mass = float(mass)
    com = np.asarray(com, dtype=float).reshape(3)
    second_moment = np.asarray(second_moment, dtype=float).reshape(3, 3)
    j = np.zeros((4, 4))
    j[:3, :3] = second_moment
    j[:3, 3] = j[3, :3] = mass * com
    j[3, 3] = mass
    return j


def paper_j1(m1: float = 1.0, d1: float = 1.0) -> np.ndarray:
    """Return J1 exactly as printed in (2.28) (not a physical body)."""
    return np.array([[0.0, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, m1 * d1 / 2.0],
                     [0.0, 0.0, m1 * d1 ** 2 / 3.0, 0.0],
                     [0.0, m1 * d1 / 2.0, 0.0, m1]])


def paper_j2(m2: float = 1.0, a2: float = 1.0) -> np.ndarray:
    """Return J2 exactly as printed in (2.29): a uniform thin rod along x2."""
    return np.array([[m2 * a2 ** 2 / 3.0, 0.0, 0.0, -m2 * a2 / 2.0],
                     [0.0, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 0.0],
                     [-m2 * a2 / 2.0, 0.0, 0.0, m2]])


def rod_link2(m2: float, a2: float) -> np.ndarray:
    """Return link 2 as this package models it: uniform thin rod, COM (-a2/2, 0, 0)."""
    return paper_j2(m2, a2)


def cylinder_link1(m1: float, d1: float, i1: float) -> np.ndarray:
    """
    Return link 1 as a uniform solid cylinder coaxial with the joint-1 axis (y1).

    Length d1, centre of mass (0, d1/2, 0), moment of inertia about the axis ``i1``
    (radius ``sqrt(2 i1 / m1)``): S = diag(i1/2, m1 d1^2/3, i1/2).
    """
    return pseudo_inertia(m1, (0.0, d1 / 2.0, 0.0),
                          np.diag([i1 / 2.0, m1 * d1 ** 2 / 3.0, i1 / 2.0]))


def _fmt(value):
    return f'{value:.6g}'


def _vec(values):
    return '(' + ', '.join(_fmt(v + 0.0) for v in values) + ')'


def _direction(vector):
    vector = np.asarray(vector, dtype=float)
    k = int(np.argmax(np.abs(vector)))
    if abs(abs(vector[k]) - 1.0) < 1e-9:
        return f'the {_AXES[k]} axis'
    return f'direction {_vec(vector * np.sign(vector[k]))}'


def audit_pseudo_inertia(matrix: ArrayLike, name: str = 'link') -> LinkAudit:
    """Check one pseudo-inertia matrix; findings say in plain words what fails and by how much."""
    findings = []
    try:
        j = np.asarray(matrix, dtype=float)
    except (TypeError, ValueError):
        return LinkAudit(name, False, [f'{name}: the matrix is not numeric: {matrix!r}'],
                         np.zeros((4, 4)), None)
    if j.shape != (4, 4):
        return LinkAudit(name, False, [f'{name}: expected a 4x4 matrix, got shape {j.shape}'],
                         j, None)
    if not np.all(np.isfinite(j)):
        return LinkAudit(name, False, [f'{name}: the matrix holds non-finite values'], j, None)
    scale = max(float(np.max(np.abs(j))), 1e-300)
    tol = 1e-9 * scale
    asym = float(np.max(np.abs(j - j.T)))
    if asym > tol:
        findings.append(f'{name}: the matrix is not symmetric (largest |J - J^T| = '
                        f'{_fmt(asym)}); a pseudo-inertia matrix always is')
        return LinkAudit(name, False, findings, j, None)
    eigenvalues = np.linalg.eigvalsh(j)
    mass = j[3, 3]
    if mass <= 0.0:
        findings.append(f'{name}: the mass J[3][3] = {_fmt(mass)} kg must be > 0')
    if eigenvalues[0] < -tol:
        findings.append(
            f'{name}: the pseudo-inertia matrix is not positive semidefinite: its smallest '
            f'eigenvalue is {_fmt(eigenvalues[0])} (eigenvalues {_vec(eigenvalues)}), so no '
            f'body has it')
    if mass > 0.0:
        com = j[:3, 3] / mass
        second = j[:3, :3]
        about_com = second - mass * np.outer(com, com)
        sigma, axes = np.linalg.eigh(about_com)
        moments = np.sum(sigma) - sigma           # principal moments of inertia about the COM
        for k in range(3):
            if sigma[k] < -tol:
                others = [i for i in range(3) if i != k]
                findings.append(
                    f'{name}: about the centre of mass {_vec(com)} m the second moment along '
                    f'{_direction(axes[:, k])} is {_fmt(sigma[k])} kg m^2 < 0; the principal '
                    f'moments of inertia there, {_vec(moments)} kg m^2, break the triangle '
                    f'inequality I_a <= I_b + I_c: {_fmt(moments[k])} > '
                    f'{_fmt(moments[others[0]])} + {_fmt(moments[others[1]])}')
        w, v = np.linalg.eigh(second)
        for k in range(3):
            if w[k] < -tol:
                findings.append(
                    f'{name}: the second moment about the frame origin along '
                    f'{_direction(v[:, k])} is {_fmt(w[k])} kg m^2 < 0, which no mass '
                    f'distribution has')
        inside = 0.0
        for k in range(3):
            along = float(v[:, k] @ com)
            if w[k] <= tol:
                if abs(along) > 1e-9 * max(1.0, float(np.max(np.abs(com)))):
                    findings.append(
                        f'{name}: the centre of mass {_vec(com)} m lies {_fmt(along)} m along '
                        f'{_direction(v[:, k])}, but the matrix gives the body no extent in '
                        f'that direction (second moment {_fmt(w[k])} kg m^2): the centre of '
                        f"mass is outside the body's second-moment ellipsoid")
                    inside = math.inf
            elif w[k] > 0.0:
                inside += mass * along ** 2 / w[k]
        if math.isfinite(inside) and inside > 1.0 + 1e-9:
            findings.append(
                f"{name}: the centre of mass {_vec(com)} m lies outside the body's "
                f'second-moment ellipsoid: m c^T S^-1 c = {_fmt(inside)} > 1')
    return LinkAudit(name, not findings, findings, j, eigenvalues)


def _param(values, name, default):
    value = values.get(name, default)
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def robot_bodies(params: Union[RobotParams, Mapping[str, Any]]
                 ) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return the pseudo-inertia matrices (J1, J2) of the bodies the robot parameters imply.

    ``params`` is a :class:`RobotParams` or a mapping of its fields (not validated, so
    that an impossible value shows up in the audit instead of an exception).
    """
    values = params.as_dict() if isinstance(params, RobotParams) else dict(params)
    defaults = RobotParams()
    m1 = _param(values, 'm1', defaults.m1)
    m2 = _param(values, 'm2', defaults.m2)
    d1 = _param(values, 'd1', defaults.d1)
    a2 = _param(values, 'a2', defaults.a2)
    i1 = _param(values, 'link1_axial_inertia', 0.0)
    if i1 == 0.0:
        i1 = m1 * d1 ** 2 / 3.0
    j2 = rod_link2(m2, a2)
    payload = _param(values, 'payload_mass', 0.0)
    if payload != 0.0:
        # A point mass at (payload_offset_x, payload_offset_y, 0) of frame 2 (the tip).
        r = np.array([_param(values, 'payload_offset_x', 0.0),
                      _param(values, 'payload_offset_y', 0.0), 0.0, 1.0])
        j2 = j2 + payload * np.outer(r, r)
    return cylinder_link1(m1, d1, i1), j2


def audit_robot(params: Union[RobotParams, Mapping[str, Any]]) -> AuditResult:
    """
    Check that the robot parameters describe physically possible links.

    ``params``: :class:`RobotParams` or a mapping with its keys (m1, m2, d1, a2, g,
    link1_axial_inertia).  Returns :class:`AuditResult` with ``ok`` (True when every link's
    pseudo-inertia matrix is positive semidefinite with positive mass and the lengths are
    positive), ``findings`` (one plain-words sentence per failure, empty when ok) and
    ``notes`` (which bodies were assumed).  Never raises for bad numbers.
    """
    values = params.as_dict() if isinstance(params, RobotParams) else dict(params)
    findings = []
    for name in values:
        if name not in PARAMETER_DOCS:
            continue
        value = _param(values, name, 0.0)
        if not math.isfinite(value):
            findings.append(f'{name} ({PARAMETER_DOCS[name]}) must be a finite number, '
                            f'got {values.get(name)!r}')
    for name in ('d1', 'a2'):
        value = _param(values, name, 1.0)
        if math.isfinite(value) and value <= 0.0:
            findings.append(f'{name} ({PARAMETER_DOCS[name]}) must be > 0, got {value!r}')
    i1_value = _param(values, 'link1_axial_inertia', 0.0)
    if math.isfinite(i1_value) and i1_value < 0.0:
        findings.append(f'link 1: the moment of inertia about the joint-1 axis is '
                        f'{i1_value!r} kg m^2; a moment of inertia cannot be negative')
    payload = _param(values, 'payload_mass', 0.0)
    if math.isfinite(payload) and payload < 0.0:
        findings.append(f'the payload mass is {payload!r} kg; a mass cannot be negative')
    if findings and any('finite' in f for f in findings):
        return AuditResult(False, findings)
    j1, j2 = robot_bodies(values)
    name2 = 'link 2 (uniform rod along x2' + (' with payload)' if payload else ')')
    links = (audit_pseudo_inertia(j1, 'link 1 (cylinder about the joint-1 axis)'),
             audit_pseudo_inertia(j2, name2))
    for link in links:
        findings.extend(link.findings)
    i1 = (j1[0, 0] + j1[2, 2])
    notes = [
        f'link 1: uniform solid cylinder coaxial with the joint-1 axis, mass {_fmt(j1[3, 3])} '
        f'kg, length {_fmt(_param(values, "d1", 1.0))} m, centre of mass on the axis at '
        f'(0, d1/2, 0) in frame 1, moment of inertia about the axis {_fmt(i1)} kg m^2'
        + (f' (radius {_fmt(math.sqrt(i1 / j1[3, 3] * 2.0))} m)'
           if j1[3, 3] > 0 and i1 >= 0 else ''),
        f'link 2: uniform thin rod along x2, mass {_fmt(_param(values, "m2", 1.0))} kg, length '
        f'{_fmt(_param(values, "a2", 1.0))} m, centre of mass (-a2/2, 0, 0) in frame 2 (2.29)'
        + (f', plus a point payload of {_fmt(payload)} kg at (payload_offset_x, '
           f'payload_offset_y, 0) in frame 2' if payload else ''),
    ]
    return AuditResult(not findings, findings, notes, links)


def load_pseudo_inertia_file(path: str) -> List[Tuple[str, np.ndarray]]:
    """
    Read pseudo-inertia matrices from YAML; return a list of ``(name, 4x4 array)``.

    Layout: ``links: {NAME: {matrix: [[...], [...], [...], [...]], ...}, ...}`` (a bare
    4x4 list instead of the mapping works too).  Raises ValueError with a one-line message.
    """
    try:
        with open(path, 'r', encoding='utf-8') as stream:
            document = yaml.safe_load(stream)
    except OSError as exc:
        raise ValueError(f'cannot read pseudo-inertia file {path!r}: {exc}') from None
    except yaml.YAMLError as exc:
        raise ValueError(f'pseudo-inertia file {path!r} is not valid YAML: '
                         f'{str(exc).splitlines()[0]}') from None
    links = document.get('links') if isinstance(document, dict) else None
    if not isinstance(links, dict) or not links:
        raise ValueError(f'pseudo-inertia file {path!r}: expected a mapping "links:" of '
                         f'link name -> {{matrix: 4x4 list}}')
    result = []
    for name, entry in links.items():
        matrix = entry.get('matrix') if isinstance(entry, dict) else entry
        try:
            array = np.asarray(matrix, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f'pseudo-inertia file {path!r}: link {name!r}: matrix is not a '
                             f'4x4 list of numbers') from None
        if array.shape != (4, 4):
            raise ValueError(f'pseudo-inertia file {path!r}: link {name!r}: expected a 4x4 '
                             f'matrix, got shape {array.shape}')
        result.append((str(name), array))
    return result


def audit_matrices(named_matrices: Iterable[Tuple[str, ArrayLike]]) -> AuditResult:
    """Audit ``[(name, 4x4), ...]``; ok when every matrix is a valid body."""
    links = tuple(audit_pseudo_inertia(m, name) for name, m in named_matrices)
    findings = [f for link in links for f in link.findings]
    notes = [f'{link.name}: valid body (positive mass, pseudo-inertia positive semidefinite)'
             for link in links if link.ok]
    return AuditResult(not findings, findings, notes, links)


# -- generic Lagrangian (Uicker/Paul form, (2.30)-(2.38)) -----------------------------------

_Q = np.array([[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0],
               [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])


def _a01(q1, d1):
    c, s = math.cos(q1), math.sin(q1)
    return np.array([[c, 0.0, -s, 0.0], [s, 0.0, c, 0.0], [0.0, -1.0, 0.0, d1],
                     [0.0, 0.0, 0.0, 1.0]])


def _a12(q2, a2):
    c, s = math.cos(q2), math.sin(q2)
    return np.array([[c, -s, 0.0, a2 * c], [s, c, 0.0, a2 * s], [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def lagrangian_torques(j1: ArrayLike, j2: ArrayLike, d1: float, a2: float, g: float,
                       q: Sequence[float], qd: Sequence[float],
                       qdd: Sequence[float]) -> Dict[str, np.ndarray]:
    """
    Return joint torques from the generic Lagrangian of two links with pseudo-inertias j1, j2.

    ``tau_i = sum_k D_ik qdd_k + sum_k,m h_ikm qd_k qd_m + G_i`` with
    ``D_ik = sum_j Tr(U_jk J_j U_ji^T)``, ``h_ikm = sum_j Tr(U_jkm J_j U_ji^T)`` and
    ``G_i = -sum_j g^T U_ji J_j e4`` (``U_ji = d T_0j / d q_i``; frames (2.1)/(2.2);
    ``g^T = (0, 0, g, 0)``).  Returns a dict of (2,) arrays: ``inertial``, ``velocity``,
    ``gravity`` and ``total``.
    """
    a01, a12 = _a01(q[0], d1), _a12(q[1], a2)
    u = {(1, 1): _Q @ a01, (2, 1): _Q @ a01 @ a12, (2, 2): a01 @ _Q @ a12}
    uu = {(1, 1, 1): _Q @ _Q @ a01, (2, 1, 1): _Q @ _Q @ a01 @ a12,
          (2, 1, 2): _Q @ a01 @ _Q @ a12, (2, 2, 1): _Q @ a01 @ _Q @ a12,
          (2, 2, 2): a01 @ _Q @ _Q @ a12}
    jj = {1: np.asarray(j1, dtype=float), 2: np.asarray(j2, dtype=float)}
    gvec = np.array([0.0, 0.0, g, 0.0])
    inertial, velocity, gravity = np.zeros(2), np.zeros(2), np.zeros(2)
    for i in (1, 2):
        for j in range(i, 3):
            for k in range(1, j + 1):
                inertial[i - 1] += np.trace(u[j, k] @ jj[j] @ u[j, i].T) * qdd[k - 1]
                for m in range(1, j + 1):
                    velocity[i - 1] += (np.trace(uu[j, k, m] @ jj[j] @ u[j, i].T)
                                        * qd[k - 1] * qd[m - 1])
            gravity[i - 1] -= gvec @ u[j, i] @ jj[j][:, 3]
    return {'inertial': inertial, 'velocity': velocity, 'gravity': gravity,
            'total': inertial + velocity + gravity}


def torque_equivalence(params: RobotParams, j1: Optional[ArrayLike] = None, samples: int = 200,
                       seed: Optional[int] = 1) -> float:
    """
    Return the largest |difference| [N m] between the generic Lagrangian and (2.39)/(2.40).

    ``j1`` defaults to the cylinder of :func:`robot_bodies`; link 2 is the rod (2.29).
    States are drawn at random (seeded): angles in [-pi, pi], speeds and accelerations in
    [-2, 2].
    """
    from .torque_split import torque_split
    body1, body2 = robot_bodies(params)
    body1 = body1 if j1 is None else np.asarray(j1, dtype=float)
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(samples):
        q = rng.uniform(-math.pi, math.pi, 2)
        qd = rng.uniform(-2.0, 2.0, 2)
        qdd = rng.uniform(-2.0, 2.0, 2)
        generic = lagrangian_torques(body1, body2, params.d1, params.a2, params.g, q, qd, qdd)
        closed = torque_split(params, q, qd, qdd)
        worst = max(worst, float(np.max(np.abs(generic['total'] - closed.total))))
    return worst
