"""Running a node: executor choice, clean exit on Ctrl-C, clear errors for bad parameters."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .params import ParameterError

EXECUTORS = ('events', 'single_threaded')


def make_executor(kind: str):
    """Make an EventsExecutor or a SingleThreadedExecutor."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == 'single_threaded':
        return SingleThreadedExecutor()
    raise ParameterError(f"parameter 'executor' must be one of {EXECUTORS}, got {kind!r}")


def run_node(node_class, args=None):
    """
    Create ``node_class`` and spin it until it finishes or is interrupted; return exit code.

    A node may set ``node.done`` (a Future) to end the spin, and ``node.exit_code``.
    """
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = node_class()
        except ParameterError as exc:
            print(f'[{node_class.NODE_NAME}] refused to start: {exc}', file=sys.stderr)
            return 2
        executor = make_executor(node.executor_kind)
        executor.add_node(node)
        done = getattr(node, 'done', None)
        if done is not None:
            executor.spin_until_future_complete(done)
        else:
            executor.spin()
        return getattr(node, 'exit_code', 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
