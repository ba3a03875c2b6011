# Paper run fig32 (JAERI-M 89-219, Figs. 32-35): theta1 -10 -> 20 deg,
# theta2 -40 -> -10 deg in T = 2 s (15 deg/s average, 30 deg/s peak).
# Angles in rad, as every parameter of the package is SI.
/**:
  ros__parameters:
    case: fig32
    start_positions: [-0.17453292519943295, -0.6981317007977318]  # [-10.0, -40.0] deg
    goal_positions: [0.3490658503988659, -0.17453292519943295]  # [20.0, -10.0] deg
    duration: 2.0  # [s]
