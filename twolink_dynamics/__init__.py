"""twolink_dynamics: feedforward torques of the JAERI-M 89-219 two-link arm for ROS 2."""
