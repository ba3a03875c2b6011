"""Joint effort control: PD plus torque feedforward (no ROS)."""
