"""
Check the table of the paper's runs and its config files against the table of PAPER.md.

The table below is copied from PAPER.md (itself restating JAERI-M 89-219, section 3); the code
and the YAML files must say the same.
"""

import math
from pathlib import Path
import re

from numpy.testing import assert_allclose
import pytest
from twolink_dynamics.model.paper_cases import PAPER_CASES
import yaml

PAPER_TABLE = """
| case  | theta1 (deg) | theta2 (deg) | T (s) |
| fig05 | 0 fixed      | -90 -> 45    | 9     |
| fig10 | -45 -> 45    | -90 fixed    | 6     |
| fig13 | -45 -> 45    | -45 fixed    | 6     |
| fig16 | -45 -> 45    | 0 fixed      | 6     |
| fig19 | -45 -> 45    | 30 fixed     | 6     |
| fig22 | -45 -> 45    | -45 -> 45    | 6     |
| fig26 | -45 -> 45    | 45 -> -45    | 6     |
| fig28 | -10 -> 20    | 10 -> 40     | 2     |
| fig32 | -10 -> 20    | -40 -> -10   | 2     |
| fig36 | 5 -> 20      | -40 -> -25   | 1     |
"""
CASES_DIR = Path(__file__).resolve().parents[2] / 'config' / 'cases'
AVERAGE_SPEED_DEG = 15.0


def _parse_joint(cell):
    fixed = re.fullmatch(r'(-?\d+) fixed', cell)
    if fixed:
        return float(fixed.group(1)), float(fixed.group(1))
    moving = re.fullmatch(r'(-?\d+) -> (-?\d+)', cell)
    assert moving, f'cannot parse {cell!r}'
    return float(moving.group(1)), float(moving.group(2))


def _parse_table(text):
    rows = [[cell.strip() for cell in line.strip().strip('|').split('|')]
            for line in text.strip().splitlines()]
    assert rows[0] == ['case', 'theta1 (deg)', 'theta2 (deg)', 'T (s)']
    table = {}
    for name, joint1, joint2, duration in rows[1:]:
        (start1, goal1), (start2, goal2) = _parse_joint(joint1), _parse_joint(joint2)
        table[name] = ((start1, start2), (goal1, goal2), float(duration))
    return table


TABLE = _parse_table(PAPER_TABLE)


def test_table_parses_to_ten_runs():
    """The copied table has the ten runs, fig05 and fig36 as printed."""
    assert len(TABLE) == 10
    assert TABLE['fig05'] == ((0.0, -90.0), (0.0, 45.0), 9.0)
    assert TABLE['fig36'] == ((5.0, -40.0), (20.0, -25.0), 1.0)


def test_paper_cases_equal_the_table():
    """PAPER_CASES holds exactly the table's runs with its angles and durations."""
    assert sorted(PAPER_CASES) == sorted(TABLE)
    for name, (start, goal, duration) in TABLE.items():
        case = PAPER_CASES[name]
        assert case.name == name
        assert tuple(case.start_deg) == start
        assert tuple(case.goal_deg) == goal
        assert case.duration == duration
        assert_allclose(case.start_positions, [math.radians(v) for v in start], rtol=1e-15)
        assert_allclose(case.goal_positions, [math.radians(v) for v in goal], rtol=1e-15)


def test_figures_start_at_the_case_number():
    """Each case's figure range starts with the number in its name (fig05 -> '5-9')."""
    for name, case in PAPER_CASES.items():
        first, last = (int(v) for v in case.figures.split('-'))
        assert first == int(name[3:]) and last > first


def test_durations_follow_15_deg_per_s():
    """Each T equals the largest joint travel divided by the 15 deg/s average speed."""
    for name, (start, goal, duration) in TABLE.items():
        travel = max(abs(g - s) for s, g in zip(start, goal))
        assert travel / AVERAGE_SPEED_DEG == pytest.approx(duration, rel=1e-15), name


def test_moving_joint_has_the_largest_travel():
    """moving_joint is the joint with the largest travel, joint 1 on ties."""
    expected = {'fig05': 1}
    for name, case in PAPER_CASES.items():
        assert case.moving_joint == expected.get(name, 0), name


def test_cases_directory_holds_exactly_the_ten_files():
    """config/cases holds one <name>.yaml per run and nothing else."""
    assert sorted(p.name for p in CASES_DIR.iterdir()) == sorted(f'{n}.yaml' for n in TABLE)


@pytest.mark.parametrize('name', sorted(TABLE))
def test_case_file_equals_the_table(name):
    """The ROS params file of each run: case name, angles in rad, duration in s."""
    start, goal, duration = TABLE[name]
    with open(CASES_DIR / f'{name}.yaml', 'r', encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    assert list(document) == ['/**']
    params = document['/**']['ros__parameters']
    assert sorted(params) == ['case', 'duration', 'goal_positions', 'start_positions']
    assert params['case'] == name
    assert isinstance(params['duration'], float) and params['duration'] == duration
    for key, degrees in (('start_positions', start), ('goal_positions', goal)):
        values = params[key]
        assert len(values) == 2 and all(isinstance(v, float) for v in values)
        assert_allclose(values, [math.radians(v) for v in degrees], rtol=1e-15, atol=0)
