"""MuJoCo simulation of the two-link arm (no ROS)."""
