"""Running a node: executor choice, clean exit on Ctrl-C, clear errors for bad parameters."""

import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions

from .parameter_sources import ParameterSourceError, requested_parameters, unknown_keys
from .params import ParameterError, use_requested
from ..parameter_schema import group_schema

#: The ``executor`` parameter's choices, as parameters/groups.yaml describes them.
EXECUTORS = tuple(group_schema('executor')['executor'].validation['one_of<>'][0])
#: A drain takes queued messages until none has come for this long [s] ...
DRAIN_QUIET_PERIOD = 0.3
#: ... or, while more is known to come, for at most this long [s].
DRAIN_LIMIT = 5.0


def make_executor(kind: str):
    """Make an EventsExecutor or a SingleThreadedExecutor."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == 'single_threaded':
        return SingleThreadedExecutor()
    raise ParameterError(f"parameter 'executor' must be one of {EXECUTORS}, got {kind!r}")


def _refuse(node_class, why):
    print(f'[{node_class.NODE_NAME}] refused to start: {why}', file=sys.stderr)


def _init(node_class, args, **kwargs) -> bool:
    """
    rclpy.init after reading the command line's parameter sources ourselves; False if refused.

    A missing or malformed params file, or a ``-p`` without ``:=``, is one line here instead
    of rcl's traceback; :func:`~.params.declare` then checks each value against them.
    """
    argv = sys.argv if args is None else args
    try:
        requested = requested_parameters(argv, node_class.NODE_NAME)
    except ParameterSourceError as exc:
        _refuse(node_class, exc)
        return False
    use_requested(requested)
    try:
        rclpy.init(args=args, **kwargs)
    except (_rclpy.RCLError, RuntimeError) as exc:
        _refuse(node_class, f'rcl cannot parse the command line: {str(exc).splitlines()[0]}')
        return False
    return True


def _create(node_class, args):
    """Create the node and its executor; (None, None) after printing why it refused."""
    try:
        node = node_class()
    except ParameterError as exc:
        _refuse(node_class, exc)
        return None, None
    requested = requested_parameters(sys.argv if args is None else args, node_class.NODE_NAME)
    declared = set(node.get_parameters_by_prefix(''))
    for line in unknown_keys(requested, node_class.NODE_NAME, declared):
        node.get_logger().warning(line)
    executor = make_executor(node.executor_kind)
    executor.add_node(node)
    return node, executor


def create_node(node_class, args=None, **init_kwargs):
    """
    Initialise rclpy from ``args`` and create the node as :func:`run_node` does.

    Returns ``(node, executor)``, or ``(None, None)`` after printing why it refused (the exit
    status 2 of a node process); ``init_kwargs`` go to ``rclpy.init``.  The caller destroys
    the node and shuts rclpy down.
    """
    if not _init(node_class, args, **init_kwargs):
        return None, None
    return _create(node_class, args)


def run_node(node_class, args=None):
    """
    Create ``node_class`` and spin it until it finishes or is interrupted; return exit code.

    A node may set ``node.done`` (a Future) to end the spin, and ``node.exit_code``;
    ``node.close()``, if it exists, runs at the end whatever ended the spin (SIGINT and
    SIGTERM end it cleanly).
    """
    node = None
    try:
        try:
            node, executor = create_node(node_class, args)
        except (KeyboardInterrupt, ExternalShutdownException, _rclpy.RCLError):
            # SIGINT/SIGTERM while the node was being made: stop without a traceback.
            if rclpy.ok():
                raise
            return 0
        if node is None:
            return 2
        done = getattr(node, 'done', None)
        try:
            # Always a spin_once loop, never executor.spin() or spin_until_future_complete:
            # - the EventsExecutor of rclpy 7.1.6 (PyPI) busy-loops in spin() without
            #   running a single callback and without seeing SIGINT; its spin_once works;
            # - spin_until_future_complete adds a done-callback to the future on every
            #   wake-up, so a long-running node grows without bound (ros2/rclpy#1371).
            while (done is None or not done.done()) and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except _rclpy.RCLError:
            # SIGINT/SIGTERM shut the context down between the ok() check and the wait.
            if rclpy.ok():
                raise
        close = getattr(node, 'close', None)
        if close is not None:
            close()
        return getattr(node, 'exit_code', 0)
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def run_draining_node(node_class, args=None, quiet_period=DRAIN_QUIET_PERIOD):
    """
    Like :func:`run_node`, but SIGINT, SIGTERM and SIGHUP first drain what has already arrived.

    Messages the middleware has accepted (and acknowledged) but whose callbacks have not run
    yet are processed before ``node.close()``: the executor spins until ``node.activity()``
    stops changing for ``quiet_period`` seconds and ``node.drained()`` (if it has one) holds,
    at most DRAIN_LIMIT: a node that knows more must come waits for the writers' resends.  While
    publishers keep publishing nothing goes quiet; a second signal ends the wait at once.
    """
    stop = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    node = None
    try:
        node, executor = create_node(node_class, args,
                                     signal_handler_options=SignalHandlerOptions.NO)
        if node is None:
            return 2
        while not stop and node.exit_code == 0:
            executor.spin_once(timeout_sec=0.1)
        last, quiet_since = node.activity(), time.monotonic()
        deadline = quiet_since + DRAIN_LIMIT
        drained = getattr(node, 'drained', lambda: True)
        signals = len(stop)
        if signals:
            node.get_logger().info('stopping: taking what has arrived (a second signal closes '
                                   'at once)')
        while ((time.monotonic() - quiet_since < quiet_period or not drained())
               and time.monotonic() < deadline and len(stop) <= signals):
            executor.spin_once(timeout_sec=0.05)
            if node.activity() != last:
                last, quiet_since = node.activity(), time.monotonic()
        if len(stop) > signals:
            node.get_logger().warning('a second signal: closing without taking the rest of '
                                      'what arrives')
        node.close()
        return node.exit_code
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
