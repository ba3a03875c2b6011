# Paper run fig10 (JAERI-M 89-219, Figs. 10-12): theta1 -45 -> 45 deg,
# theta2 -90 -> -90 deg in T = 6 s (15 deg/s average, 30 deg/s peak).
# Angles in rad, as every parameter of the package is SI.
/**:
  ros__parameters:
    case: fig10
    start_positions: [-0.7853981633974483, -1.5707963267948966]  # [-45.0, -90.0] deg
    goal_positions: [0.7853981633974483, -1.5707963267948966]  # [45.0, -90.0] deg
    duration: 6.0  # [s]
