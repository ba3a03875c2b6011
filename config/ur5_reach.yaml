# A UR5 motion for the URDF worked example (README): run_case --robot-description UR5
# --motion config/ur5_reach.yaml. The /** section is the dynamics node's too.
/**:
  ros__parameters:
    joint_names: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
    start_positions: [0.0, -1.2, 1.0, -0.5, 0.3, 0.0]
    goal_positions: [1.0, -0.4, 1.8, 0.5, -0.6, 1.5]
    duration: 1.5
