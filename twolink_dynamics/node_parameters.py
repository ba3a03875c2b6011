"""The names of the parameters the package's nodes declare (no ROS import)."""

#: Parameters each node of the package declares (test_parameter_sources checks this list
#: against the nodes themselves). A key of a shared ``/**`` params file that is in none of
#: these is a typo or a leftover, and the nodes warn about it.
PACKAGE_PARAMETERS = {
    'trajectory_node': (
        'average_speed', 'case', 'duration', 'executor', 'goal_positions', 'hold_goal',
        'joint_names', 'motion_gap', 'motion_service', 'peak_speed', 'rate', 'start_positions',
        'subscriber_timeout', 'wait_for_subscribers', 'wait_for_trajectory_subscribers',
        'whole_trajectory_topic'),
    'dynamics_node': (
        'a2', 'allow_nonphysical_inertia', 'd1', 'diagnostics_period', 'effort_command_topic',
        'effort_limits', 'error_log_period', 'executor', 'g', 'gravity', 'input', 'joint_names',
        'link1_axial_inertia', 'locked_positions', 'm1', 'm2', 'max_acceleration', 'max_gap',
        'payload_mass', 'payload_offset_x', 'payload_offset_y', 'robot_description',
        'robot_description_file', 'robot_description_topic', 'trajectory_output_topic',
        'wait_for_part_subscribers', 'wait_for_subscribers'),
    'trajectory_annotator': (
        'a2', 'allow_nonphysical_inertia', 'd1', 'diagnostics_period', 'error_log_period',
        'executor', 'g', 'gravity', 'input_topic', 'joint_names', 'link1_axial_inertia',
        'locked_positions', 'm1', 'm2', 'max_effort_error', 'output_topic', 'payload_mass',
        'payload_offset_x', 'payload_offset_y', 'resample_period', 'robot_description',
        'robot_description_file', 'robot_description_topic'),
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
    'bag_player': (
        'bag', 'clock', 'executor', 'loop', 'rate', 'start_offset', 'subscriber_timeout',
        'topics', 'wait_for_subscribers'),
    'bag_recorder': (
        'discovery_period', 'executor', 'expected_samples', 'flush_period', 'output',
        'overwrite', 'storage', 'topics'),
}
#: Parameters rclpy declares on every node.
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')
#: Every name any of them declares.
ALL_PARAMETERS = frozenset(RCLPY_PARAMETERS).union(*PACKAGE_PARAMETERS.values())
