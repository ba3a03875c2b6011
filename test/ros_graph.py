"""Test helper: nodes in separate processes plus in-test rclpy nodes on one domain."""

import contextlib
import importlib
import io
import os
import tempfile

from twolink_dynamics.ros.graph import NodeGraph, NODES_PACKAGE


def node_class_of(module):
    """Return the node class that ``twolink_dynamics.nodes.<module>`` runs."""
    from rclpy.node import Node
    loaded = importlib.import_module(f'{NODES_PACKAGE}.{module}')
    classes = [c for c in vars(loaded).values() if isinstance(c, type)
               and issubclass(c, Node) and c.__module__ == loaded.__name__]
    assert len(classes) == 1, (module, classes)
    return classes[0]


@contextlib.contextmanager
def created_in_process(module, args, domain_id):
    """
    Create ``module``'s node here from ``--ros-args *args``, as its process would.

    Yields ``(node, output)``: the node, or None if it refused, and what it printed and
    logged meanwhile (Python's stderr and the C logger's). rclpy's default context must be
    free; the node is destroyed and the context shut down afterwards, whatever happens.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from twolink_dynamics.ros.node_main import create_node
    from twolink_dynamics.ros.params import use_requested
    assert not rclpy.ok(), "rclpy's default context is in use"
    node_class = node_class_of(module)
    python_err = io.StringIO()
    node = None
    try:
        with tempfile.TemporaryFile() as c_err:
            saved = os.dup(2)
            try:
                os.dup2(c_err.fileno(), 2)
                with contextlib.redirect_stderr(python_err):
                    # --log-level info: a process's default, which an earlier rclpy.init
                    # of this test process (the fuzz test's 'fatal') would otherwise keep.
                    node, _executor = create_node(
                        node_class, [module, '--ros-args', *args, '--log-level', 'info'],
                        domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                use_requested(None)
                c_err.seek(0)
                output = c_err.read().decode(errors='replace') + python_err.getvalue()
        yield node, output
    finally:
        if node is not None:
            getattr(node, 'close', lambda: None)()     # run_node's end: a recorder's bag
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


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
        """
        Create node ``module`` with bad ``args`` here: it must refuse naming ``named``; its output.

        The node is made as its process makes it (:func:`~twolink_dynamics.ros.node_main.
        create_node` with the same command line, on the graph's domain), without the Python
        start-up and discovery of a process; an exception instead of the refusal fails the
        test, as a traceback in the process's output would.
        """
        with created_in_process(module, args, self.domain_id) as (node, output):
            assert node is None, f'{module} started with {args}:\n{output}'
        assert 'refused to start' in output and named in output, output
        return output

    def spin_for(self, seconds):
        """Spin the in-test nodes for ``seconds``."""
        self.spin_until(lambda: False, seconds)
