"""Plain numerical models of the paper (no ROS import anywhere in this package)."""
