"""The package's ROS 2 nodes: thin layers over twolink_dynamics.model."""
