"""Test helper: nodes in separate processes plus an in-test rclpy context on one domain."""

import rclpy
from rclpy.executors import SingleThreadedExecutor

from twolink_dynamics.ros.processes import isolated_env, ProcessGroup, wait_until


class RosGraph:
    """An isolated graph: ``start`` node processes, ``add`` in-test nodes, ``spin_until``."""

    def __init__(self, domain_id, log_dir):
        self.domain_id = domain_id
        self.env = isolated_env(domain_id)
        self.group = ProcessGroup(self.env, log_dir)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def start(self, module, *ros_args):
        """Start ``twolink_dynamics.nodes.<module>`` as a process with ``ros_args``."""
        return self.group.start(f'twolink_dynamics.nodes.{module}', list(ros_args))

    def add(self, node_factory, *args, **kwargs):
        """Create an in-test node on this graph's context and spin it with the others."""
        node = node_factory(*args, context=self.context, **kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout=20.0):
        """Spin the in-test nodes until ``predicate()`` holds; return whether it did."""
        return wait_until(predicate, timeout, lambda t: self.executor.spin_once(t))

    def assert_refuses(self, module, args, named):
        """Start a node with bad ``args``; it must exit 2 naming ``named``, no traceback."""
        process = self.start(module, *args)
        assert process.wait(30) == 2
        output = process.output()
        assert 'refused to start' in output and named in output, output
        assert 'Traceback' not in output

    def spin_for(self, seconds):
        self.spin_until(lambda: False, seconds)

    def close(self):
        self.group.stop_all()
        for node in self.nodes:
            node.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)
