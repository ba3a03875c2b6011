"""
The trajectory annotation without ROS, checked against independent references.

References: the closed form (2.39)/(2.40) evaluated directly (torque_split), Pinocchio's
rnea, crba and generalized gravity on a UR5 built from its URDF by Pinocchio itself, and
JTC's interpolation (jtc_interpolation.sample_jtc, itself checked against scipy) played
densely over the annotated trajectory, as JTC executes it.
"""

import math

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pinocchio as pin
import pytest
from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.dynamics_model import PaperArmModel
from twolink_dynamics.model.jtc_interpolation import (fill_accelerations, linear_effort_error,
                                                      sample_jtc)
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split
from twolink_dynamics.model.trajectory_annotation import (
    annotate, path_effort_error, REASONS, REST_VELOCITY, trajectory_arrays, TrajectoryRejected)
from twolink_dynamics.model.urdf_model import UrdfChainModel
from urdf_references import robot_path

ROBOT = RobotParams()
MODEL = PaperArmModel(ROBOT)
UR5 = robot_path('ur_description/urdf/ur5_robot.urdf')


def arrays(names, times, q, qd=None, qdd=None, model=MODEL):
    """Check whole arrays as the node checks a message (None: empty at every point)."""
    count = len(times)
    empty = [[] for _ in range(count)]
    ns = np.round(np.asarray(times) * 1e9).astype(np.int64)
    return trajectory_arrays(names, ns, np.asarray(q).tolist(),
                             empty if qd is None else np.asarray(qd).tolist(),
                             empty if qdd is None else np.asarray(qdd).tolist(),
                             model.joint_names)


def smooth_motion(t, n=2, seed=3):
    """Sinusoids per joint: q, qd, qdd exactly, shape (len(t), n)."""
    rng = np.random.default_rng(seed)
    amplitude, omega, phase = rng.uniform(0.3, 1.0, n), rng.uniform(1.0, 3.0, n), \
        rng.uniform(0, 6, n)
    angle = omega * np.asarray(t)[:, None] + phase
    return (amplitude * np.sin(angle), amplitude * omega * np.cos(angle),
            -amplitude * omega ** 2 * np.sin(angle))


def dense_error(result, model_total, step=1e-3):
    """Play the annotated trajectory as JTC does every ``step``; worst |effort - exact|."""
    times = result.times_ns * 1e-9
    t = np.arange(times[0], times[-1], step)
    path = sample_jtc(times, result.positions, result.velocities, result.accelerations,
                      result.parts['total'], t=t)
    return np.max(np.abs(path.effort - model_total(path.q, path.qd, path.qdd)), axis=0)


def paper_total(order):
    """TOTAL of the closed form for arrays whose columns are the joints ``order``."""
    def total(q, qd, qdd):
        index = [order.index(name) for name in ('joint1', 'joint2')]
        back = np.argsort(index)
        return torque_split(ROBOT, q[:, index], qd[:, index], qdd[:, index]).total[:, back]
    return total


def test_efforts_at_the_points_are_the_model_in_the_trajectorys_joint_order():
    t = np.linspace(0.0, 2.0, 11)
    q, qd, qdd = smooth_motion(t)
    # Given as (joint2, joint1): columns swapped.
    result = annotate(arrays(['joint2', 'joint1'], t, q, qd, qdd), MODEL)
    assert result.joint_names == ('joint2', 'joint1') and not result.rest_at_end
    assert_array_equal(result.times_ns, np.round(t * 1e9))
    assert_array_equal(result.positions, q)
    assert_array_equal(result.accelerations, qdd)
    reference = torque_split(ROBOT, q[:, ::-1], qd[:, ::-1], qdd[:, ::-1])
    for part in ('acc', 'cent', 'cor', 'grv', 'total'):
        assert_allclose(result.parts[part], getattr(reference, part)[:, ::-1], rtol=0,
                        atol=1e-12, err_msg=part)


def test_missing_accelerations_are_filled_by_jtcs_cubic_spline():
    t = np.array([0.0, 0.3, 0.8, 1.0, 1.7])
    q, qd, _ = smooth_motion(t)
    result = annotate(arrays(['joint1', 'joint2'], t, q, qd), MODEL)
    assert_allclose(result.accelerations, fill_accelerations(t, q, qd), rtol=0, atol=1e-12)
    assert_allclose(result.parts['total'], torque_split(ROBOT, q, qd, result.accelerations)
                    .total, rtol=0, atol=1e-12)


def test_positions_only_stay_positions_only_with_jtcs_segment_velocities():
    t = np.array([0.0, 0.5, 1.0, 2.0])
    q = smooth_motion(t)[0]
    result = annotate(arrays(['joint1', 'joint2'], t, q), MODEL)
    assert result.velocities is None and result.accelerations is None and result.rest_at_end
    slopes = np.diff(q, axis=0) / np.diff(t)[:, None]
    expected = torque_split(ROBOT, q[:-1], slopes, np.zeros_like(slopes)).total
    assert_allclose(result.parts['total'][:-1], expected, rtol=0, atol=1e-12)
    # JTC holds the last point with zero velocity: the effort there is the holding torque.
    assert_allclose(result.parts['total'][-1], torque_split(ROBOT, q[-1], [0, 0], [0, 0])
                    .total, rtol=0, atol=1e-12)


def test_a_trajectory_that_ends_at_rest_ends_with_the_holding_torque():
    case = PAPER_CASES['fig22']
    t = np.arange(601) / 100.0
    motion = bang_bang_profile(t, case.start_positions, case.goal_positions, case.duration)
    assert np.all(motion.qdd[-1] != 0.0)               # the profile's left-hand -a at T
    result = annotate(arrays(['joint1', 'joint2'], t, *motion), MODEL)
    assert result.rest_at_end
    assert_array_equal(result.accelerations[-1], 0.0)
    assert_array_equal(result.accelerations[:-1], motion.qdd[:-1])
    gravity = torque_split(ROBOT, motion.q[-1], [0.0, 0.0], [0.0, 0.0])
    assert_allclose(result.parts['total'][-1], gravity.grv, rtol=0, atol=1e-12)
    # After the end JTC repeats the last point, effort included: the torque that holds it.
    held = sample_jtc(t, result.positions, result.velocities, result.accelerations,
                      result.parts['total'], t=[6.0, 7.5, 60.0])
    assert_allclose(held.effort, np.tile(gravity.total, (3, 1)), rtol=0, atol=1e-12)
    # A last velocity just under JTC's float epsilon counts as rest; just over does not.
    for velocity, rest in ((0.5 * REST_VELOCITY, True), (2.0 * REST_VELOCITY, False)):
        qd = motion.qd.copy()
        qd[-1] = velocity
        assert annotate(arrays(['joint1', 'joint2'], t, motion.q, qd, motion.qdd),
                        MODEL).rest_at_end is rest


@pytest.mark.parametrize('name', ['fig05', 'fig22', 'fig28', 'fig36'])
@pytest.mark.parametrize('period', [0.0, 0.1, 0.02])
def test_played_as_jtc_does_the_effort_is_within_the_reported_bound(name, period):
    """Dense 1 ms play of the annotated trajectory against the closed form at JTC's path."""
    case = PAPER_CASES[name]
    t = np.arange(int(round(case.duration * 100)) + 1) / 100.0
    motion = bang_bang_profile(t, case.start_positions, case.goal_positions, case.duration)
    order = ['joint2', 'joint1']
    result = annotate(arrays(order, t, *(m[:, ::-1] for m in motion)), MODEL, period)
    if period:
        assert_allclose(np.diff(result.times_ns[:-1]), round(period * 1e9), rtol=0, atol=1)
    measured = dense_error(result, paper_total(order))
    assert np.all(measured <= 1.01 * result.effort_error + 1e-9), (measured,
                                                                   result.effort_error)
    assert np.all(measured >= 0.95 * result.effort_error - 1e-9)


def test_between_the_points_the_bound_is_second_order_in_the_period():
    """A planner-like trajectory: sparse points (q, qd, qdd), resampled ever finer."""
    t = np.linspace(0.0, 3.0, 13)
    q, qd, qdd = smooth_motion(t)
    bounds, measured = [], []
    for period in (0.05, 0.025, 0.0125):
        result = annotate(arrays(['joint1', 'joint2'], t, q, qd, qdd), MODEL, period)
        # The resampled points lie on JTC's path of the input.
        path = sample_jtc(t, q, qd, qdd, t=result.times_ns[:-1] * 1e-9)
        assert_allclose(result.positions[:-1], path.q, rtol=0, atol=1e-12)
        bounds.append(np.max(result.effort_error))
        measured.append(np.max(dense_error(result, paper_total(['joint1', 'joint2']),
                                           step=2e-4)))
    assert_allclose(measured, bounds, rtol=0.02)
    ratios = np.array(bounds[:-1]) / np.array(bounds[1:])
    assert np.all((ratios > 3.0) & (ratios < 5.0)), ratios


def test_the_bound_is_jtc_interpolations_linear_effort_error_when_velocities_are_given():
    t = np.linspace(0.0, 2.0, 9)
    q, qd, qdd = smooth_motion(t)
    result = annotate(arrays(['joint1', 'joint2'], t, q, qd, qdd), MODEL)
    assert_allclose(result.effort_error, linear_effort_error(t, q, qd, qdd, MODEL),
                    rtol=1e-12, atol=1e-15)
    assert_allclose(path_effort_error(t, q, qd, qdd, result.parts['total'], MODEL),
                    result.effort_error, rtol=0, atol=0)


def test_max_effort_error_refuses_what_it_cannot_keep():
    case = PAPER_CASES['fig36']
    t = np.arange(101) / 100.0
    motion = bang_bang_profile(t, case.start_positions, case.goal_positions, case.duration)
    given = arrays(['joint1', 'joint2'], t, *motion)
    bound = np.max(annotate(given, MODEL).effort_error)
    assert annotate(given, MODEL, max_effort_error=1.01 * bound).effort_error.max() == bound
    with pytest.raises(TrajectoryRejected, match='max_effort_error') as refused:
        annotate(given, MODEL, max_effort_error=0.99 * bound)
    assert refused.value.reason == 'effort_error_bound'


def ur5_reference(names, q, qd, qdd):
    """Pinocchio on the URDF directly: (TOTAL, ACC, GRV) per state, columns as ``names``."""
    model = pin.buildModelFromUrdf(UR5)
    data = model.createData()
    index = [model.getJointId(name) - 1 for name in names]
    out = np.zeros((3,) + q.shape)
    for k in range(q.shape[0]):
        qk, vk, ak = (np.zeros(model.nv) for _ in range(3))
        qk[index], vk[index], ak[index] = q[k], qd[k], qdd[k]
        total = pin.rnea(model, data, qk, vk, ak)
        mass = pin.crba(model, data, qk)
        mass = np.triu(mass) + np.triu(mass, 1).T
        gravity = pin.computeGeneralizedGravity(model, data, qk)
        out[:, k] = total[index], (mass @ ak)[index], gravity[index]
    return out


@pytest.mark.parametrize('period', [0.0, 0.05])
def test_a_urdf_arm_equals_pinocchio_in_any_joint_order(period):
    model = UrdfChainModel.from_urdf_file(UR5)
    names = list(model.joint_names)
    rng = np.random.default_rng(5)
    order = [names[i] for i in rng.permutation(len(names))]
    t = np.linspace(0.0, 1.0, 6)
    q, qd, qdd = smooth_motion(t, n=6, seed=11)
    qd[-1] = 0.0
    result = annotate(arrays(order, t, q, qd, qdd, model=model), model, period)
    assert result.joint_names == tuple(order)
    state_qdd = result.accelerations
    total, acc, grv = ur5_reference(order, result.positions, result.velocities, state_qdd)
    assert_allclose(result.parts['total'], total, rtol=0, atol=1e-9)
    assert_allclose(result.parts['acc'], acc, rtol=0, atol=1e-9)
    assert_allclose(result.parts['grv'], grv, rtol=0, atol=1e-9)
    assert_allclose(result.parts['cent'] + result.parts['cor'], total - acc - grv, rtol=0,
                    atol=1e-9)
    assert_array_equal(result.accelerations[-1], 0.0)           # ends at rest

    def exact(pq, pqd, pqdd):
        return ur5_reference(order, pq, pqd, pqdd)[0]
    measured = dense_error(result, exact, step=5e-3)
    assert np.all(measured <= 1.05 * result.effort_error + 1e-9)


NAMES = ['joint1', 'joint2']
T3 = [0, 500_000_000, 1_000_000_000]
Q3 = [[0.0, 0.1], [0.2, 0.3], [0.4, 0.5]]
V3 = [[0.0, 0.0], [0.1, 0.1], [0.0, 0.0]]
NONE3 = [[], [], []]
BAD_INPUTS = {
    'empty_trajectory': (NAMES, [], [], [], []),
    'no_joint_names': ([], T3, NONE3, NONE3, NONE3),
    'duplicate_joint': (['joint1', 'joint1'], T3, Q3, V3, NONE3),
    'unknown_joint': (['joint1', 'joint2', 'gripper'], T3, [p + [0] for p in Q3], NONE3,
                      NONE3),
    'missing_joint': (['joint1'], T3, [[0.0], [0.1], [0.2]], NONE3, NONE3),
    'non_increasing_time': (NAMES, [0, 500_000_000, 500_000_000], Q3, V3, NONE3),
    'no_positions': (NAMES, T3, NONE3, V3, NONE3),
    'mixed_lengths': (NAMES, T3, [[0.0, 0.1], [0.2], [0.4, 0.5]], V3, NONE3),
    'accelerations_without_velocities': (NAMES, T3, Q3, NONE3, V3),
    'non_finite': (NAMES, T3, Q3, [[0.0, 0.0], [math.nan, 0.1], [0.0, 0.0]], NONE3),
}


@pytest.mark.parametrize('reason', list(BAD_INPUTS))
def test_every_bad_input_is_refused_with_its_reason(reason):
    with pytest.raises(TrajectoryRejected) as refused:
        trajectory_arrays(*BAD_INPUTS[reason], MODEL.joint_names)
    assert refused.value.reason == reason and reason in REASONS
    assert '\n' not in str(refused.value)


@pytest.mark.parametrize('field,values,named', [
    ('velocities', [[0.0, 0.0], [], [0.0, 0.0]], 'point 1 has 0 velocities'),
    ('accelerations', [[0.0, 0.0], [0.0, 0.0], [0.0]], 'point 2 has 1 accelerations'),
    ('positions', [[0.0, 0.1], [0.2, 0.3], [0.4, math.inf]], 'positions of point 2 is inf'),
])
def test_the_refusal_names_the_point(field, values, named):
    given = {'positions': Q3, 'velocities': V3, 'accelerations': NONE3}
    given[field] = values
    with pytest.raises(TrajectoryRejected, match=named):
        trajectory_arrays(NAMES, T3, given['positions'], given['velocities'],
                          given['accelerations'], MODEL.joint_names)


def test_resampling_into_too_many_points_is_refused():
    given = trajectory_arrays(NAMES, [0, 3_600_000_000_000], [[0, 0], [1, 1]], NONE3[:2],
                              NONE3[:2], MODEL.joint_names)
    with pytest.raises(TrajectoryRejected) as refused:
        annotate(given, MODEL, resample_period=1e-3)
    assert refused.value.reason == 'too_many_points'


def test_a_non_finite_torque_is_refused():
    class Broken(PaperArmModel):

        def split(self, q, qd, qdd):
            parts = super().split(q, qd, qdd)
            return parts._replace(total=parts.total * np.nan)
    given = trajectory_arrays(NAMES, T3, Q3, V3, NONE3, MODEL.joint_names)
    with pytest.raises(TrajectoryRejected) as refused:
        annotate(given, Broken(ROBOT))
    assert refused.value.reason == 'non_finite_result'
