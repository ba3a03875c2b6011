"""ament_pep257 over the package, as colcon test runs it on a Jazzy install."""

from ament_pep257.main import main
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=['setup.py', 'twolink_dynamics', 'test'])
    assert rc == 0, 'Found code style errors / warnings'
