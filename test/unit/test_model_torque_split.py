"""
Check the closed-form torque split (2.39)/(2.40) against independent references.

References, none of which re-types the formulas of the module under test:

* Pinocchio's recursive Newton-Euler algorithm on a rigid-body model of the mechanism built
  from the Denavit-Hartenberg frames (2.1)/(2.2) of the paper;
* a numerical Lagrangian: kinetic and potential energy from point kinematics of the DH chain
  (link 2 integrated over its mass elements, link 1 from its inertia tensor and the angular
  velocity of its frame), velocities by complex-step differentiation of the forward
  kinematics, the Euler-Lagrange equations by finite differences;
* the energy balance along the paper's bang-bang motions;
* the statements the paper itself makes about the torques.
"""

import math

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pinocchio as pin
from pinocchio_reference import pinocchio_model
import pytest

from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split, torque_split_one

PARAM_SETS = {
    'paper_default': RobotParams(),
    'axial_inertia': RobotParams(m1=2.5, m2=0.7, d1=0.4, a2=1.3, g=9.81,
                                 link1_axial_inertia=0.2),
    'heavy_short': RobotParams(m1=3.2, m2=4.1, d1=0.75, a2=0.35, g=1.62),
    'light_long': RobotParams(m1=0.3, m2=0.45, d1=1.9, a2=2.2, g=9.80665,
                              link1_axial_inertia=1.7),
    'tip_payload': RobotParams(payload_mass=0.2),
    'offset_payload': RobotParams(m1=1.4, m2=0.8, d1=0.6, a2=0.9, payload_mass=1.3,
                                  payload_offset_x=0.15, payload_offset_y=-0.25),
}
PARAM_IDS = list(PARAM_SETS)
#: The paper's mechanism: no payload (its statements of section 2 are about these).
NO_PAYLOAD_IDS = [n for n in PARAM_IDS if PARAM_SETS[n].payload_mass == 0.0]

#: Complex step [-] for exact first derivatives of the forward kinematics.
COMPLEX_STEP = 1e-30


def _random_states(seed, count, q_range=math.pi, qd_range=3.0, qdd_range=6.0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-q_range, q_range, (count, 2))
    qd = rng.uniform(-qd_range, qd_range, (count, 2))
    qdd = rng.uniform(-qdd_range, qdd_range, (count, 2))
    return q, qd, qdd


# --- Denavit-Hartenberg chain of the paper, (2.1) and (2.2) -------------------------------

def _a01(q1, d1):
    """A01 of (2.1) for an array of angles, shape (..., 4, 4); works for complex angles."""
    c, s = np.cos(q1), np.sin(q1)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([
        np.stack([c, zero, -s, zero], -1),
        np.stack([s, zero, c, zero], -1),
        np.stack([zero, -one, zero, d1 * one], -1),
        np.stack([zero, zero, zero, one], -1),
    ], -2)


def _a12(q2, a2):
    """A12 of (2.2) for an array of angles, shape (..., 4, 4); works for complex angles."""
    c, s = np.cos(q2), np.sin(q2)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([
        np.stack([c, -s, zero, a2 * c], -1),
        np.stack([s, c, zero, a2 * s], -1),
        np.stack([zero, zero, one, zero], -1),
        np.stack([zero, zero, zero, one], -1),
    ], -2)


def _chain(q, params):
    q = np.asarray(q)
    a01 = _a01(q[..., 0], params.d1)
    return a01, a01 @ _a12(q[..., 1], params.a2)


def test_dh_chain_matches_the_papers_description():
    """Home: link 2 horizontal; theta2 = -90 deg hangs down (z0 points down); z1 horizontal."""
    params = PARAM_SETS['axial_inertia']
    a01, a02 = _chain(np.array([0.0, 0.0]), params)
    assert_allclose(a02[:3, 3], [params.a2, 0.0, params.d1], atol=1e-15)
    _, a02 = _chain(np.array([0.3, -math.pi / 2]), params)
    assert_allclose(a02[:3, 3], [0.0, 0.0, params.d1 + params.a2], atol=1e-15)
    a01, _ = _chain(np.array([0.7, 0.1]), params)
    assert a01[2, 2] == 0.0


# --- energies from point kinematics ---------------------------------------------------------

def _link1_body_inertia(params):
    """Inertia tensor of link 1 about its COM in frame 1; z0 is frame 1's -y axis."""
    perpendicular = params.i1 / 2.0 + params.m1 * params.d1 ** 2 / 12.0
    return np.diag([perpendicular, params.i1, perpendicular])


def _energies(params, q, qd):
    """
    Kinetic and potential energy for arrays of states (..., 2), from the kinematics only.

    Velocities are exact directional derivatives of the forward kinematics, computed by the
    complex step ``f(q + i h qd)``. Link 2 is a thin uniform rod from joint 2 (at
    ``(-a2, 0, 0)`` in frame 2) to the tip; its energies are integrated over the mass
    elements by Gauss-Legendre quadrature (exact here: the integrands are quadratic in the
    arc length). Link 1's COM is on z0 at ``d1/2``; its kinetic energy comes from its
    inertia tensor and the angular velocity of frame 1.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    a01c, a02c = _chain(q + 1j * COMPLEX_STEP * qd, params)
    nodes, weights = np.polynomial.legendre.leggauss(4)
    arc = 0.5 * params.a2 * (nodes + 1.0)
    weights = 0.5 * params.a2 * weights
    rod_points = np.stack([arc - params.a2, 0 * arc, 0 * arc, 1 + 0 * arc], -1)   # (k, 4)
    points = np.einsum('...ij,kj->...ki', a02c, rod_points)                      # (..., k, 4)
    position = points.real[..., :3]
    velocity = points.imag[..., :3] / COMPLEX_STEP
    density = params.m2 / params.a2
    kinetic2 = 0.5 * density * np.einsum('k,...k->...', weights,
                                         np.sum(velocity ** 2, axis=-1))
    potential2 = -params.g * density * np.einsum('k,...k->...', weights, position[..., 2])

    rotation = a01c.real[..., :3, :3]
    rotation_rate = a01c.imag[..., :3, :3] / COMPLEX_STEP
    omega_hat = np.swapaxes(rotation, -1, -2) @ rotation_rate
    omega = np.stack([omega_hat[..., 2, 1], omega_hat[..., 0, 2], omega_hat[..., 1, 0]], -1)
    com1 = np.einsum('...ij,j->...i', a01c, np.array([0.0, params.d1 / 2.0, 0.0, 1.0]))
    com1_velocity = com1.imag[..., :3] / COMPLEX_STEP
    inertia1 = _link1_body_inertia(params)
    kinetic1 = (0.5 * np.einsum('...i,ij,...j->...', omega, inertia1, omega)
                + 0.5 * params.m1 * np.sum(com1_velocity ** 2, axis=-1))
    potential1 = -params.g * params.m1 * com1.real[..., 2]
    # Payload: a point mass at (payload_offset_x, payload_offset_y, 0) in frame 2 (the tip).
    payload = np.einsum('...ij,j->...i', a02c, np.array(
        [params.payload_offset_x, params.payload_offset_y, 0.0, 1.0]))
    kinetic3 = 0.5 * params.payload_mass * np.sum(
        (payload.imag[..., :3] / COMPLEX_STEP) ** 2, axis=-1)
    potential3 = -params.g * params.payload_mass * payload.real[..., 2]
    return kinetic1 + kinetic2 + kinetic3, potential1 + potential2 + potential3


def _lagrangian(params, q, qd):
    kinetic, potential = _energies(params, q, qd)
    return kinetic - potential


# Five-point central-difference stencil for a first derivative, error O(h^4).
STENCIL_OFFSETS = np.array([-2.0, -1.0, 1.0, 2.0])
STENCIL_WEIGHTS = np.array([1.0, -8.0, 8.0, -1.0]) / 12.0


def _momentum(params, q, qd):
    """dL/dqd by central differences; exact for any step as T is quadratic in qd."""
    eye = np.eye(2)
    step = 0.5
    return np.array([
        (_lagrangian(params, q, qd + step * eye[j]) - _lagrangian(params, q, qd - step * eye[j]))
        / (2.0 * step) for j in range(2)])


def _euler_lagrange(params, q, qd, qdd, step=1e-3):
    """Return d/dt(dL/dqd) - dL/dq along q(t) = q + qd t + qdd t^2/2, by finite differences."""
    q, qd, qdd = (np.asarray(v, dtype=float) for v in (q, qd, qdd))
    momentum_rate = sum(
        w * _momentum(params, q + qd * (k * step) + 0.5 * qdd * (k * step) ** 2,
                      qd + qdd * (k * step))
        for k, w in zip(STENCIL_OFFSETS, STENCIL_WEIGHTS)) / step
    eye = np.eye(2)
    lagrangian_gradient = np.array([
        sum(w * _lagrangian(params, q + k * step * eye[j], qd)
            for k, w in zip(STENCIL_OFFSETS, STENCIL_WEIGHTS)) / step
        for j in range(2)])
    return momentum_rate - lagrangian_gradient


def _potential_gradient(params, q, step=1e-3):
    eye = np.eye(2)
    return np.array([
        sum(w * _energies(params, q + k * step * eye[j], np.zeros(2))[1]
            for k, w in zip(STENCIL_OFFSETS, STENCIL_WEIGHTS)) / step
        for j in range(2)])


def _mass_matrix_from_energy(params, q):
    """M_ij = d^2 T / dqd_i dqd_j by a central difference (exact: T is quadratic in qd)."""
    eye = np.eye(2)
    mass = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            mass[i, j] = sum(
                si * sj * _energies(params, q, si * eye[i] + sj * eye[j])[0]
                for si in (1.0, -1.0) for sj in (1.0, -1.0)) / 4.0
    return mass


def _mass_matrix_from_split(params, q):
    eye = np.eye(2)
    return np.stack([torque_split(params, q, np.zeros(2), eye[j]).acc for j in range(2)], -1)


# --- a. Pinocchio --------------------------------------------------------------------------

@pytest.mark.parametrize('name', PARAM_IDS)
def test_pinocchio_model_reproduces_the_dh_frames(name):
    """The joint-2 frame times a2 along x equals A01 A12 of the paper, for any angles."""
    params = PARAM_SETS[name]
    model = pinocchio_model(params)
    data = model.createData()
    tip_offset = pin.SE3(np.eye(3), np.array([params.a2, 0.0, 0.0]))
    q, _, _ = _random_states(1, 25)
    for state in q:
        pin.forwardKinematics(model, data, state)
        _, a02 = _chain(state, params)
        assert_allclose((data.oMi[2] * tip_offset).homogeneous, a02, atol=1e-12)


def _pinocchio_terms(params, q, qd, qdd):
    model = pinocchio_model(params)
    data = model.createData()
    zero = np.zeros(2)
    total = pin.rnea(model, data, q, qd, qdd).copy()
    gravity = pin.computeGeneralizedGravity(model, data, q).copy()
    inertial = pin.rnea(model, data, q, zero, qdd) - gravity
    velocity = pin.rnea(model, data, q, qd, zero) - gravity
    squares = sum(pin.rnea(model, data, q, qd * e, zero) - gravity for e in np.eye(2))
    return total, gravity, inertial, velocity, squares, velocity - squares


@pytest.mark.parametrize('name', PARAM_IDS)
def test_split_matches_pinocchio(name):
    """TOTAL, GRV, ACC, CENT and COR equal Pinocchio's RNEA terms within 1e-9."""
    params = PARAM_SETS[name]
    q, qd, qdd = _random_states(100 + PARAM_IDS.index(name), 200)
    split = torque_split(params, q, qd, qdd)
    for k in range(len(q)):
        total, gravity, inertial, velocity, squares, cross = _pinocchio_terms(
            params, q[k], qd[k], qdd[k])
        assert_allclose(split.total[k], total, rtol=0, atol=1e-9)
        assert_allclose(split.grv[k], gravity, rtol=0, atol=1e-9)
        assert_allclose(split.acc[k], inertial, rtol=0, atol=1e-9)
        assert_allclose(split.cent[k] + split.cor[k], velocity, rtol=0, atol=1e-9)
        # Centripetal: terms in a single velocity squared (only one qd_j nonzero at a time).
        assert_allclose(split.cent[k], squares, rtol=0, atol=1e-9)
        # Coriolis: the rest, products of two different velocities.
        assert_allclose(split.cor[k], cross, rtol=0, atol=1e-9)


def test_pinocchio_gravity_sign_convention():
    """With z0 down, GRV2 > 0 at home (link horizontal) and 0 when hanging (theta2 = -90)."""
    params = PARAM_SETS['paper_default']
    model = pinocchio_model(params)
    data = model.createData()
    home = pin.computeGeneralizedGravity(model, data, np.array([0.4, 0.0])).copy()
    hanging = pin.computeGeneralizedGravity(model, data, np.array([0.4, -math.pi / 2]))
    assert home[1] > 0.0
    assert_allclose(home, [0.0, params.m2 * params.g * params.a2 / 2.0], atol=1e-12)
    assert_allclose(hanging, [0.0, 0.0], atol=1e-12)
    split = torque_split(params, np.array([0.4, 0.0]), np.zeros(2), np.zeros(2))
    assert split.grv[1] > 0.0


# --- b. numerical Lagrangian ----------------------------------------------------------------

@pytest.mark.parametrize('name', PARAM_IDS)
def test_total_matches_numerical_euler_lagrange(name):
    """TOTAL equals d/dt(dL/dqd) - dL/dq of the numerically evaluated Lagrangian."""
    params = PARAM_SETS[name]
    q, qd, qdd = _random_states(7 + PARAM_IDS.index(name), 20)
    split = torque_split(params, q, qd, qdd)
    for k in range(len(q)):
        reference = _euler_lagrange(params, q[k], qd[k], qdd[k])
        assert_allclose(split.total[k], reference, rtol=0, atol=1e-6)


@pytest.mark.parametrize('name', PARAM_IDS)
def test_mass_matrix_and_gravity_match_the_energies(name):
    """ACC columns are the Hessian of T in qd (off-diagonals 0); GRV is the gradient of V."""
    params = PARAM_SETS[name]
    q, _, _ = _random_states(11 + PARAM_IDS.index(name), 20)
    for state in q:
        assert_allclose(_mass_matrix_from_split(params, state),
                        _mass_matrix_from_energy(params, state), rtol=0, atol=1e-9)
        split = torque_split(params, state, np.zeros(2), np.zeros(2))
        assert_allclose(split.grv, _potential_gradient(params, state), rtol=0, atol=1e-8)


def test_numerical_lagrangian_detects_a_wrong_model():
    """The Euler-Lagrange reference is sensitive: a 1 % change in m2 is far above tolerance."""
    params = PARAM_SETS['paper_default']
    wrong = RobotParams(m1=1.0, m2=1.01, d1=1.0, a2=1.0)
    q, qd, qdd = np.array([0.2, 0.3]), np.array([0.5, -0.4]), np.array([0.1, 0.2])
    difference = torque_split(params, q, qd, qdd).total - _euler_lagrange(wrong, q, qd, qdd)
    assert np.max(np.abs(difference)) > 1e-3


# --- c. energy balance along the paper's motions --------------------------------------------

def _half_motion(case, first_half, samples):
    duration = case.duration
    t = np.linspace(0.0, duration / 2.0, samples) if first_half else np.linspace(
        duration / 2.0, duration, samples)
    motion = bang_bang_profile(t, case.start_positions, case.goal_positions, duration)
    qdd = motion.qdd.copy()
    # Constant acceleration of each half, (3.6): +a then -a, a = 4 dtheta / T^2.
    accel = 4.0 * (np.array(case.goal_positions) - np.array(case.start_positions)) / duration ** 2
    qdd[:] = accel if first_half else -accel
    return t, motion.q, motion.qd, qdd


@pytest.mark.parametrize('name', PARAM_IDS)
@pytest.mark.parametrize('case_name', sorted(PAPER_CASES))
def test_power_integrates_to_energy_change(case_name, name):
    """Integral of sum(tau_i qd_i) over each half equals the change of kinetic + potential."""
    params = PARAM_SETS[name]
    case = PAPER_CASES[case_name]
    for first_half in (True, False):
        t, q, qd, qdd = _half_motion(case, first_half, 4001)
        total = torque_split(params, q, qd, qdd).total
        power = np.sum(total * qd, axis=-1)
        work = np.trapezoid(power, t)
        kinetic, potential = _energies(params, q[[0, -1]], qd[[0, -1]])
        energy = kinetic + potential
        change = energy[1] - energy[0]
        assert abs(change) > 1e-3
        assert_allclose(work, change, rtol=1e-6)


def test_energy_balance_detects_a_wrong_torque():
    """Dropping the Coriolis term of fig22 breaks the energy balance far beyond tolerance."""
    params = PARAM_SETS['paper_default']
    t, q, qd, qdd = _half_motion(PAPER_CASES['fig22'], True, 20001)
    split = torque_split(params, q, qd, qdd)
    power = np.sum((split.total - split.cor) * qd, axis=-1)
    kinetic, potential = _energies(params, q[[0, -1]], qd[[0, -1]])
    change = (kinetic + potential)[1] - (kinetic + potential)[0]
    assert abs(np.trapezoid(power, t) - change) > 1e-3 * np.trapezoid(np.abs(power), t)


# --- d. exact zeros ---------------------------------------------------------------------------

@pytest.mark.parametrize('name', PARAM_IDS)
def test_structural_zeros_are_exact(name):
    """CENT on joint 1, COR on joint 2 and GRV on joint 1 are exactly 0.0."""
    params = PARAM_SETS[name]
    q, qd, qdd = _random_states(3, 500, q_range=10.0, qd_range=50.0, qdd_range=100.0)
    split = torque_split(params, q, qd, qdd)
    assert_array_equal(split.cent[..., 0], 0.0)
    assert_array_equal(split.cor[..., 1], 0.0)
    assert_array_equal(split.grv[..., 0], 0.0)
    for k in range(0, len(q), 25):
        _acc, cent, cor, grv, _total = torque_split_one(params, q[k], qd[k], qdd[k])
        assert cent[0] == 0.0 and cor[1] == 0.0 and grv[0] == 0.0


# --- e. fast path, vectorisation, shape errors ------------------------------------------------

@pytest.mark.parametrize('name', PARAM_IDS)
def test_scalar_path_agrees_with_vectorised(name):
    """torque_split_one returns five (tau1, tau2) float tuples equal to torque_split."""
    params = PARAM_SETS[name]
    q, qd, qdd = _random_states(5, 300)
    split = torque_split(params, q, qd, qdd)
    for k in range(len(q)):
        one = torque_split_one(params, tuple(q[k]), tuple(qd[k]), tuple(qdd[k]))
        assert len(one) == 5
        for part, reference in zip(one, split):
            assert isinstance(part, tuple) and len(part) == 2
            assert all(isinstance(v, float) for v in part)
            assert_allclose(part, reference[k], rtol=0, atol=1e-12)


def test_vectorised_equals_a_loop_and_keeps_shape():
    """(N, 2) and (A, B, 2) inputs give the same numbers as one call per state."""
    params = PARAM_SETS['axial_inertia']
    q, qd, qdd = _random_states(9, 60)
    split = torque_split(params, q, qd, qdd)
    for part in split:
        assert part.shape == (60, 2)
    for k in range(len(q)):
        single = torque_split(params, q[k], qd[k], qdd[k])
        for part, reference in zip(single, split):
            assert part.shape == (2,)
            assert_allclose(part, reference[k], rtol=0, atol=1e-15)
    grid = torque_split(params, q.reshape(6, 10, 2), qd.reshape(6, 10, 2), qdd.reshape(6, 10, 2))
    for part, reference in zip(grid, split):
        assert part.shape == (6, 10, 2)
        assert_array_equal(part.reshape(60, 2), reference)
    listed = torque_split(params, q[0].tolist(), qd[0].tolist(), qdd[0].tolist())
    assert_array_equal(listed.total, split.total[0])


@pytest.mark.parametrize('shapes', [
    ((3,), (3,), (3,)),
    ((2,), (3,), (2,)),
    ((2,), (2,), (1,)),
    ((4, 2), (2,), (4, 2)),
    ((4, 2), (4, 2), (5, 2)),
    ((), (), ()),
    ((2, 3), (2, 3), (2, 3)),
])
def test_shape_errors_raise_value_error(shapes):
    """Inputs that are not three arrays of one shape (..., 2) are refused."""
    arrays = [np.zeros(shape) for shape in shapes]
    with pytest.raises(ValueError):
        torque_split(PARAM_SETS['paper_default'], *arrays)


# --- f. the paper's own statements -------------------------------------------------------------

@pytest.mark.parametrize('name', NO_PAYLOAD_IDS)
def test_static_torques_as_the_paper_states(name):
    """At rest tau1 = 0, tau2 = m2 a2 g cos(theta2)/2: max at 0, zero at -90 deg."""
    params = PARAM_SETS[name]
    theta2 = np.linspace(-math.pi, math.pi, 3601)
    q = np.stack([np.full_like(theta2, 0.3), theta2], -1)
    split = torque_split(params, q, np.zeros_like(q), np.zeros_like(q))
    assert_array_equal(split.total[:, 0], 0.0)
    assert_allclose(split.total[:, 1], params.m2 * params.a2 * params.g * np.cos(theta2) / 2.0,
                    rtol=0, atol=1e-12)
    assert theta2[np.argmax(split.total[:, 1])] == pytest.approx(0.0, abs=1e-12)
    hanging = torque_split(params, np.array([0.3, -math.pi / 2]), np.zeros(2), np.zeros(2))
    assert_allclose(hanging.total, [0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize('name', NO_PAYLOAD_IDS)
def test_effective_inertias_as_the_paper_states(name):
    """J11 at theta2 = 0 is i1 + m2 a2^2/3; at theta2 = -90 deg only i1; J22 = m2 a2^2/3."""
    params = PARAM_SETS[name]
    home = torque_split(params, np.array([1.1, 0.0]), np.zeros(2), np.array([1.0, 1.0]))
    assert_allclose(home.acc, [params.i1 + params.m2 * params.a2 ** 2 / 3.0,
                               params.m2 * params.a2 ** 2 / 3.0], rtol=1e-14)
    hanging = torque_split(params, np.array([1.1, -math.pi / 2]), np.zeros(2),
                           np.array([1.0, 0.0]))
    assert_allclose(hanging.acc[0], params.i1, rtol=1e-14)


def test_i1_defaults_to_the_papers_value():
    """With link1_axial_inertia = 0 the joint-1 inertia at theta2 = -90 deg is m1 d1^2/3."""
    params = RobotParams(m1=2.0, m2=1.0, d1=0.6, a2=1.0)
    split = torque_split(params, np.array([0.0, -math.pi / 2]), np.zeros(2),
                         np.array([1.0, 0.0]))
    assert_allclose(split.acc[0], 2.0 * 0.36 / 3.0, rtol=1e-14)
