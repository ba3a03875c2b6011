"""
Offline studies on the MuJoCo arm, with the effort controller's own law.

Open loop (feedforward alone, exact model, no friction) and closed loop (PD with and without
feedforward, friction and an unknown 20 % payload), every paper case. The bounds are the
measured behaviour (README, "Simulated arm and closed loop").
"""

import math

import numpy as np
import pytest

from twolink_dynamics.config_paths import robot_file
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import load_robot_params
from twolink_dynamics.tools.closed_loop_study import (closed_loop, main, open_loop,
                                                      study_options)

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
