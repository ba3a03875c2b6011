"""
The package is a valid ament_python package: colcon builds and tests it in a new workspace.

This is what a regular Jazzy install does with it (``colcon build``, ``colcon test``,
``ros2 run twolink_dynamics <node>`` runs ``lib/twolink_dynamics/<node>``).
"""

import os
import shutil
import subprocess
import sys

import pytest

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
ROOT = REPO_ROOT
PACKAGE_FILES = ['package.xml', 'setup.py', 'setup.cfg', 'pytest.ini', 'README.md',
                 'resource', 'twolink_dynamics', 'config', 'test']
EXECUTABLES = ['trajectory_node', 'dynamics_node', 'bag_recorder', 'bag_player', 'run_case',
               'bag_tools', 'make_reference_bags', 'compare_measured']


def colcon(workspace, *args):
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    result = subprocess.run([sys.executable, '-m', 'colcon', *args], cwd=workspace, env=env,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, f'colcon {args} failed:\n{result.stdout}\n{result.stderr}'
    return result.stdout


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    workspace = tmp_path_factory.mktemp('colcon_ws')
    source = workspace / 'src' / 'twolink_dynamics'
    source.mkdir(parents=True)
    for name in PACKAGE_FILES:
        src = os.path.join(ROOT, name)
        if os.path.isdir(src):
            # bench/ is not part of the package, nor are its tests (test_bench_*).
            shutil.copytree(src, source / name, ignore=shutil.ignore_patterns(
                '__pycache__', '*.pyc', 'test_bench_*.py'))
        else:
            shutil.copy2(src, source / name)
    colcon(workspace, 'build', '--base-paths', 'src', '--event-handlers', 'console_direct-')
    return workspace


def test_colcon_build_installs_nodes_config_and_index(workspace):
    prefix = workspace / 'install' / 'twolink_dynamics'
    for name in EXECUTABLES:
        assert os.access(prefix / 'lib' / 'twolink_dynamics' / name, os.X_OK), name
    share = prefix / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'twolink_dynamics').exists()
    assert (share / 'twolink_dynamics' / 'package.xml').exists()
    assert (share / 'twolink_dynamics' / 'config' / 'paper_robot.yaml').exists()
    assert len(list((share / 'twolink_dynamics' / 'config' / 'cases').glob('fig*.yaml'))) == 10


def test_installed_executable_runs_and_finds_its_config(workspace):
    prefix = workspace / 'install' / 'twolink_dynamics'
    site = next(prefix.glob('lib/python*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    found = subprocess.run(
        [sys.executable, '-c', 'from twolink_dynamics.config_paths import config_dir; '
         'print(config_dir())'], env=env, cwd=str(workspace), capture_output=True, text=True)
    assert found.returncode == 0, found.stderr
    assert os.path.samefile(found.stdout.strip(), prefix / 'share' / 'twolink_dynamics' /
                            'config')
    refused = subprocess.run(
        [str(prefix / 'lib' / 'twolink_dynamics' / 'dynamics_node'), '--ros-args',
         '-p', 'm2:=-1.0'], env=env, capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2, refused.stdout + refused.stderr
    assert "'m2'" in refused.stderr


def test_colcon_test_runs_the_package_tests(workspace):
    """
    ``colcon test`` runs the package's pytest suite in the build folder and reports it.

    One small unit file stands for the suite: the linters (test_flake8, test_pep257) and the
    rest already ran once in this run, from the source tree.
    """
    colcon(workspace, 'test', '--base-paths', 'src', '--event-handlers', 'console_direct-',
           '--pytest-args', '-m', 'not ros and not linter', '-k', 'test_start_gate')
    output = colcon(workspace, 'test-result', '--all', '--verbose')
    assert '0 errors, 0 failures' in output, output
    assert '12 tests' in output, output
