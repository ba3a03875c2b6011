# trajectory_node's parameters, in generate_parameter_library's layout; `include` names the
# groups of groups.yaml it also takes. twolink_dynamics/parameter_schema.py reads it.
include: [executor]
trajectory_node:
  motion_service:
    type: bool
    default_value: false
    description: >-
      stay up and play a motion each time ~/start_motion (std_srvs/srv/Trigger) is called,
      with the motion parameters as they stand then (they can be set between motions); no
      motion starts by itself
  joint_names:
    type: string_array
    default_value: [joint1, joint2]
    description: names of the joints, in the order of every joint array
    validation:
      unique<>: null
      not_empty<>: null
  case:
    type: string
    default_value: ''
    description: >-
      paper case to run (fig05 ... fig36); explicit start_positions, goal_positions and
      duration override its values
  start_positions:
    type: double_array
    description: start position of each joint [rad or m]
  goal_positions:
    type: double_array
    description: goal position of each joint [rad or m]
  duration:
    type: double
    default_value: 0.0
    description: 'motion duration T [s]; 0: from a speed or the case'
    validation:
      bounds<>: [0.0, 1.0e6]
  average_speed:
    type: double
    default_value: 0.0
    description: 'average speed of the joint with the largest travel [rad/s]; 0: unused'
    validation:
      bounds<>: [0.0, 1000.0]
  peak_speed:
    type: double
    default_value: 0.0
    description: 'peak speed of the joint with the largest travel [rad/s]; 0: unused'
    validation:
      bounds<>: [0.0, 1000.0]
  excitation_file:
    type: string
    default_value: ''
    description: >-
      play this excitation (the YAML excitation_trajectory writes: a Fourier series per
      joint) instead of a bang-bang motion; its joint_names must be joint_names; excludes
      case, start_positions, goal_positions, duration and the speeds
  excitation_periods:
    type: int
    default_value: 1
    description: how many periods of the excitation to play
    validation:
      bounds<>: [1, 1000]
  rate:
    type: double
    default_value: 100.0
    description: publish rate [Hz]
    validation:
      bounds<>: [0.1, 10000.0]
  wait_for_feedforward:
    type: int
    default_value: 1
    description: >-
      start a motion once this many nodes each subscribe to joint_setpoints or
      joint_setpoint_trajectory and publish feedforward_topic (the feedforward chain:
      dynamics_node), with every subscription of their setpoint topic matched; other
      listeners (ros2 topic echo, a recorder) do not count. 0: do not wait for the chain
      (a graph without a dynamics node; see wait_for_subscribers)
    validation:
      bounds<>: [0, 1000]
  feedforward_topic:
    type: string
    default_value: feedforward_effort
    description: >-
      the topic a node of the feedforward chain publishes (dynamics_node's
      feedforward_effort; set it if that is remapped)
    validation:
      not_empty<>: null
  wait_for_subscribers:
    type: int
    default_value: 0
    description: >-
      also start only once joint_setpoints has this many matched subscriptions, whoever
      they are (e.g. 1 with wait_for_feedforward:=0 for a recorder alone)
    validation:
      bounds<>: [0, 1000]
  wait_for_trajectory_subscribers:
    type: int
    default_value: 0
    description: also start only once joint_setpoint_trajectory has this many matched subscriptions
    validation:
      bounds<>: [0, 1000]
  subscriber_timeout:
    type: double
    default_value: 30.0
    description: give up waiting for the feedforward chain and the subscribers after [s]
    validation:
      bounds<>: [0.0, 3600.0]
  hold_goal:
    type: bool
    default_value: false
    description: after the motion, keep publishing the goal at the rate instead of exiting
  motion_gap:
    type: double
    default_value: 0.6
    description: >-
      with motion_service: the first sample of a motion is stamped at least this long [s]
      after the last sample of the one before (more than dynamics_node's max_gap, 0.5 s, so
      that it starts a new stream)
    validation:
      bounds<>: [0.0, 3600.0]
  whole_trajectory_topic:
    type: string
    default_value: ''
    description: >-
      if set, also publish the whole motion once as one JointTrajectory here (every point
      with its time_from_start, stamp 0: start on receipt), e.g.
      /joint_trajectory_controller/joint_trajectory; the motion starts once it has a
      subscriber
