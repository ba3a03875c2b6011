# dynamics_node's parameters, in generate_parameter_library's layout; `include` names the
# groups of groups.yaml it also takes. twolink_dynamics/parameter_schema.py reads it.
include: [robot_model, diagnostics, error_log, executor]
dynamics_node:
  input:
    type: string
    default_value: joint_states
    description: >-
      setpoint topic to compute: joint_states (joint_setpoints, acceleration by backward
      difference) or joint_trajectory (joint_setpoint_trajectory, its accelerations)
    validation:
      one_of<>: [[joint_states, joint_trajectory]]
  max_gap:
    type: double
    default_value: 0.5
    description: a stamp gap longer than this [s] starts a new stream
    validation:
      bounds<>: [1.0e-6, 1.0e6]
  effort_command_topic:
    type: string
    default_value: ''
    description: if set, also publish TOTAL as std_msgs/Float64MultiArray in joint order here
  trajectory_output_topic:
    type: string
    default_value: ''
    description: >-
      if set, also publish each sample as trajectory_msgs/JointTrajectory (one point:
      positions, velocities, accelerations, effort = TOTAL) here
  wait_for_subscribers:
    type: int
    default_value: 1
    description: >-
      subscribe to the setpoint input only once feedforward_effort (and the command and
      trajectory outputs, if set) has this many matched subscriptions
    validation:
      bounds<>: [0, 1000]
  wait_for_part_subscribers:
    type: int
    default_value: 0
    description: and once each of the four part topics has this many
    validation:
      bounds<>: [0, 1000]
  max_acceleration:
    type: double_array
    default_value: [.inf]
    description: >-
      reject a setpoint whose |acceleration| is over this [rad/s^2 or m/s^2]: one value for
      all joints or one per joint
    validation:
      lower_element_bounds<>: [0.0]
  effort_limits:
    type: double_array
    default_value: [.inf]
    description: >-
      reject a setpoint whose |TOTAL| is over this [N m or N]: one value for all joints or
      one per joint
    validation:
      lower_element_bounds<>: [0.0]
