"""
Test helper node: declare every parameter the command line gives, print them as JSON, exit.

Run as ``python -m parameter_echo --ros-args ...``: the one line ``parameters: {...}`` holds
each parameter's name, its rclpy type name and its value, as rcl parsed the command line.
"""

import json
import sys

import rclpy
from rclpy.node import Node


def main():
    """Declare the overrides, print them on one line and exit 0."""
    rclpy.init(args=sys.argv)
    node = Node('parameter_echo', allow_undeclared_parameters=True,
                automatically_declare_parameters_from_overrides=True)
    values = {}
    for name, parameter in node.get_parameters_by_prefix('').items():
        if name in ('use_sim_time', 'start_type_description_service'):
            continue
        value = parameter.value
        if isinstance(value, float) and value != value:
            value = 'NaN'
        elif hasattr(value, 'tolist'):
            value = value.tolist()
        values[name] = [parameter.type_.name, list(value) if isinstance(
            value, (list, tuple)) else value]
    print('parameters: ' + json.dumps(values, allow_nan=True), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
