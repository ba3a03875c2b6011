# Paper run fig05 (JAERI-M 89-219, Figs. 5-9): theta1 0 -> 0 deg,
# theta2 -90 -> 45 deg in T = 9 s (15 deg/s average, 30 deg/s peak).
# Angles in rad, as every parameter of the package is SI.
/**:
  ros__parameters:
    case: fig05
    start_positions: [0.0, -1.5707963267948966]  # [0.0, -90.0] deg
    goal_positions: [0.0, 0.7853981633974483]  # [0.0, 45.0] deg
    duration: 9.0  # [s]
