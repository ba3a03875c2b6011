"""bag_recorder names the robot of every bag it opens (custom_data twolink_dynamics.robot)."""

import hashlib

import pytest
from twolink_dynamics.bag import BagReader
from twolink_dynamics.plots.robot_identity import bag_robot, same_robot
from urdf_references import robot_path

UR5 = robot_path('ur_description/urdf/ur5_robot.urdf')


@pytest.mark.ros
def test_recorder_names_each_bags_robot(ros_graph, tmp_path):
    """bag_recorder hashes the URDF it is given; the next bag (a split) names its own robot."""
    from test_bag_pipeline import start_recorder
    from test_main_job import Services
    first_bag, next_bag = str(tmp_path / 'ur5'), str(tmp_path / 'paper')
    process, _ = start_recorder(ros_graph, first_bag, '-p', f'robot_description_file:={UR5}',
                                '-p', 'gravity:=[0.0, 0.0, -9.80665]')
    services = Services(ros_graph, 'bag_recorder', 'split_bag')
    assert ros_graph.spin_until(services.ready, 30.0), process.output()
    ok, why = services.set_parameters(output=next_bag, robot_description_file=None,
                                      gravity=None, m2=2.0)
    assert ok, why
    ok, message = services.call()
    assert ok, message
    process.send_signal(2)
    assert process.wait(30) == 0, process.output()
    robots = []
    for bag in (first_bag, next_bag):
        with BagReader(bag) as reader:
            robots.append(bag_robot(reader.custom_data))
    with open(UR5, 'rb') as stream:
        digest = hashlib.sha256(stream.read()).hexdigest()
    assert robots[0].record == {'model': 'urdf', 'sha256': digest, 'name': 'ur5',
                                'robot_description_file': UR5,
                                'gravity': [0.0, 0.0, -9.80665]}
    assert robots[1].model == 'paper_arm' and robots[1].record['parameters']['m2'] == 2.0
    assert robots[1].record['parameters']['m1'] == 1.0           # the default
    assert not same_robot(*robots)
