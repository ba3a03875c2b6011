"""
Where the package's config/ folder is: the source tree, a colcon install or a pip prefix.

The ament index is not used, so this works in a plain virtual environment as well.
"""

import os
import sys

PACKAGE = 'twolink_dynamics'


def config_dir() -> str:
    """Return the folder holding paper_robot.yaml and cases/."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [
        os.path.join(os.path.dirname(here), 'config'),                     # source tree
        os.path.join(here, *[os.pardir] * 4, 'share', PACKAGE, 'config'),  # colcon install
        os.path.join(sys.prefix, 'share', PACKAGE, 'config'),               # pip install
    ]
    for candidate in candidates:
        if os.path.isfile(os.path.join(candidate, 'paper_robot.yaml')):
            return os.path.normpath(candidate)
    raise FileNotFoundError(f'{PACKAGE}: no config folder found in {candidates}')


def robot_file(name='paper_robot') -> str:
    return os.path.join(config_dir(), f'{name}.yaml')


def case_file(case: str) -> str:
    return os.path.join(config_dir(), 'cases', f'{case}.yaml')


def example_robot_data_dir():
    """Return example-robot-data's robots folder when it is installed (pip), else None."""
    import importlib.metadata
    try:
        distribution = importlib.metadata.distribution('example-robot-data')
    except importlib.metadata.PackageNotFoundError:
        return None
    return str(distribution.locate_file('cmeel.prefix/share/example-robot-data/robots'))
