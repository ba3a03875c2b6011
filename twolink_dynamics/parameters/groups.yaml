# Parameter groups that several nodes declare, in generate_parameter_library's layout
# (name: type, default_value, description, validation). A node's file names the groups it
# takes under `include`. Described once here; twolink_dynamics/parameter_schema.py reads it.
robot_model:
  robot_description_file:
    type: string
    default_value: ''
    description: 'URDF file of the robot; empty: not used'
  robot_description:
    type: string
    default_value: ''
    description: 'URDF text of the robot (as robot_state_publisher takes it); empty: not used'
  robot_description_topic:
    type: string
    default_value: ''
    description: >-
      std_msgs/String topic with the URDF (reliable, transient local, e.g.
      /robot_description); empty: not used
  joint_names:
    type: string_array
    description: >-
      joints to compute, in the order of the outputs; default: joint1, joint2 for the paper
      arm, the URDF's movable non-mimic joints in tree order for a URDF
    validation:
      unique<>: null
      not_empty<>: null
  locked_positions:
    type: double_array
    description: >-
      URDF: positions of the movable joints not in joint_names, in tree order [rad or m];
      default: all 0
  gravity:
    type: double_array
    description: "URDF: gravity in the URDF's root frame [m/s^2]; default (0, 0, -9.81)"
    validation:
      fixed_size<>: [3]
  allow_nonphysical_inertia:
    type: bool
    default_value: false
    description: >-
      accept inertial parameters the inertia audit finds physically impossible (with a
      warning)
  m1:
    type: double
    default_value: 1.0
    description: 'paper arm: mass of link 1 [kg]'
    validation:
      bounds<>: [-1.0e9, 1.0e9]
  m2:
    type: double
    default_value: 1.0
    description: 'paper arm: mass of link 2 [kg]'
    validation:
      bounds<>: [-1.0e9, 1.0e9]
  d1:
    type: double
    default_value: 1.0
    description: 'paper arm: length of link 1 along the joint-1 axis [m]'
    validation:
      bounds<>: [-1.0e9, 1.0e9]
  a2:
    type: double
    default_value: 1.0
    description: 'paper arm: length of link 2 [m]'
    validation:
      bounds<>: [-1.0e9, 1.0e9]
  g:
    type: double
    default_value: 9.80665
    description: 'paper arm: gravitational acceleration along +z0 (z0 points down) [m/s^2]'
    validation:
      bounds<>: [-1.0e9, 1.0e9]
  link1_axial_inertia:
    type: double
    default_value: 0.0
    description: >-
      paper arm: moment of inertia of link 1 about the joint-1 axis [kg m^2]; 0 means
      m1 d1^2 / 3 as in the paper
    validation:
      bounds<>: [-1.0e9, 1.0e9]
  payload_mass:
    type: double
    default_value: 0.0
    description: 'paper arm: point mass at the tip of link 2 [kg]; 0: no payload'
    validation:
      bounds<>: [-1.0e9, 1.0e9]
  payload_offset_x:
    type: double
    default_value: 0.0
    description: 'paper arm: payload position along x2 from the tip of link 2 [m]'
    validation:
      bounds<>: [-1.0e9, 1.0e9]
  payload_offset_y:
    type: double
    default_value: 0.0
    description: 'paper arm: payload position along y2 from the tip of link 2 [m]'
    validation:
      bounds<>: [-1.0e9, 1.0e9]
diagnostics:
  diagnostics_period:
    type: double
    default_value: 1.0
    description: period of the /diagnostics report [s]
    validation:
      bounds<>: [0.01, 3600.0]
error_log:
  error_log_period:
    type: double
    default_value: 1.0
    description: at most one error line per reason and period [s]
    validation:
      bounds<>: [0.0, 3600.0]
executor:
  executor:
    type: string
    default_value: single_threaded
    description: executor to spin with
    validation:
      one_of<>: [[single_threaded, events]]
