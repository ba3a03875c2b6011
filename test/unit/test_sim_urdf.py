"""
The simulated arm of a URDF (MuJoCo's parser) against Pinocchio (UrdfChainModel).

UR5 and Panda from example-robot-data: mj_inverse of the simulated arm equals Pinocchio's
TOTAL; the unknown payload, the mass scale and the armature add what they say; the viscous
friction takes out exactly the energy it dissipates.
"""

import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from twolink_dynamics.model.urdf_model import RobotDescriptionError, UrdfChainModel
from twolink_dynamics.sim.mujoco_model import (build_model, inverse_dynamics, SimArm,
                                               SimOptions, urdf_robot)
from urdf_references import robot_path

UR5 = robot_path('ur_description/urdf/ur5_robot.urdf')
PANDA = robot_path('panda_description/urdf/panda.urdf')
PANDA_ARM = tuple(f'panda_joint{i}' for i in range(1, 8))


def text_of(path):
    with open(path, encoding='utf-8') as stream:
        return stream.read()


def states(n, count=200, seed=3):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-3.0, 3.0, (count, n)), rng.uniform(-2.0, 2.0, (count, n)),
            rng.uniform(-5.0, 5.0, (count, n)))


def with_point_mass(text, link, mass, xyz):
    """Return the URDF with a point mass on a fixed joint at ``xyz`` of ``link``."""
    root = ElementTree.fromstring(text)
    joint = ElementTree.SubElement(root, 'joint', name='test_payload_joint', type='fixed')
    ElementTree.SubElement(joint, 'parent', link=link)
    ElementTree.SubElement(joint, 'child', link='test_payload')
    ElementTree.SubElement(joint, 'origin', xyz=' '.join(map(repr, xyz)), rpy='0 0 0')
    inertial = ElementTree.SubElement(ElementTree.SubElement(root, 'link', name='test_payload'),
                                      'inertial')
    ElementTree.SubElement(inertial, 'mass', value=repr(mass))
    ElementTree.SubElement(inertial, 'inertia', ixx='0', iyy='0', izz='0', ixy='0', ixz='0',
                           iyz='0')
    return ElementTree.tostring(root, encoding='unicode')


@pytest.fixture(scope='module')
def ur5():
    text = text_of(UR5)
    return text, UrdfChainModel.from_urdf_string(text, source='ur5')


def test_ur5_simulated_torques_are_pinocchios(ur5):
    text, model = ur5
    mujoco_model = build_model(urdf_robot(text, model))
    q, qd, qdd = states(model.n)
    tau = inverse_dynamics(mujoco_model, q, qd, qdd, joint_names=model.joint_names)
    total = model.split(q, qd, qdd).total
    assert np.abs(total).max() > 10.0
    assert np.max(np.abs(tau - total)) < 1e-9


def test_panda_with_locked_fingers_is_welded_where_the_model_locks_them():
    text = text_of(PANDA)
    model = UrdfChainModel.from_urdf_string(
        text, PANDA_ARM, locked_positions={'panda_finger_joint1': 0.03})
    mujoco_model = build_model(urdf_robot(text, model))
    assert mujoco_model.nv == 7                 # the fingers have no dof left
    q, qd, qdd = states(model.n)
    tau = inverse_dynamics(mujoco_model, q, qd, qdd, joint_names=PANDA_ARM)
    assert np.max(np.abs(tau - model.split(q, qd, qdd).total)) < 1e-9


def test_unknown_payload_scale_and_armature_add_what_they_say(ur5):
    text, model = ur5
    robot = urdf_robot(text, model)
    q, qd, qdd = states(model.n, count=50)
    names = model.joint_names
    # The payload: the model of the URDF with that point mass (Pinocchio) is what MuJoCo sees.
    options = SimOptions(extra_payload_mass=1.5, payload_link='tool0',
                         extra_payload_offset=(0.01, -0.02, 0.05))
    heavier = UrdfChainModel.from_urdf_string(
        with_point_mass(text, 'tool0', 1.5, (0.01, -0.02, 0.05)))
    tau = inverse_dynamics(build_model(robot, options), q, qd, qdd, joint_names=names)
    assert np.max(np.abs(tau - heavier.split(q, qd, qdd).total)) < 1e-9
    assert np.max(np.abs(tau - model.split(q, qd, qdd).total)) > 1.0
    # Default link: the child of the last joint, at its origin.
    default = build_model(robot, SimOptions(extra_payload_mass=1.5))
    on_wrist = UrdfChainModel.from_urdf_string(
        with_point_mass(text, 'wrist_3_link', 1.5, (0.0, 0.0, 0.0)))
    tau = inverse_dynamics(default, q, qd, qdd, joint_names=names)
    assert np.max(np.abs(tau - on_wrist.split(q, qd, qdd).total)) < 1e-9
    # Every mass and inertia x 1.5: the torques (linear in them) x 1.5.
    scaled = build_model(robot, SimOptions(mass_scale=1.5))
    tau = inverse_dynamics(scaled, q, qd, qdd, joint_names=names)
    assert np.max(np.abs(tau - 1.5 * model.split(q, qd, qdd).total)) < 1e-9
    # Armature (rotor inertia): + armature * qdd per joint.
    armature = np.array([0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
    tau = inverse_dynamics(build_model(robot, SimOptions(armature=armature)), q, qd, qdd,
                           joint_names=names)
    assert np.max(np.abs(tau - model.split(q, qd, qdd).total - armature * qdd)) < 1e-9


@pytest.mark.parametrize('viscous', [0.0, 1.5])
def test_ur5_energy_falls_by_what_the_viscous_friction_dissipates(ur5, viscous):
    text, model = ur5
    arm = SimArm(model, SimOptions(viscous_friction=[viscous] * 6, timestep=5e-4),
                 q0=[0.3, -1.2, 1.0, -0.5, 0.8, 0.2], qd0=[0.5, -0.4, 0.6, 1.0, -1.0, 2.0],
                 urdf_text=text)
    energy, kinetic, power = [], [], []
    for k in range(2001):                                # 1 s, free swing under gravity
        if k:
            arm.step(np.zeros(6))
        energy.append(arm.energy())
        kinetic.append(arm.data.energy[1])
        power.append(viscous * np.sum(arm.state()[1] ** 2))
    dissipated = np.trapezoid(power, dx=arm.timestep)
    swing = np.ptp(kinetic)
    assert swing > 1.0                                   # kinetic <-> potential, in J
    assert energy[0] - energy[-1] == pytest.approx(dissipated, abs=1e-4 * swing)
    if viscous == 0.0:
        assert abs(energy[-1] - energy[0]) < 1e-5 * swing
    else:
        assert dissipated > 0.1 * swing


def test_state_is_in_joint_names_order(ur5):
    text, _ = ur5
    names = ('wrist_3_joint', 'elbow_joint', 'shoulder_pan_joint', 'shoulder_lift_joint',
             'wrist_1_joint', 'wrist_2_joint')
    model = UrdfChainModel.from_urdf_string(text, names)
    arm = SimArm(model, q0=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], urdf_text=text)
    assert arm.joint_names == names
    np.testing.assert_array_equal(arm.state()[0], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    # Torque on one joint moves that joint first.
    arm.step([0.0, 0.0, 0.0, 0.0, 0.0, 5.0])
    velocity = arm.state()[1]
    assert abs(velocity[5]) > 10 * abs(velocity[0])


MIMIC_ARM = """<robot name="mimic"><link name="base"/>
  <joint name="a" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit effort="1" velocity="1" lower="-1" upper="1"/></joint>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="b" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/>
    <origin xyz="0.3 0 0"/><limit effort="1" velocity="1" lower="-1" upper="1"/>
    <mimic joint="a" multiplier="2"/></joint>
  <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""


def test_bad_robots_and_options_are_refused_with_a_reason(ur5):
    text, model = ur5
    with pytest.raises(RobotDescriptionError, match='mimic joints'):
        urdf_robot(MIMIC_ARM)
    with pytest.raises(ValueError, match='payload_link'):
        SimArm(model, SimOptions(extra_payload_mass=1.0, payload_link='gripper'),
               urdf_text=text)
    with pytest.raises(ValueError, match='6'):
        SimArm(model, q0=[0.0, 0.0], urdf_text=text)
    with pytest.raises(ValueError, match='viscous_friction'):
        SimArm(model, SimOptions(viscous_friction=(0.1, 0.1)), urdf_text=text)
    with pytest.raises(ValueError, match='URDF text'):
        SimArm(model)
