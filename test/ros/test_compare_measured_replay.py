"""The same measured bag replayed through dynamics_node agrees with compare_measured offline."""

from measured_bags import START_NS, write_joint_states_bag
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from test_compare_measured import ROBOT, smooth_motion

from twolink_dynamics.analysis.measured import accelerations, load_joint_states, model_residuals
from twolink_dynamics.config_paths import robot_file
from twolink_dynamics.model.torque_split import torque_split
from twolink_dynamics.ros.collector import Collector


@pytest.mark.ros
def test_dynamics_node_on_the_replayed_bag_agrees_with_the_offline_result(ros_graph,
                                                                          tmp_path):
    t, q, qd, qdd = smooth_motion(seconds=3.0)
    effort = torque_split(ROBOT, q, qd, qdd).total
    bag = str(tmp_path / 'arm')
    write_joint_states_bag(bag, t, q, qd, effort)
    data = load_joint_states(bag)
    offline = model_residuals(ROBOT, data, *accelerations(data, 'backward')).split.total

    dynamics = ros_graph.start('dynamics_node', '--params-file', robot_file(),
                               '-r', 'joint_setpoints:=/joint_states',
                               '-p', 'wait_for_subscribers:=1')
    collector = ros_graph.add(Collector, {'feedforward_effort': JointState})
    assert ros_graph.spin_until(lambda: collector.publishers_matched(['feedforward_effort']),
                                30.0), dynamics.output()
    player = ros_graph.start('bag_player', '-p', f'bag:={bag}', '-p', 'rate:=3.0',
                             '-p', 'wait_for_subscribers:=1')
    assert ros_graph.spin_until(lambda: collector.count('feedforward_effort') >= len(t), 60.0)
    assert player.wait(30) == 0, player.output()
    msgs = collector.messages['feedforward_effort']
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs]
    assert stamps == (START_NS + np.round(t * 1e9).astype(np.int64)).tolist()
    np.testing.assert_allclose([m.effort for m in msgs], offline, rtol=0, atol=1e-9)
