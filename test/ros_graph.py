"""Test helper: nodes in separate processes plus in-test rclpy nodes on one domain."""

from twolink_dynamics.ros.graph import NodeGraph


class RosGraph(NodeGraph):
    """
    An isolated graph: ``start`` node processes, ``add`` in-test nodes, ``spin_until``.

    :class:`NodeGraph` whose ``start`` also takes raw ``--ros-args`` tokens positionally
    (``start('dynamics_node', '-p', 'm1:=abc')``), for tests of what a node refuses.
    """

    def start(self, node, *args, **kwargs):
        """
        Start ``twolink_dynamics.nodes.<node>``; see :meth:`NodeGraph.start`.

        Positional strings after ``node`` are raw ``--ros-args`` tokens; anything else is
        :meth:`NodeGraph.start`'s own arguments (``parameters``, ``params_files``, ...).
        """
        if args and all(isinstance(a, str) for a in args):
            kwargs['ros_args'] = [*kwargs.get('ros_args', ()), *args]
            args = ()
        return super().start(node, *args, **kwargs)

    def spin_until(self, predicate, timeout=20.0):
        """Spin the in-test nodes until ``predicate()`` holds; return whether it did."""
        return super().spin_until(predicate, timeout)

    def assert_refuses(self, module, args, named):
        """Start a node with bad ``args``; it must exit 2 naming ``named``, no traceback."""
        process = self.start(module, *args)
        assert process.wait(30) == 2
        output = process.output()
        assert 'refused to start' in output and named in output, output
        assert 'Traceback' not in output

    def spin_for(self, seconds):
        """Spin the in-test nodes for ``seconds``."""
        self.spin_until(lambda: False, seconds)
