"""Shared fixtures: an isolated ROS graph per test, and cleanup of every process started."""

import itertools
import os

import pytest

# Before any rclpy context exists: discovery stays on this machine.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

_DOMAINS = itertools.count(1 + (os.getpid() * 7) % 150)


@pytest.fixture
def domain_id():
    """Return a ROS_DOMAIN_ID no other test of this run uses (Fast DDS allows 0..232)."""
    return 1 + next(_DOMAINS) % 230


@pytest.fixture
def ros_graph(domain_id, tmp_path):
    """Yield a RosGraph on its own domain; all its processes and its context end afterwards."""
    from ros_graph import RosGraph
    graph = RosGraph(domain_id, str(tmp_path / 'logs'))
    try:
        yield graph
    finally:
        graph.close()


ROS_FOLDER = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'ros')


def pytest_collection_modifyitems(config, items):
    """Mark every test in test/ros/ as ``ros``; a ``ros`` test anywhere else is an error."""
    misplaced = []
    for item in items:
        in_ros_folder = str(item.path).startswith(ROS_FOLDER + os.sep)
        if in_ros_folder:
            item.add_marker(pytest.mark.ros)
        elif item.get_closest_marker('ros') is not None:
            misplaced.append(item.nodeid)
    if misplaced:
        raise pytest.UsageError('tests marked ros must live in test/ros/ (so that -m "not ros" '
                                f'and the folders agree): {", ".join(misplaced)}')


def pytest_terminal_summary(terminalreporter):
    """Say how many node processes the run started (each costs Python start-up and discovery)."""
    from twolink_dynamics.ros.processes import NodeProcess
    terminalreporter.write_line(f'node processes started: {NodeProcess.started}')
