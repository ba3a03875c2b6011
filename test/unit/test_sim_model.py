"""
The MuJoCo model from the URDF: mj_inverse against TOTAL, and masses, COMs, inertias.

The paper's arm is the URDF write_urdf generates (MuJoCo's own URDF parser reads it); its
torques are checked against the closed form (2.39)/(2.40), a URDF arm's against Pinocchio
(UrdfChainModel), and the simulated friction against the energy it takes out.
"""

import os

import mujoco
import numpy as np
import pytest

from twolink_dynamics.config_paths import config_dir, robot_file
from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import load_robot_params, RobotParams
from twolink_dynamics.model.torque_split import torque_split
from twolink_dynamics.model.urdf_model import UrdfChainModel
from twolink_dynamics.sim.mujoco_model import (build_model, inverse_dynamics, MIN_INERTIA,
                                               SimArm, SimOptions, urdf_robot)

PAPER_URDF = os.path.join(config_dir(), 'paper_arm.urdf')

PAPER_ROBOT = load_robot_params(robot_file())
ROBOTS = {
    'paper': PAPER_ROBOT,
    'paper+payload': RobotParams(payload_mass=0.2),
    'other+offset_payload': RobotParams(m1=2.5, m2=1.7, d1=0.6, a2=0.8, g=9.81,
                                        link1_axial_inertia=0.9, payload_mass=0.4,
                                        payload_offset_x=0.1, payload_offset_y=-0.05),
}


def samples(case, n=601):
    paper = PAPER_CASES[case]
    t = np.linspace(0.0, paper.duration, n)
    return bang_bang_profile(t, paper.start_positions, paper.goal_positions, paper.duration)


@pytest.mark.parametrize('robot', sorted(ROBOTS))
@pytest.mark.parametrize('case', sorted(PAPER_CASES))
def test_mj_inverse_equals_total_on_paper_cases(case, robot):
    params = ROBOTS[robot]
    motion = samples(case)
    mujoco_tau = inverse_dynamics(build_model(params), motion.q, motion.qd, motion.qdd)
    total = torque_split(params, motion.q, motion.qd, motion.qdd).total
    assert np.max(np.abs(mujoco_tau - total)) < 1e-9


@pytest.mark.parametrize('robot', sorted(ROBOTS))
def test_mj_inverse_equals_total_on_random_states(robot):
    params = ROBOTS[robot]
    rng = np.random.default_rng(5)
    q, qd, qdd = (rng.uniform(-4.0, 4.0, (500, 2)) for _ in range(3))
    mujoco_tau = inverse_dynamics(build_model(params), q, qd, qdd)
    assert np.max(np.abs(mujoco_tau - torque_split(params, q, qd, qdd).total)) < 1e-9


def body(model, name):
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def in_frame0(model, data, position):
    """Return a world position in the paper's frame 0 (the URDF's frame0 link)."""
    frame0 = body(model, 'frame0')
    return data.xmat[frame0].reshape(3, 3).T @ (position - data.xpos[frame0])


@pytest.mark.parametrize('robot', sorted(ROBOTS))
def test_generated_masses_coms_and_inertias(robot):
    p = ROBOTS[robot]
    model = build_model(p)
    link1, link2 = body(model, 'link1'), body(model, 'link2')
    assert model.body_mass[link1] == pytest.approx(p.m1, abs=1e-15)
    assert model.body_mass[link2] == pytest.approx(p.m2, abs=1e-15)
    np.testing.assert_allclose(model.body_ipos[link1], [0.0, 0.0, p.d1 / 2.0], atol=1e-15)
    np.testing.assert_allclose(model.body_ipos[link2], [p.a2 / 2.0, 0.0, 0.0], atol=1e-15)
    perp1 = p.i1 / 2.0 + p.m1 * p.d1 ** 2 / 12.0
    np.testing.assert_allclose(np.sort(model.body_inertia[link1]),
                               np.sort([perp1, perp1, p.i1]), rtol=1e-12)
    # The rod's 0 about its own axis becomes MIN_INERTIA (MuJoCo refuses 0).
    np.testing.assert_allclose(
        np.sort(model.body_inertia[link2]),
        np.sort([MIN_INERTIA, p.m2 * p.a2 ** 2 / 12.0, p.m2 * p.a2 ** 2 / 12.0]), rtol=1e-12)
    # Frames: joint 2 at (0, 0, d1) of frame 0, link 2 along x0 at q = 0, gravity +z0.
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rotation0 = data.xmat[body(model, 'frame0')].reshape(3, 3)
    np.testing.assert_allclose(rotation0.T @ model.opt.gravity, [0.0, 0.0, p.g], atol=1e-14)
    np.testing.assert_allclose(in_frame0(model, data, data.xpos[link2]), [0.0, 0.0, p.d1],
                               atol=1e-15)
    np.testing.assert_allclose(rotation0.T @ data.xmat[link2].reshape(3, 3),
                               [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-15)
    np.testing.assert_allclose(in_frame0(model, data, data.xipos[link2]),
                               [p.a2 / 2.0, 0.0, p.d1], atol=1e-15)
    data.qpos[:] = [0.0, -np.pi / 2]                     # link 2 hangs down (+z0)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(in_frame0(model, data, data.xipos[link2]),
                               [0.0, 0.0, p.d1 + p.a2 / 2.0], atol=1e-15)
    if p.payload_mass > 0.0:
        payload = body(model, 'payload')
        assert model.body_mass[payload] == p.payload_mass
        np.testing.assert_allclose(model.body_inertia[payload], [MIN_INERTIA] * 3)
        np.testing.assert_allclose(model.body_pos[payload],
                                   [p.a2 + p.payload_offset_x, p.payload_offset_y, 0.0])
    total = p.m1 + p.m2 + p.payload_mass
    assert model.body_subtreemass[link1] == pytest.approx(total, rel=1e-15)


def test_paper_arm_urdf_file_is_the_simulated_paper_arm():
    # config/paper_arm.urdf through UrdfChainModel (gravity g of the parameter file) builds the
    # arm the parameters build: the same torques, the closed form's, within 1e-9 N m.
    model = UrdfChainModel.from_urdf_file(PAPER_URDF, gravity=(0.0, 0.0, -PAPER_ROBOT.g))
    with open(PAPER_URDF, encoding='utf-8') as stream:
        robot = urdf_robot(stream.read(), model)
    assert robot.joint_names == ('joint1', 'joint2') and robot.payload_link == 'link2'
    from_file, from_params = build_model(robot), build_model(PAPER_ROBOT)
    np.testing.assert_array_equal(from_file.body_mass, from_params.body_mass)
    np.testing.assert_array_equal(from_file.body_inertia, from_params.body_inertia)
    rng = np.random.default_rng(11)
    q, qd, qdd = (rng.uniform(-4.0, 4.0, (300, 2)) for _ in range(3))
    total = torque_split(PAPER_ROBOT, q, qd, qdd).total
    assert np.max(np.abs(inverse_dynamics(from_file, q, qd, qdd) - total)) < 1e-9
    assert np.max(np.abs(inverse_dynamics(from_params, q, qd, qdd) - total)) < 1e-9


def test_sim_options_build_what_they_say():
    p = PAPER_ROBOT
    options = SimOptions(viscous_friction=(0.1, 0.2), coulomb_friction=(0.3, 0.4),
                         extra_payload_mass=0.2, extra_payload_offset=(0.05, 0.0),
                         mass_scale=1.5)
    model = build_model(p, options)
    np.testing.assert_allclose(model.dof_damping, [0.1, 0.2])
    np.testing.assert_allclose(model.dof_frictionloss, [0.3, 0.4])
    assert model.body_mass[body(model, 'link2')] == pytest.approx(1.5 * p.m2)
    extra = body(model, 'extra_payload')
    assert model.body_mass[extra] == 0.2
    np.testing.assert_allclose(model.body_pos[extra], [p.a2 + 0.05, 0.0, 0.0])
    # The known model plus the extra payload is what mj_inverse sees (no friction).
    plain = build_model(p, options._replace(viscous_friction=(0, 0), coulomb_friction=(0, 0)))
    q, qd, qdd = np.array([[0.3, -0.2]]), np.array([[0.5, 0.4]]), np.array([[1.0, -2.0]])
    scaled = RobotParams(m1=1.5 * p.m1, m2=1.5 * p.m2, d1=p.d1, a2=p.a2, g=p.g,
                         payload_mass=0.2, payload_offset_x=0.05)
    np.testing.assert_allclose(inverse_dynamics(plain, q, qd, qdd),
                               torque_split(scaled, q, qd, qdd).total, atol=1e-9)


@pytest.mark.parametrize('bad', [
    {'viscous_friction': (-1.0, 0.0)}, {'mass_scale': 0.0}, {'integrator': 'leapfrog'},
    {'extra_payload_mass': -0.1}, {'coulomb_friction': (0.1,)},
    {'viscous_friction': (0.1, float('nan'))}, {'armature': (0.1, 0.1, 0.1)},
    {'extra_payload_mass': 0.1, 'payload_link': 'no_such_link'},
    {'extra_payload_offset': (0.1,)}, {'friction_model': 'lugre'},
])
def test_bad_options_are_refused(bad):
    with pytest.raises(ValueError):
        build_model(PAPER_ROBOT, SimOptions(**bad))


def test_hanging_arm_stays_at_rest_and_time_is_exact():
    arm = SimArm(PAPER_ROBOT, q0=(0.2, -np.pi / 2))
    for _ in range(1000):
        arm.step((0.0, 0.0))
    q, qd = arm.state()
    np.testing.assert_allclose(q, [0.2, -np.pi / 2], atol=1e-12)
    assert arm.steps == 1000 and arm.time == 1.0
