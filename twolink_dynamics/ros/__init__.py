"""Thin ROS 2 glue shared by the nodes: QoS, parameters, logging, graph waits."""
