"""A real node process refuses a value against its parameter description (parameters/*.yaml)."""

import pytest


@pytest.mark.ros
@pytest.mark.parametrize('module, args, named', [
    ('dynamics_node', ['-p', 'input:=joint_stats'], "'input' must be one of"),
    ('dynamics_node', ['-p', 'robot_description_file:=config/paper_arm.urdf',
                       '-p', 'gravity:=[0.0, 9.8]'], "'gravity' needs exactly 3 values"),
    ('dynamics_node', ['-p', 'effort_limits:=[-5.0]'], "'effort_limits' needs every value"),
    ('dynamics_node', ['-p', 'joint_names:=[joint1, joint1]'], "'joint_names' must hold"),
    ('dynamics_node', ['-p', 'executor:=multi_threaded'], "'executor' must be one of"),
    ('bag_player', [], "'bag' must not be empty"),
    ('bag_recorder', ['-p', 'output:=/nonexistent/never_created', '-p', 'storage:=sqlite3'],
     "'storage' must be one of ['mcap']"),
    ('trajectory_node', ['-p', 'feedforward_topic:=feed forward'],
     "'feedforward_topic' is not a topic name: 'feed forward'"),
    ('trajectory_node', ['-p', 'wait_for_feedforward:=-1'], 'wait_for_feedforward'),
])
def test_a_node_refuses_a_value_against_its_description(ros_graph, module, args, named):
    """A real node process exits 2 with one line naming the rule the value breaks."""
    ros_graph.assert_refuses(module, ['--ros-args', *args], named)
