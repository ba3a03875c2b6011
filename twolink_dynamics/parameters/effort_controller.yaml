# effort_controller's parameters, in generate_parameter_library's layout; `include` names the
# groups of groups.yaml it also takes. twolink_dynamics/parameter_schema.py reads it.
include: [error_log, executor]
effort_controller:
  joint_names:
    type: string_array
    default_value: [joint1, joint2]
    description: names of the joints, in the order of every joint array
    validation:
      unique<>: null
      not_empty<>: null
  kp:
    type: double_array
    description: 'proportional gains [N m/rad], one per joint; not given: 100 each'
    validation:
      lower_element_bounds<>: [0.0]
  kd:
    type: double_array
    description: 'derivative gains [N m s/rad], one per joint; not given: 10 each'
    validation:
      lower_element_bounds<>: [0.0]
  use_feedforward:
    type: bool
    default_value: true
    description: add feedforward_effort to the PD effort
  max_age:
    type: double
    default_value: 0.05
    description: >-
      a setpoint older than this [s] than the joint state, or a feedforward older than this than
      the setpoint, is stale: the arm is held
    validation:
      bounds<>: [1.0e-06, 3600.0]
  feedback_timeout:
    type: double
    default_value: 0.5
    description: >-
      no /joint_states for this long [s, wall clock]: report it and send one zero command
    validation:
      bounds<>: [0.0, 3600.0]
  command_topic:
    type: string
    default_value: effort_command
    description: topic of the effort command (sensor_msgs/JointState)
    validation:
      not_empty<>: null
  command_array_topic:
    type: string
    default_value: ''
    description: if set, also publish the command as std_msgs/Float64MultiArray in joint order here
  wait_for_inputs:
    type: bool
    default_value: false
    description: >-
      simulated arm in lockstep only: answer a joint state once its setpoint and feedforward are
      fresh (waiting at most input_wait_timeout)
  input_wait_timeout:
    type: double
    default_value: 0.25
    description: >-
      longest wait for fresh inputs [s, wall clock] before holding the arm; keep it below sim_arm
      lockstep_timeout
    validation:
      bounds<>: [0.001, 3600.0]
