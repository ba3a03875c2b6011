"""The names of the parameters the package's nodes declare (no ROS import)."""

from .parameter_schema import described_nodes, node_schema

#: The nodes that still declare their parameters in code, and those parameters.
_NOT_YET_DESCRIBED = {
    'effort_controller': (
        'command_array_topic', 'command_topic', 'error_log_period', 'executor',
        'feedback_timeout', 'input_wait_timeout', 'joint_names', 'kd', 'kp', 'max_age',
        'use_feedforward', 'wait_for_inputs'),
    'sim_arm': (
        'a2', 'allow_nonphysical_inertia', 'armature', 'command_timeout', 'command_topic',
        'command_type', 'coulomb_friction', 'd1', 'error_log_period', 'executor',
        'extra_payload_mass', 'extra_payload_offset', 'g', 'gravity', 'initial_positions',
        'initial_velocities', 'integrator', 'joint_names', 'link1_axial_inertia',
        'locked_positions', 'lockstep', 'lockstep_timeout', 'm1', 'm2', 'mass_scale',
        'noise_seed', 'payload_link', 'payload_mass', 'payload_offset_x', 'payload_offset_y',
        'position_noise', 'rate', 'real_time_factor', 'robot_description',
        'robot_description_file', 'robot_description_topic', 'velocity_noise',
        'viscous_friction', 'wait_for_command'),
    'bag_recorder': (
        'discovery_period', 'executor', 'expected_samples', 'flush_period', 'output',
        'overwrite', 'storage', 'topics'),
}
#: Parameters each node of the package declares (test_parameter_sources checks this list
#: against the nodes themselves). A key of a shared ``/**`` params file that is in none of
#: these is a typo or a leftover, and the nodes warn about it.
PACKAGE_PARAMETERS = {
    **{node: tuple(sorted(node_schema(node))) for node in described_nodes()},
    **_NOT_YET_DESCRIBED}
#: Parameters rclpy declares on every node.
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')
#: Every name any of them declares.
ALL_PARAMETERS = frozenset(RCLPY_PARAMETERS).union(*PACKAGE_PARAMETERS.values())
