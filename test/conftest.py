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
