# A planned UR5 JointTrajectory (ros2 topic echo --once format) for annotate_trajectory (README).
joint_names: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
points:
- positions: [0.0, -1.2, 1.0, -0.5, 0.3, 0.0]
  velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  time_from_start: {sec: 0, nanosec: 0}
- positions: [1.0, -0.4, 1.8, 0.5, -0.6, 1.5]
  velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  time_from_start: {sec: 2, nanosec: 0}
