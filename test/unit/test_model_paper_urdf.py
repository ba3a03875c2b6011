"""The paper's arm as a URDF (write_urdf), the DynamicsModel interface and the URDF audit."""

import os

import numpy as np
import pytest

from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.dynamics_model import PaperArmModel
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import load_robot_params, RobotParams
from twolink_dynamics.model.torque_split import torque_split, torque_split_one
from twolink_dynamics.model.urdf_audit import audit_urdf
from twolink_dynamics.model.urdf_model import UrdfChainModel
from twolink_dynamics.tools.write_urdf import main as write_urdf_main, paper_arm_urdf
from urdf_references import robot_path

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
CONFIG = os.path.join(REPO_ROOT, 'config')
PAPER_URDF = os.path.join(CONFIG, 'paper_arm.urdf')
PAPER_YAML = os.path.join(CONFIG, 'paper_robot.yaml')
VARIANT = RobotParams(m1=2.0, m2=1.5, d1=0.7, a2=1.3, g=9.80665, link1_axial_inertia=0.3,
                      payload_mass=0.8, payload_offset_x=0.1, payload_offset_y=-0.2)


def test_committed_urdf_is_what_write_urdf_writes(tmp_path):
    out = tmp_path / 'paper_arm.urdf'
    assert write_urdf_main([PAPER_YAML, '-o', str(out)]) == 0
    with open(PAPER_URDF, 'rb') as committed:
        assert out.read_bytes() == committed.read()


def test_write_urdf_refuses_a_bad_file(tmp_path, capsys):
    assert write_urdf_main([str(tmp_path / 'missing.yaml')]) == 2
    assert 'robot parameter file' in (err := capsys.readouterr().err) and 'cannot be read' in err


def _paper_motion(case, rate=200.0):
    t = np.arange(0.0, case.duration + 0.5 / rate, 1.0 / rate)
    return bang_bang_profile(t, case.start_positions, case.goal_positions, case.duration)


@pytest.mark.parametrize('params', [None, VARIANT], ids=['paper_robot_yaml', 'payload'])
def test_urdf_model_reproduces_the_closed_form_on_all_ten_runs(params):
    if params is None:
        params = load_robot_params(PAPER_YAML)
        model = UrdfChainModel.from_urdf_file(PAPER_URDF, gravity=(0.0, 0.0, -params.g))
    else:
        model = UrdfChainModel.from_urdf_string(paper_arm_urdf(params),
                                                gravity=(0.0, 0.0, -params.g))
    assert model.joint_names == ('joint1', 'joint2') and model.uses_compiled_kernel
    for case in PAPER_CASES.values():
        motion = _paper_motion(case)
        ours = model.split(motion.q, motion.qd, motion.qdd)
        closed = torque_split(params, motion.q, motion.qd, motion.qdd)
        for name, a, b in zip(ours._fields, ours, closed):
            assert np.max(np.abs(a - b)) < 1e-12, (case.name, name)
        k = len(motion.q) // 3
        one = model.split_one(motion.q[k], motion.qd[k], motion.qdd[k])
        assert np.allclose(one, torque_split_one(params, motion.q[k], motion.qd[k],
                                                 motion.qdd[k]), rtol=0.0, atol=1e-12)


def test_gravity_direction_is_in_the_urdf_geometry():
    """Without a gravity parameter the URDF's -z (9.81 m/s^2) is the paper's +z0."""
    model = UrdfChainModel.from_urdf_file(PAPER_URDF)
    params = RobotParams(g=9.81)
    rng = np.random.default_rng(1)
    q, qd, qdd = (rng.uniform(-3.0, 3.0, (200, 2)) for _ in range(3))
    for a, b in zip(model.split(q, qd, qdd), torque_split(params, q, qd, qdd)):
        assert np.max(np.abs(a - b)) < 1e-12


def test_the_rods_axial_inertia_would_change_the_torques():
    """Link 2 spins about its own axis at qd1 sin(q2), so its URDF ixx must be exactly 0."""
    params = RobotParams()
    text = paper_arm_urdf(params)
    assert text.count('ixx="0.0"') == 1
    stiff = UrdfChainModel.from_urdf_string(text.replace('ixx="0.0"', 'ixx="0.001"'),
                                            gravity=(0.0, 0.0, -params.g))
    q, qd, qdd = np.array([[0.3, 0.7]]), np.array([[1.0, 0.5]]), np.array([[0.4, -0.2]])
    difference = stiff.split(q, qd, qdd).total - torque_split(params, q, qd, qdd).total
    assert np.max(np.abs(difference)) > 1e-4


def test_paper_arm_model_is_bit_identical_to_the_closed_form():
    params = VARIANT
    model = PaperArmModel(params)
    rng = np.random.default_rng(2)
    q, qd, qdd = (rng.uniform(-3.0, 3.0, (5, 7, 2)) for _ in range(3))
    for a, b in zip(model.split(q, qd, qdd), torque_split(params, q, qd, qdd)):
        assert np.array_equal(a, b)
    assert model.split_one([0.1, 0.2], [0.3, 0.4], [0.5, 0.6]) == torque_split_one(
        params, [0.1, 0.2], [0.3, 0.4], [0.5, 0.6])
    assert model.n == 2 and model.joint_names == ('joint1', 'joint2')
    assert model.effort_limits == (float('inf'),) * 2
    assert 'payload 0.8 kg' in model.describe()
    with pytest.raises(ValueError, match='two different joint names'):
        PaperArmModel(params, ('a', 'a'))


# -- audit ------------------------------------------------------------------------------------

def test_real_urdfs_pass_the_audit_and_frames_are_frames():
    result = audit_urdf(robot_path('ur_description/urdf/ur5_robot.urdf'))
    assert result.ok and not result.findings
    for frame in ('ee_link', 'base', 'tool0', 'world'):
        assert f"link '{frame}': no mass, a frame" in result.notes
    assert len(result.links) == 7
    assert audit_urdf(robot_path('panda_description/urdf/panda.urdf')).ok
    assert audit_urdf(PAPER_URDF).ok
    assert audit_urdf(paper_arm_urdf(VARIANT)).ok


def test_audit_names_the_offending_link():
    text = paper_arm_urdf(RobotParams())
    heavy_axis = text.replace('izz="0.3333333333333333"', 'izz="0.6"')    # 0.6 > 0.25 + 0.25
    result = audit_urdf(heavy_axis)
    assert not result.ok
    assert any("link 'link1'" in f and 'triangle inequality' in f for f in result.findings)
    negative = text.replace('<mass value="1.0"/>\n      <inertia ixx="0.0"',
                            '<mass value="-1.0"/>\n      <inertia ixx="0.0"')
    result = audit_urdf(negative)
    assert not result.ok and any("link 'link2'" in f and 'mass' in f for f in result.findings)
    assert all("'link1'" not in f for f in result.findings)


def test_audit_reports_an_unreadable_description(tmp_path):
    result = audit_urdf(str(tmp_path / 'missing.urdf'))
    assert not result.ok and 'cannot read URDF file' in result.findings[0]
    assert not audit_urdf('<robot name="x"><link name="a"></robot>').ok
