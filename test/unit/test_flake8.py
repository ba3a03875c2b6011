"""ament_flake8 over the package (and bench/ in the source tree), as colcon test runs it."""

import os

from ament_flake8.main import main_with_errors
import pytest

#: bench/ is not installed; colcon test runs in a build folder without it.
BENCH = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'bench')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    paths = ['setup.py', 'twolink_dynamics', 'test'] + (
        [os.path.normpath(BENCH)] if os.path.isdir(BENCH) else [])
    rc, errors = main_with_errors(argv=paths)
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
