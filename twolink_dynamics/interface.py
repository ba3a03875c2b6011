"""
The package's ROS interface as data, without a ROS import: topic names, joint order, stamps.

Nodes, tools, the recorder and the figures take their topic names from here, so a renamed
topic changes in one place. Stamps are integer nanoseconds everywhere (no float rounding);
``stamp_to_ns`` reads any message stamp with ``sec`` and ``nanosec`` (rclpy or rosbags).
"""

from typing import Dict, List, Sequence, Tuple

from .model.torque_split import PARTS

#: Setpoints of trajectory_node: sensor_msgs/JointState (position, velocity).
SETPOINT_TOPIC = 'joint_setpoints'
#: The same setpoints as trajectory_msgs/JointTrajectory (one point, with accelerations).
SETPOINT_TRAJECTORY_TOPIC = 'joint_setpoint_trajectory'
#: TOTAL torque feedforward of dynamics_node: sensor_msgs/JointState effort [N m].
FEEDFORWARD_TOPIC = 'feedforward_effort'
#: Topic of each part of ``PARTS``; TOTAL is ``FEEDFORWARD_TOPIC`` itself.
PART_TOPICS: Dict[str, str] = {
    part: FEEDFORWARD_TOPIC if part == 'total' else f'{FEEDFORWARD_TOPIC}/{part}'
    for part in PARTS}
DIAGNOSTICS_TOPIC = '/diagnostics'
#: Measured (or simulated) joint states, as ros2_control's joint_state_broadcaster names them.
JOINT_STATES_TOPIC = '/joint_states'
#: effort_controller's command to the (simulated) arm.
EFFORT_COMMAND_TOPIC = 'effort_command'

NS_PER_S = 1_000_000_000


class JointOrderError(ValueError):
    """A message's joint names cannot be matched to the configured joints."""

    def __init__(self, reason: str, text: str):
        super().__init__(text)
        self.reason = reason


def joint_columns(names: Sequence[str], joint_names: Sequence[str]) -> List[int]:
    """
    Return the index in ``names`` of each of ``joint_names``; extra names are ignored.

    Raises JointOrderError with reason ``duplicate_name`` or ``missing_joint``.
    """
    index = {}
    for i, name in enumerate(names):
        if name in index:
            raise JointOrderError('duplicate_name',
                                  f'joint name {name!r} appears more than once')
        index[name] = i
    missing = [j for j in joint_names if j not in index]
    if missing:
        raise JointOrderError('missing_joint',
                              f'message lacks joint(s) {missing}; it names {list(names)}')
    return [index[j] for j in joint_names]


def stamp_to_ns(stamp) -> int:
    """Return a builtin_interfaces Time or Duration (rclpy or rosbags) as integer ns."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_sec_nanosec(ns: int) -> Tuple[int, int]:
    """Return integer nanoseconds as the (sec, nanosec) fields of a stamp."""
    return ns // NS_PER_S, ns % NS_PER_S
