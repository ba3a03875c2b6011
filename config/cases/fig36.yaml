# Paper run fig36 (JAERI-M 89-219, Figs. 36-38): theta1 5 -> 20 deg,
# theta2 -40 -> -25 deg in T = 1 s (15 deg/s average, 30 deg/s peak).
# Angles in rad, as every parameter of the package is SI.
/**:
  ros__parameters:
    case: fig36
    start_positions: [0.08726646259971647, -0.6981317007977318]  # [5.0, -40.0] deg
    goal_positions: [0.3490658503988659, -0.4363323129985824]  # [20.0, -25.0] deg
    duration: 1.0  # [s]
