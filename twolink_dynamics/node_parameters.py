"""The names of the parameters the package's nodes declare (no ROS import)."""

from .parameter_schema import described_nodes, node_schema

#: Parameters each node of the package declares, from parameters/<node>.yaml
#: (test_parameter_sources checks them against the nodes themselves). A key of a shared
#: ``/**`` params file that is in none of these is a typo or a leftover, and the nodes warn.
PACKAGE_PARAMETERS = {node: tuple(sorted(node_schema(node))) for node in described_nodes()}
#: Parameters rclpy declares on every node.
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')
#: Every name any of them declares.
ALL_PARAMETERS = frozenset(RCLPY_PARAMETERS).union(*PACKAGE_PARAMETERS.values())
