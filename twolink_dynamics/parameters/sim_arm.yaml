# sim_arm's parameters, in generate_parameter_library's layout; `include` names the
# groups of groups.yaml it also takes. twolink_dynamics/parameter_schema.py reads it.
include: [robot_model, error_log, executor]
sim_arm:
  rate:
    type: double
    default_value: 1000.0
    description: simulation steps per simulated second [Hz]
    validation:
      bounds<>: [1.0, 100000.0]
  real_time_factor:
    type: double
    default_value: 1.0
    description: 'simulated seconds per wall second; 0: as fast as possible'
    validation:
      bounds<>: [0.0, 1000.0]
  initial_positions:
    type: double_array
    description: 'initial joint positions [rad or m], one per joint; not given: 0 each'
  initial_velocities:
    type: double_array
    description: 'initial joint velocities [rad/s or m/s], one per joint; not given: 0 each'
  viscous_friction:
    type: double_array
    description: >-
      viscous friction the model does not know [N m s/rad], one per joint; not given: 0 each
    validation:
      lower_element_bounds<>: [0.0]
  coulomb_friction:
    type: double_array
    description: 'Coulomb friction the model does not know [N m], one per joint; not given: 0 each'
    validation:
      lower_element_bounds<>: [0.0]
  armature:
    type: double_array
    description: 'rotor inertia the model does not know [kg m^2], one per joint; not given: 0 each'
    validation:
      lower_element_bounds<>: [0.0]
  extra_payload_mass:
    type: double
    default_value: 0.0
    description: point mass on payload_link that the model does not know [kg]
    validation:
      bounds<>: [0.0, 1000000.0]
  payload_link:
    type: string
    default_value: ''
    description: >-
      link carrying the extra payload; empty: the child link of the last joint (paper arm: link 2,
      at its tip)
  extra_payload_offset:
    type: double_array
    description: >-
      the payload's offset in payload_link's frame, 2 or 3 values [m] (paper arm: from the tip
      along x2, y2); default 0
  mass_scale:
    type: double
    default_value: 1.0
    description: scale of the masses and inertias of the links that the model does not know
    validation:
      bounds<>: [1.0e-06, 1000000.0]
  position_noise:
    type: double
    default_value: 0.0
    description: std. dev. of the measured position [rad]
    validation:
      bounds<>: [0.0, 10.0]
  velocity_noise:
    type: double
    default_value: 0.0
    description: std. dev. of the measured velocity [rad/s]
    validation:
      bounds<>: [0.0, 100.0]
  noise_seed:
    type: int
    default_value: 0
    description: seed of the measurement noise
    validation:
      bounds<>: [0, 2147483647]
  integrator:
    type: string
    default_value: RK4
    description: MuJoCo integrator
    validation:
      one_of<>: [[RK4, implicitfast, Euler]]
  command_type:
    type: string
    default_value: joint_state
    description: >-
      effort command message: joint_state (sensor_msgs/JointState, by name) or float64_multi_array
      (std_msgs/Float64MultiArray, in joint order)
    validation:
      one_of<>: [[joint_state, float64_multi_array]]
  command_topic:
    type: string
    default_value: effort_command
    description: topic of the effort command
    validation:
      not_empty<>: null
  command_timeout:
    type: double
    default_value: 0.5
    description: >-
      apply zero effort when the newest command is older than this [s of simulated time]; 0: never
    validation:
      bounds<>: [0.0, 3600.0]
  wait_for_command:
    type: bool
    default_value: true
    description: >-
      hold simulated time at 0 until the first effort command arrives (the state at t = 0 is
      published meanwhile)
  lockstep:
    type: bool
    default_value: true
    description: >-
      step only once a command answers the newest state (a JointState command stamped at or after
      it, or any Float64MultiArray)
  lockstep_timeout:
    type: double
    default_value: 0.5
    description: >-
      in lockstep, step anyway when no command answered for this long [s, wall clock]; 0: wait
      forever
    validation:
      bounds<>: [0.0, 3600.0]
