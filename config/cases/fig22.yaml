# Paper run fig22 (JAERI-M 89-219, Figs. 22-25): theta1 -45 -> 45 deg,
# theta2 -45 -> 45 deg in T = 6 s (15 deg/s average, 30 deg/s peak).
# Angles in rad, as every parameter of the package is SI.
/**:
  ros__parameters:
    case: fig22
    start_positions: [-0.7853981633974483, -0.7853981633974483]  # [-45.0, -45.0] deg
    goal_positions: [0.7853981633974483, 0.7853981633974483]  # [45.0, 45.0] deg
    duration: 6.0  # [s]
