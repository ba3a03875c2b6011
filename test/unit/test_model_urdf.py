"""UrdfChainModel on real URDFs: Pinocchio's definitions, MuJoCo, properties and refusals."""

import math

import numpy as np
import pinocchio as pin
import pytest

from twolink_dynamics.model.dynamics_model import DynamicsModel
from twolink_dynamics.model.urdf_model import RobotDescriptionError, UrdfChainModel
from urdf_references import MujocoReference, robot_path

PANDA_ARM = tuple(f'panda_joint{i}' for i in range(1, 8))
#: id -> (URDF, model keyword arguments, positions of the joints the model locks)
ROBOTS = {
    'ur5': ('ur_description/urdf/ur5_robot.urdf', {}, {}),
    'panda_fingers_locked': ('panda_description/urdf/panda.urdf',
                             {'joint_names': PANDA_ARM,
                              'locked_positions': {'panda_finger_joint1': 0.03}},
                             {'panda_finger_joint1': 0.03, 'panda_finger_joint2': 0.03}),
    'double_pendulum': ('double_pendulum_description/urdf/double_pendulum.urdf', {}, {}),
    'kinova_continuous': ('kinova_description/robots/kinova.urdf', {}, {}),
}

#: A small arm of our own: revolute, fixed, prismatic (tilted), an unaligned revolute axis,
#: a mimic joint, and link inertias with products of inertia and a rotated inertial frame.
MIXED_ARM = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"/>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0.1 -0.05 0.2" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="2" lower="-3" upper="3"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.02 0.01 0.15" rpy="0.3 -0.2 0.5"/><mass value="2.0"/>
      <inertia ixx="0.05" ixy="0.004" ixz="-0.003" iyy="0.06" iyz="0.002" izz="0.03"/>
    </inertial>
  </link>
  <joint name="bracket" type="fixed">
    <parent link="l1"/><child link="l1b"/><origin xyz="0 0.1 0.3" rpy="0 0.4 0"/>
  </joint>
  <link name="l1b">
    <inertial><origin xyz="0.05 0 0" rpy="0 0 0"/><mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.004"/></inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="l1b"/><child link="l2"/>
    <origin xyz="0.2 0 0" rpy="0.5 0 -0.3"/><axis xyz="1 0 0"/>
    <limit effort="100" velocity="1" lower="-0.5" upper="0.5"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.1 0.02 -0.01" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="-0.001" izz="0.015"/>
    </inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.25 0 0.05" rpy="0 0 0"/><axis xyz="0.3 0.4 0.866"/>
    <limit effort="10" velocity="3" lower="-2" upper="2"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0.03 0.04 0.05" rpy="0.2 0.1 0"/><mass value="0.8"/>
      <inertia ixx="0.004" ixy="0.0005" ixz="0.0002" iyy="0.005" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <joint name="follower" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit effort="10" velocity="3" lower="-2" upper="2"/>
    <mimic joint="wrist" multiplier="-1.5" offset="0.2"/>
  </joint>
  <link name="l4">
    <inertial><origin xyz="0.07 0 0.01" rpy="0 0 0"/><mass value="0.4"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial>
  </link>
</robot>
"""


def _text(robot_id):
    with open(robot_path(ROBOTS[robot_id][0]), encoding='utf-8') as stream:
        return stream.read()


@pytest.fixture(scope='module', params=sorted(ROBOTS))
def robot(request):
    """Return (id, URDF text, model, positions of its locked joints)."""
    text = _text(request.param)
    model = UrdfChainModel.from_urdf_string(text, **ROBOTS[request.param][1])
    return request.param, text, model, ROBOTS[request.param][2]


def _states(n, count, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, (count, n))
    return q, rng.uniform(-2.0, 2.0, (count, n)), rng.uniform(-3.0, 3.0, (count, n))


def test_real_robots_use_the_compiled_kernel(robot):
    robot_id, _, model, _ = robot
    assert isinstance(model, DynamicsModel)
    assert model.uses_compiled_kernel, robot_id
    expected = {'ur5': 6, 'panda_fingers_locked': 7, 'double_pendulum': 2,
                'kinova_continuous': 6}[robot_id]
    assert model.n == expected == len(model.joint_names)


def test_split_equals_pinocchio_definition_on_random_states(robot):
    _, _, model, _ = robot
    q, qd, qdd = _states(model.n, 120, 1)
    shape = (4, 30, model.n)
    fast = model.split(q.reshape(shape), qd.reshape(shape), qdd.reshape(shape))
    reference = model.reference_split(q, qd, qdd)
    for name, a, b in zip(fast._fields, fast, reference):
        assert a.shape == shape
        assert np.max(np.abs(a.reshape(b.shape) - b)) < 1e-9, name


def test_split_one_equals_split(robot):
    _, _, model, _ = robot
    q, qd, qdd = _states(model.n, 5, 2)
    batch = model.split(q, qd, qdd)
    for t in range(5):
        one = model.split_one(q[t].tolist(), tuple(qd[t]), qdd[t])
        assert len(one) == 5 and all(len(part) == model.n for part in one)
        assert all(isinstance(v, float) for part in one for v in part)
        for p in range(5):
            assert np.allclose(one[p], batch[p][t], rtol=0.0, atol=1e-12)


def test_mujoco_urdf_import_agrees_on_total_gravity_and_inertial_part(robot):
    _, text, model, locked = robot
    reference = MujocoReference(text, gravity=model.gravity)
    q, qd, qdd = _states(model.n, 25, 3)
    split = model.split(q, qd, qdd)
    for t in range(len(q)):
        total, gravity, inertial = reference.evaluate(model.joint_names, q[t], qd[t], qdd[t],
                                                      locked)
        assert np.max(np.abs(split.total[t] - total)) < 1e-9
        assert np.max(np.abs(split.grv[t] - gravity)) < 1e-9
        assert np.max(np.abs(split.acc[t] - inertial)) < 1e-9


def test_parts_sum_to_total_and_scale_with_speed(robot):
    _, _, model, _ = robot
    q, qd, qdd = _states(model.n, 50, 4)
    split = model.split(q, qd, qdd)
    total = split.acc + split.cent + split.cor + split.grv
    assert np.max(np.abs(total - split.total)) < 1e-12 * max(1.0, np.max(np.abs(split.total)))
    scaled = model.split(q, -2.5 * qd, qdd)
    assert np.allclose(scaled.cent, 6.25 * split.cent, rtol=1e-12, atol=1e-12)
    assert np.allclose(scaled.cor, 6.25 * split.cor, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(split.cor)) > 1e-3                    # the test can fail


def test_coriolis_vanishes_when_one_joint_moves(robot):
    _, _, model, _ = robot
    q, qd, qdd = _states(model.n, 10, 5)
    for j in range(model.n):
        one = np.zeros_like(qd)
        one[:, j] = qd[:, j]
        split = model.split(q, one, qdd)
        assert np.max(np.abs(split.cor)) < 1e-12
        velocity_terms = model.reference_split(q, one, qdd)
        assert np.allclose(split.cent, velocity_terms.cent + velocity_terms.cor, atol=1e-12)


def test_mass_matrix_from_the_split_is_symmetric_positive_definite(robot):
    _, _, model, _ = robot
    q, _, _ = _states(model.n, 4, 6)
    for state in q:
        columns = model.split(np.tile(state, (model.n, 1)), np.zeros((model.n, model.n)),
                              np.eye(model.n)).acc.T
        assert np.allclose(columns, columns.T, atol=1e-12)
        assert np.min(np.linalg.eigvalsh(columns)) > 0.0
        assert np.allclose(columns, model.mass_matrix(state), atol=1e-12)


def test_energy_balance_along_a_motion(robot):
    """d/dt (qd^T M qd / 2 + V) = qd^T TOTAL: the power of the torques is the energy's rate."""
    _, _, model, _ = robot
    rng = np.random.default_rng(7)
    amplitude, rate, phase = (rng.uniform(0.3, 1.0, model.n), rng.uniform(0.5, 2.0, model.n),
                              rng.uniform(0, 6, model.n))
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    q = amplitude * np.sin(rate * t + phase)
    qd = amplitude * rate * np.cos(rate * t + phase)
    qdd = -amplitude * rate ** 2 * np.sin(rate * t + phase)
    power = np.sum(qd * model.split(q, qd, qdd).total, axis=1)
    h = t[1, 0] - t[0, 0]
    work = h / 3.0 * (power[0] + power[-1] + 4 * power[1:-1:2].sum() + 2 * power[2:-1:2].sum())

    def energy(k):
        return 0.5 * qd[k] @ model.mass_matrix(q[k]) @ qd[k] + model.potential_energy(q[k])

    change = energy(-1) - energy(0)
    assert abs(work - change) < 1e-8 * max(1.0, abs(change))
    assert abs(change) > 1e-3


def test_continuous_joints_take_plain_angles():
    model = UrdfChainModel.from_urdf_string(_text('kinova_continuous'))
    continuous = [i for i, name in enumerate(model.joint_names)
                  if model.position_limits[i] == (-math.inf, math.inf)]
    assert continuous == [0, 3, 5]
    q, qd, qdd = _states(model.n, 20, 8)
    turned = q.copy()
    turned[:, continuous] += 2.0 * math.pi
    for a, b in zip(model.split(q, qd, qdd), model.split(turned, qd, qdd)):
        assert np.allclose(a, b, atol=1e-12)
    config = model.pinocchio_configuration(q[0])
    assert config.shape == (9,)
    assert config[0:2] == pytest.approx([math.cos(q[0, 0]), math.sin(q[0, 0])])


def test_joint_names_choose_the_order_of_the_arrays():
    text = _text('ur5')
    model = UrdfChainModel.from_urdf_string(text)
    backwards = UrdfChainModel.from_urdf_string(text, joint_names=model.joint_names[::-1])
    q, qd, qdd = _states(6, 10, 9)
    for a, b in zip(model.split(q, qd, qdd), backwards.split(q[:, ::-1], qd[:, ::-1],
                                                             qdd[:, ::-1])):
        assert np.allclose(a[:, ::-1], b, atol=1e-12)


def test_limits_come_from_the_urdf():
    model = UrdfChainModel.from_urdf_string(_text('ur5'))
    assert model.effort_limits == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    assert model.velocity_limits == (3.15, 3.15, 3.15, 3.2, 3.2, 3.2)
    assert model.position_limits[2] == pytest.approx((-math.pi, math.pi))
    pendulum = UrdfChainModel.from_urdf_string(
        open(robot_path('double_pendulum_description/urdf/double_pendulum_continuous.urdf'),
             encoding='utf-8').read())
    assert pendulum.effort_limits == (math.inf, math.inf)
    assert 'joint1' in pendulum.describe() and 'numba' in pendulum.describe()


def test_default_panda_computes_the_finger_and_its_mimic_follows():
    model = UrdfChainModel.from_urdf_string(open(robot_path(ROBOTS['panda_fingers_locked'][0]),
                                                 encoding='utf-8').read())
    assert model.joint_names == PANDA_ARM + ('panda_finger_joint1',)
    assert model.mimic_joints == {'panda_finger_joint2': ('panda_finger_joint1', 1.0, 0.0)}
    assert not model.uses_compiled_kernel
    assert 'panda_finger_joint2 follows panda_finger_joint1' in model.describe()


# -- the mixed arm: prismatic, fixed, unaligned axis, mimic ---------------------------------

def _native_mimic_split(q, qd, qdd):
    """Split by Pinocchio's own mimic joints (an implementation independent of ours)."""
    native = pin.buildModelFromXML(MIXED_ARM, True)
    data = native.createData()
    free = pin.Model(native)
    free.gravity.linear = np.zeros(3)
    free_data = free.createData()
    zero = np.zeros(native.nv)
    grv = pin.computeGeneralizedGravity(native, data, q)
    acc = pin.rnea(free, free_data, q, zero, qdd)
    velocity_terms = pin.rnea(free, free_data, q, qd, zero)
    cent = sum(pin.rnea(free, free_data, q, qd[j] * np.eye(native.nv)[j], zero)
               for j in range(native.nv))
    mass = pin.crba(native, data, q)
    return acc, cent, velocity_terms - cent, grv, pin.rnea(native, data, q, qd, qdd), mass


def test_mimic_joint_follows_its_master_as_pinocchio_mimic_joints_do():
    model = UrdfChainModel.from_urdf_string(MIXED_ARM)
    assert model.joint_names == ('turn', 'slide', 'wrist')
    assert model.mimic_joints == {'follower': ('wrist', -1.5, 0.2)}
    q, qd, qdd = _states(3, 15, 10)
    split = model.split(q, qd, qdd)
    for t in range(15):
        *parts, mass = _native_mimic_split(q[t], qd[t], qdd[t])
        for name, ours, native in zip(split._fields, split, parts):
            assert np.max(np.abs(ours[t] - native)) < 1e-9, name
        m = np.triu(mass) + np.triu(mass, 1).T
        assert np.allclose(model.mass_matrix(q[t]), m, atol=1e-12)
    assert np.max(np.abs(split.cor)) > 1e-3


def test_mixed_arm_with_locked_master_matches_mujoco():
    model = UrdfChainModel.from_urdf_string(MIXED_ARM, joint_names=['slide', 'turn'],
                                            locked_positions=[0.7])
    assert model.locked_joints == {'wrist': 0.7, 'follower': pytest.approx(-1.5 * 0.7 + 0.2)}
    assert model.uses_compiled_kernel
    reference = MujocoReference(MIXED_ARM)
    q, qd, qdd = _states(2, 20, 11)
    q[:, 0] *= 0.1                                              # slide: within +-0.3 m
    split = model.split(q, qd, qdd)
    definition = model.reference_split(q, qd, qdd)
    for a, b in zip(split, definition):
        assert np.max(np.abs(a - b)) < 1e-9
    for t in range(20):
        total, gravity, inertial = reference.evaluate(
            model.joint_names, q[t], qd[t], qdd[t], {'wrist': 0.7, 'follower': -0.85})
        assert np.max(np.abs(split.total[t] - total)) < 1e-9
        assert np.max(np.abs(split.grv[t] - gravity)) < 1e-9
        assert np.max(np.abs(split.acc[t] - inertial)) < 1e-9


def test_mixed_arm_without_mimic_matches_mujoco_on_all_joint_types():
    text = MIXED_ARM.replace('<mimic joint="wrist" multiplier="-1.5" offset="0.2"/>', '')
    model = UrdfChainModel.from_urdf_string(text, gravity=(0.5, -1.0, -9.7))
    assert model.joint_names == ('turn', 'slide', 'wrist', 'follower')
    assert model.uses_compiled_kernel
    reference = MujocoReference(text, gravity=(0.5, -1.0, -9.7))
    q, qd, qdd = _states(4, 20, 12)
    q[:, 1] *= 0.1
    split = model.split(q, qd, qdd)
    for t in range(20):
        total, gravity, inertial = reference.evaluate(model.joint_names, q[t], qd[t], qdd[t])
        assert np.max(np.abs(split.total[t] - total)) < 1e-9
        assert np.max(np.abs(split.grv[t] - gravity)) < 1e-9
        assert np.max(np.abs(split.acc[t] - inertial)) < 1e-9


# -- refusals -------------------------------------------------------------------------------

def _refusal(text=MIXED_ARM, **kwargs):
    with pytest.raises(RobotDescriptionError) as info:
        UrdfChainModel.from_urdf_string(text, **kwargs)
    message = str(info.value)
    assert '\n' not in message
    return message


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(RobotDescriptionError, match=r'cannot read URDF file .*nope\.urdf'):
        UrdfChainModel.from_urdf_file(str(tmp_path / 'nope.urdf'))


def test_malformed_xml_is_refused():
    assert 'malformed XML' in _refusal(MIXED_ARM[:400])
    assert 'not a URDF' in _refusal('<sdf version="1.7"/>')


def test_unknown_fixed_and_mimic_joint_names_are_refused():
    assert "joint 'elbow' is not a movable joint in the URDF" in _refusal(joint_names=['elbow'])
    assert "'bracket' is a fixed joint" in _refusal(joint_names=['turn', 'bracket'])
    assert "'follower' is a mimic joint of 'wrist'" in _refusal(joint_names=['follower'])
    assert 'repeats' in _refusal(joint_names=['turn', 'turn'])


def test_floating_planar_and_closed_chains_are_refused():
    floating = MIXED_ARM.replace('name="turn" type="revolute"', 'name="turn" type="floating"')
    assert "joint 'turn' is a floating joint" in _refusal(floating)
    planar = MIXED_ARM.replace('name="slide" type="prismatic"', 'name="slide" type="planar"')
    assert "joint 'slide' is a planar joint" in _refusal(planar)
    loop = MIXED_ARM.replace('</robot>', '<joint name="loop" type="revolute"><parent link="l4"/>'
                             '<child link="l2"/><axis xyz="0 0 1"/></joint></robot>')
    message = _refusal(loop)
    assert 'closed kinematic chain' in message and "'l2'" in message


def test_bad_locked_positions_and_gravity_are_refused():
    only = {'joint_names': ['turn', 'slide']}
    assert 'has 2 values but 1 joints are locked (wrist)' in _refusal(
        locked_positions=[0.1, 0.2], **only)
    assert "names 'turn', which is not a locked joint" in _refusal(
        locked_positions={'turn': 0.1}, **only)
    assert 'must be finite' in _refusal(locked_positions={'wrist': math.nan}, **only)
    assert 'gravity must be 3 numbers' in _refusal(gravity=[0.0, -9.81])
    assert 'gravity must be finite' in _refusal(gravity=[0.0, 0.0, math.inf])


def test_shapes_are_checked():
    model = UrdfChainModel.from_urdf_string(_text('ur5'))
    with pytest.raises(ValueError, match=r'\(\.\.\., 6\)'):
        model.split(np.zeros((3, 5)), np.zeros((3, 5)), np.zeros((3, 5)))
    with pytest.raises(ValueError, match='6 values'):
        model.split_one([0.0] * 5, [0.0] * 5, [0.0] * 5)
