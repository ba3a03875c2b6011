"""Inertial-parameter audit: pseudo-inertia PSD checks, the paper's J1/J2, check_model."""

import math

import numpy as np
import pytest
from twolink_dynamics.config_paths import robot_file
from twolink_dynamics.model.inertia_audit import (
    audit_matrices, audit_pseudo_inertia, audit_robot, cylinder_link1, lagrangian_torques,
    load_pseudo_inertia_file, paper_j1, paper_j2, pseudo_inertia, robot_bodies,
    torque_equivalence,
)
from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split
from twolink_dynamics.tools.check_model import main

PAPER_FILE = 'config/paper_pseudo_inertia.yaml'


def test_paper_j1_is_not_psd_and_says_why():
    audit = audit_pseudo_inertia(paper_j1(2.0, 0.5), 'J1')
    assert not audit.ok
    # Smallest eigenvalue of the printed J1: m1 (1/2 - sqrt(2)/2) for d1 = 1 (scaled here).
    j = paper_j1(1.0, 1.0)
    assert np.linalg.eigvalsh(j)[0] == pytest.approx(0.5 - math.sqrt(2) / 2)
    text = ' '.join(audit.findings)
    assert 'not positive semidefinite' in text
    assert 'triangle inequality' in text
    assert 'outside the body' in text and 'y axis' in text


def test_paper_j2_and_default_bodies_are_valid():
    assert audit_pseudo_inertia(paper_j2(1.5, 0.8)).ok
    result = audit_robot(RobotParams())
    assert result.ok and result.findings == []
    assert 'cylinder' in result.notes[0]
    j1, j2 = robot_bodies(RobotParams())
    np.testing.assert_allclose(j2, paper_j2())
    # Moment of inertia of link 1 about the joint-1 axis (y1): S_xx + S_zz = m1 d1^2 / 3.
    assert j1[0, 0] + j1[2, 2] == pytest.approx(1.0 / 3.0)
    assert j1[1, 3] == pytest.approx(0.5) and j1[3, 3] == 1.0


def test_impossible_parameters_are_reported_in_words():
    result = audit_robot({'m1': -1.0, 'm2': 1.0, 'd1': 1.0, 'a2': 1.0, 'g': 9.8,
                          'link1_axial_inertia': 0.0})
    assert not result.ok
    assert any('link 1' in f and 'mass' in f and '-1' in f for f in result.findings)
    result = audit_robot({'link1_axial_inertia': -0.2})
    assert not result.ok and any('cannot be negative' in f for f in result.findings)
    result = audit_robot({'m2': float('nan')})
    assert not result.ok and 'finite' in result.findings[0]


def test_centre_of_mass_outside_the_ellipsoid():
    # Second moments 0.1 kg m^2 in every direction but the COM 0.5 m off: m c^2 / S = 2.5.
    audit = audit_pseudo_inertia(pseudo_inertia(1.0, (0.5, 0.0, 0.0), np.eye(3) * 0.1), 'blob')
    assert not audit.ok
    assert any('m c^T S^-1 c = 2.5' in f for f in audit.findings)
    solid_box = pseudo_inertia(2.0, (0.1, 0.2, 0.3),
                               np.diag([0.01, 0.02, 0.03]) + 2.0 * np.outer((0.1, 0.2, 0.3),
                                                                            (0.1, 0.2, 0.3)))
    assert audit_pseudo_inertia(solid_box).ok
    assert not audit_pseudo_inertia(np.zeros((3, 3))).ok


@pytest.mark.parametrize('params', [
    RobotParams(),
    RobotParams(m1=2.0, m2=0.4, d1=0.7, a2=1.3, g=9.81, link1_axial_inertia=0.05),
])
def test_generic_lagrangian_of_valid_body_equals_closed_form(params):
    assert torque_equivalence(params) < 1e-12
    rng = np.random.default_rng(7)
    j1, j2 = robot_bodies(params)
    for _ in range(20):
        q, qd, qdd = rng.uniform(-3, 3, (3, 2))
        generic = lagrangian_torques(j1, j2, params.d1, params.a2, params.g, q, qd, qdd)
        split = torque_split(params, q, qd, qdd)
        np.testing.assert_allclose(generic['gravity'], split.grv, atol=1e-12)
        np.testing.assert_allclose(generic['velocity'], split.cent + split.cor, atol=1e-12)
        np.testing.assert_allclose(generic['inertial'], split.acc, atol=1e-12)


def test_printed_j1_same_torques_and_a_wrong_body_differs():
    params = RobotParams()
    assert torque_equivalence(params, j1=paper_j1()) < 1e-12
    # A body with another axial moment must give other torques (the check can fail).
    assert torque_equivalence(params, j1=cylinder_link1(1.0, 1.0, 0.5)) > 1e-3


def test_paper_file_holds_the_printed_matrices():
    named = dict(load_pseudo_inertia_file(PAPER_FILE))
    assert len(named) == 2
    j1, j2 = [m for name, m in sorted(named.items())]
    np.testing.assert_allclose(j1, paper_j1())
    np.testing.assert_allclose(j2, paper_j2())
    result = audit_matrices(sorted(named.items()))
    assert not result.ok and result.links[1].ok and not result.links[0].ok


def test_check_model_cli(tmp_path, capsys):
    assert main([robot_file()]) == 0
    out = capsys.readouterr().out
    assert 'result: VALID' in out and 'cylinder' in out and 'same torques' in out
    assert main(['--pseudo-inertia', PAPER_FILE]) == 1
    out = capsys.readouterr().out
    assert 'J1 (2.28) as printed' in out and 'not positive semidefinite' in out
    assert 'result: INVALID' in out
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    m1: 1.0\n    link1_axial_inertia: -1.0\n')
    assert main([str(bad)]) == 1
    assert 'cannot be negative' in capsys.readouterr().out
    assert main([str(tmp_path / 'missing.yaml')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'missing.yaml' in err
    (tmp_path / 'broken.yaml').write_text('links: {a: {matrix: [[1, 2], [3, 4]]}}\n')
    assert main(['--pseudo-inertia', str(tmp_path / 'broken.yaml')]) == 2
    assert '4x4' in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main([robot_file(), '--pseudo-inertia', PAPER_FILE])
    assert exc.value.code == 2


def test_check_model_audits_every_link_of_a_real_urdf(capsys):
    from urdf_references import robot_path
    assert main([robot_path('ur_description/urdf/ur5_robot.urdf')]) == 0
    out = capsys.readouterr().out
    assert "link 'ee_link': no mass, a frame" in out and 'result: VALID' in out


def test_check_model_names_the_impossible_link_of_a_urdf(tmp_path, capsys):
    urdf = tmp_path / 'bad.urdf'
    urdf.write_text(
        '<robot name="bad"><link name="base"/>'
        '<link name="arm"><inertial><mass value="1.0"/><origin xyz="0 0 0"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.5" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '</robot>')
    assert main([str(urdf)]) == 1
    out = capsys.readouterr().out
    assert "link 'arm'" in out and 'result: INVALID' in out
