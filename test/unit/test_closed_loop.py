"""
Offline studies on the MuJoCo arm, with the effort controller's own law.

Open loop (feedforward alone, exact model, no friction) and closed loop (PD with and without
feedforward, friction and an unknown 20 % payload), every paper case. The bounds are the
measured behaviour (README, "Simulated arm and closed loop"). The 6-joint UR5 of
docs/closed_loop_ur5.md: the feedforward of its URDF model against PD alone, and the table in
that file is what its command makes.
"""

import math
import os
import shlex

import numpy as np
import pytest

from twolink_dynamics.config_paths import robot_file
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import load_robot_params
from twolink_dynamics.sim.closed_loop import (closed_loop, open_loop, study_options,
                                              urdf_study, urdf_table)
from twolink_dynamics.tools.closed_loop_study import main, parse_args
from urdf_references import ROBOTS_DIR

UR5_PATH = os.path.join(ROBOTS_DIR, 'ur_description/urdf/ur5_robot.urdf')

ROBOT = load_robot_params(robot_file())
ONE_DEGREE = math.radians(1.0)
#: Cases where link 2 spends the motion above the horizontal (or ends there): gravity makes
#: it unstable, and the small first-order error of holding the torque over each 1 ms step
#: grows exponentially. Joint 2's open-loop error there exceeds a degree.
UNSTABLE_OPEN_LOOP = ('fig05', 'fig19', 'fig22', 'fig26')


@pytest.fixture(scope='module')
def open_loop_results():
    return {case: open_loop(case, ROBOT) for case in PAPER_CASES}


@pytest.fixture(scope='module')
def closed_loop_results():
    options = study_options(ROBOT)
    return {case: (closed_loop(case, ROBOT, options, use_feedforward=False),
                   closed_loop(case, ROBOT, options, use_feedforward=True))
            for case in PAPER_CASES}


@pytest.mark.parametrize('case', sorted(PAPER_CASES))
def test_open_loop_follows_the_case(case, open_loop_results):
    result = open_loop_results[case]
    # Joint 1 has no gravity: one step of the left-limit acceleration at T/2 leaves about
    # 2 a dt (T/2), 0.06 deg on the 90-degree runs.
    assert result.peak[0] < ONE_DEGREE
    if case in UNSTABLE_OPEN_LOOP:
        assert result.peak[1] > ONE_DEGREE
    else:
        assert result.peak[1] < 0.5 * ONE_DEGREE
        assert result.final[1] < 0.5 * ONE_DEGREE


@pytest.mark.parametrize('case', ['fig22', 'fig26'])
def test_unstable_cases_shrink_with_the_step(case, open_loop_results):
    # The growth comes from the discretisation, amplified: a 4x smaller step, ~4x less.
    fine = open_loop(case, ROBOT, timestep=2.5e-4)
    assert fine.peak[1] < 0.35 * open_loop_results[case].peak[1]


@pytest.mark.parametrize('case', sorted(PAPER_CASES))
def test_feedforward_reduces_the_closed_loop_error(case, closed_loop_results):
    pd, ff = closed_loop_results[case]
    # Joint 2 carries gravity except when it hangs straight down (fig10: no error at all).
    if case == 'fig10':
        assert pd.rms[1] < 1e-9 and ff.rms[1] < 1e-9
    else:
        assert pd.rms[1] / ff.rms[1] > 3.0
        assert pd.peak[1] / ff.peak[1] > 3.0
        both = math.sqrt((pd.rms ** 2).sum() / (ff.rms ** 2).sum())
        assert both > 3.0
    # Joint 1 is dominated by the friction the model does not know; the feedforward only
    # removes the small inertial and Coriolis part (factor 1.1 to 3.6).
    if PAPER_CASES[case].start_deg[0] != PAPER_CASES[case].goal_deg[0]:
        assert ff.rms[0] < pd.rms[0]
    # PD + feedforward stays within 1.5 degrees everywhere.
    assert np.all(ff.peak < 1.5 * ONE_DEGREE)


def test_study_prints_markdown_tables(capsys):
    assert main(['fig36']) == 0
    out = capsys.readouterr().out
    assert '| fig36 |' in out and 'RMS reduction factor' in out


# The 6-joint arm of docs/closed_loop_ur5.md -------------------------------------------------
REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
TABLE = os.path.join(REPO_ROOT, 'docs',
                     'closed_loop_ur5.md')


def table_command():
    """Return the arguments of the command on top of the table file, with $ROBOTS resolved."""
    with open(TABLE, encoding='utf-8') as stream:
        text = stream.read()
    line = next(x for x in text.splitlines()
                if x.startswith('python -m twolink_dynamics.tools.closed_loop_study'))
    words = shlex.split(line.replace('$ROBOTS', ROBOTS_DIR))[3:]
    rows = {x.split('|')[1].strip(): [float(v) for v in x.split('|')[2:6]]
            for x in text.splitlines() if x.startswith('| ') and '_joint' in x}
    return words, rows


@pytest.fixture(scope='module')
def ur5_study():
    words, rows = table_command()
    args = parse_args([w for w in words if w != '--write-table' and not w.endswith('.md')])
    study = urdf_study(args.robot_description, args.joints, args.start, args.goal,
                       args.duration, args.kp, args.kd, args.viscous, args.coulomb,
                       args.payload_mass, args.payload_link, args.payload_offset)
    return study, urdf_table(study)[1], rows


def test_ur5_feedforward_reduces_the_error_of_the_joints_that_carry_the_load(ur5_study):
    study, (pd, ff), _ = ur5_study
    names = study.model.joint_names
    factor = dict(zip(names, pd.rms / ff.rms))
    # Shoulder lift and elbow carry gravity and the unknown 1 kg: the model knows the arm.
    assert factor['shoulder_lift_joint'] > 5.0 and factor['elbow_joint'] > 3.0
    assert factor['shoulder_pan_joint'] > 1.5
    # The wrists see little but their own friction, which neither controller knows.
    assert np.all(ff.rms <= 1.01 * pd.rms)
    assert np.all(ff.peak < math.radians(3.5))


def test_the_ur5_table_in_docs_is_what_the_command_makes(ur5_study):
    study, (pd, ff), rows = ur5_study
    assert list(rows) == list(study.model.joint_names)
    for j, name in enumerate(study.model.joint_names):
        measured = np.degrees([pd.rms[j], ff.rms[j], pd.peak[j], ff.peak[j]])
        np.testing.assert_allclose(rows[name], measured, atol=1e-4 + 1e-9)


def test_urdf_study_writes_the_table_and_refuses_bad_input(tmp_path, capsys):
    out = str(tmp_path / 'table.md')
    ur5 = os.path.join(ROBOTS_DIR, 'ur_description/urdf/ur5_robot.urdf')
    assert main(['--robot-description', ur5, '--duration', '0.3', '--write-table', out]) == 0
    with open(out, encoding='utf-8') as stream:
        text = stream.read()
    assert 'closed_loop_study --robot-description "$ROBOTS/ur_description/urdf/' in text
    assert '| wrist_3_joint |' in text and 'w = 20 rad/s' in text
    capsys.readouterr()
    for bad, why in ((['--kp', '1', '2'], 'kp needs 6'),
                     (['--payload-link', 'gripper'], "payload_link 'gripper'"),
                     (['--joints', 'elbow', 'wrist'], "joint 'elbow'")):
        assert main(['--robot-description', ur5, *bad]) == 2
        assert why in capsys.readouterr().err


def test_an_excitation_is_refused_where_it_cannot_play(tmp_path, capsys):
    """--excitation plays through the graph from the excitation's start, on a URDF arm."""
    missing = str(tmp_path / 'missing.yaml')
    for words in (['--excitation', missing, '--ros', 'fig22'],
                  ['--robot-description', UR5_PATH, '--excitation', missing],
                  ['--robot-description', UR5_PATH, '--excitation', missing, '--ros', 'motion',
                   '--start', '0', '0', '0', '0', '0', '0'],
                  ['--robot-description', UR5_PATH, '--excitation', missing, '--ros', 'motion',
                   '--excitation-periods', '0']):
        with pytest.raises(SystemExit) as exit_info:
            parse_args(words)
        assert exit_info.value.code == 2
        assert '--excitation' in capsys.readouterr().err
    broken = tmp_path / 'broken.yaml'
    broken.write_text('joint_names: [a]\nperiod: 1.0\nq0: [0.0]\na: [[0.0, 0.0]]\n'
                      'b: [[0.0, 0.0]]\n')
    for path in (missing, str(broken)):
        assert main(['--robot-description', UR5_PATH, '--excitation', path, '--ros',
                     'motion']) == 2
        err = capsys.readouterr().err
        assert err.startswith('closed_loop_study: ') and err.count('\n') == 1, err
