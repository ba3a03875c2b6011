"""
The graph runner: node processes on an isolated ROS graph, started from parameter dicts.

Every tool and test that runs a graph of the package's nodes (``run_case``,
``closed_loop_study --ros``, the ROS tests) starts it through :class:`NodeGraph`::

    with NodeGraph(domain_id, log_dir) as graph:
        graph.start('dynamics_node', {'input': 'joint_states', 'wait_for_subscribers': 2},
                    params_files=[robot_file()])
        collector = graph.add(Collector, topics)      # in-process nodes on the same domain
        graph.spin_until(lambda: collector.count('feedforward_effort') > 10, 30.0)

Parameters are Python values; :func:`render_value` turns them into the ``-p name:=value``
text that rcl and :mod:`.parameter_sources` read back as the same value and type (here and
nowhere else).  ``ros_args`` passes raw ``--ros-args`` tokens, for a deliberately broken
command line.  The processes' lifetimes (sessions, parent-death signal, SIGINT then SIGTERM
then SIGKILL) are :mod:`.processes`'.
"""

import json
import math
import os
import re
from typing import Dict, Iterable, List, Mapping, Optional, Sequence

from .processes import holding_signals, isolated_env, ProcessGroup, wait_until

__all__ = ['default_domain_id', 'node_arguments', 'NodeGraph', 'ParameterValueError',
           'parameter_arguments', 'render_value', 'wait_until']

#: Where :meth:`NodeGraph.start` finds a node by its name.
NODES_PACKAGE = 'twolink_dynamics.nodes'

#: Plain (unquoted) strings that rcl or YAML would still read as something else.
_NOT_PLAIN = re.compile(
    r'(?i:y|n|yes|no|on|off|true|false|null|nan|inf|infinity)$')
#: Strings that stay strings unquoted: a letter, '_' or '/' first, no YAML punctuation.
_PLAIN = re.compile(r'[A-Za-z_/][A-Za-z0-9_./~+-]*$')


class ParameterValueError(ValueError):
    """A parameter value that the command line cannot carry (None, a dict, a mixed list...)."""


def default_domain_id() -> int:
    """Return ROS_DOMAIN_ID if set, else one derived from the process id (a graph of its own)."""
    if os.environ.get('ROS_DOMAIN_ID'):
        return int(os.environ['ROS_DOMAIN_ID'])
    return 100 + os.getpid() % 100


def _plain(value):
    """Return ``value`` as a Python bool, int, float, str or list (numpy values included)."""
    if hasattr(value, 'tolist') and not isinstance(value, (str, bytes)):
        value = value.tolist()            # numpy scalars and arrays
    if isinstance(value, tuple):
        value = list(value)
    return value


def _scalar(value, name) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return '.nan'
        if math.isinf(value):
            return '.inf' if value > 0 else '-.inf'
        text = repr(value)
        mantissa, e, exponent = text.partition('e')
        if e and '.' not in mantissa:
            text = f'{mantissa}.0e{exponent}'        # 1e-05: YAML 1.1 reads it as a string
        return text
    if isinstance(value, str):
        if '\0' in value:
            raise ParameterValueError(f'parameter {name!r}: a NUL character cannot be passed')
        if _PLAIN.match(value) and not _NOT_PLAIN.match(value):
            return value
        return json.dumps(value, ensure_ascii=False)  # a YAML double-quoted scalar
    raise ParameterValueError(
        f'parameter {name!r}: {value!r} ({type(value).__name__}) is not a ROS parameter value '
        '(give a bool, int, float, str or a non-empty list of one of them)')


def render_value(value, name='value') -> str:
    """
    Return the ``-p`` text of ``value`` that rcl reads back as the same value and type.

    bool -> ``true``/``false``; int; float with a '.' or a YAML exponent (``1.0e-05``,
    ``.nan``, ``-.inf``); str plain when nothing else would read it otherwise, else quoted
    (``"true"``, ``"1.0"``, ``""``); lists in flow style (ints among floats become floats).
    None, dicts, empty lists (the command line cannot type them) and mixed lists raise
    :class:`ParameterValueError`.
    """
    value = _plain(value)
    if not isinstance(value, list):
        return _scalar(value, name)
    if not value:
        raise ParameterValueError(
            f'parameter {name!r}: an empty list has no type on the command line (leave the '
            'parameter out, or give it in a params file)')
    items = [_plain(v) for v in value]
    kinds = {type(v) for v in items}
    if kinds == {int, float}:
        items = [float(v) for v in items]
    elif len(kinds) != 1 or not kinds <= {bool, int, float, str}:
        raise ParameterValueError(
            f'parameter {name!r}: {value!r} is not a list of one type (bool, int, float or '
            'str)')
    return '[' + ', '.join(_scalar(v, name) for v in items) + ']'


def parameter_arguments(parameters: Optional[Mapping[str, object]]) -> List[str]:
    """Return ``['-p', 'name:=value', ...]`` for ``parameters`` (name -> Python value)."""
    args = []
    for name, value in (parameters or {}).items():
        if not isinstance(name, str) or not name or ':=' in name or name != name.strip():
            raise ParameterValueError(f'{name!r} is not a parameter name')
        args += ['-p', f'{name}:={render_value(value, name)}']
    return args


def node_arguments(parameters: Optional[Mapping[str, object]] = None,
                   params_files: Iterable[str] = (),
                   remaps: Optional[Mapping[str, str]] = None,
                   ros_args: Sequence[str] = ()) -> List[str]:
    """
    Return the tokens after ``--ros-args``: the params files, then ``parameters``.

    rcl merges the sources in this order, so a value in ``parameters`` wins over the files'.
    ``remaps`` (from -> to) become ``-r from:=to``; ``ros_args`` come last, as given.
    """
    args = []
    for path in params_files:
        args += ['--params-file', os.fspath(path)]
    args += parameter_arguments(parameters)
    for source, target in (remaps or {}).items():
        args += ['-r', f'{source}:={target}']
    return args + [str(a) for a in ros_args]


class NodeGraph:
    """
    Node processes and in-process nodes on one isolated graph; ``with`` ends all of them.

    ``domain_id`` (default :func:`default_domain_id`) and localhost-only discovery go to
    every process (:func:`.processes.isolated_env`); logs go to ``log_dir``.  ``processes``
    maps each node's name to its last :class:`.processes.NodeProcess`.  :meth:`add` creates
    an in-process node (a collector, a client) on an rclpy context of the same domain, made
    on first use without rclpy's signal handlers: the tool's own (``stop_on_signals``) stop
    the graph in order.
    """

    def __init__(self, domain_id: Optional[int] = None, log_dir: Optional[str] = None,
                 env: Optional[Mapping[str, str]] = None):
        self.domain_id = default_domain_id() if domain_id is None else int(domain_id)
        self.log_dir = log_dir
        self.env = isolated_env(self.domain_id, env)
        self.group = ProcessGroup(self.env, log_dir)
        self.processes: Dict[str, object] = {}
        self.nodes = []
        self._context = None
        self._executor = None

    # Node processes ----------------------------------------------------------------------
    def start(self, node: str, parameters: Optional[Mapping[str, object]] = None,
              params_files: Iterable[str] = (), remaps: Optional[Mapping[str, str]] = None,
              name: Optional[str] = None, ros_args: Sequence[str] = (),
              module: Optional[str] = None):
        """
        Start ``node`` (``twolink_dynamics.nodes.<node>``, or ``module``) as a process.

        Its command line is :func:`node_arguments` of the other arguments; ``name`` (default
        ``node``) names its log and its entry in :attr:`processes`.  Returns the
        :class:`.processes.NodeProcess`.
        """
        args = node_arguments(parameters, params_files, remaps, ros_args)
        name = name or node
        process = self.group.start(module or f'{NODES_PACKAGE}.{node}', args, name)
        self.processes[name] = process
        return process

    def ended(self) -> list:
        """Return the processes that have ended, in the order they were started."""
        return [p for p in self.group.processes if p.poll() is not None]

    def stop_all(self, timeout: float = 10.0) -> Dict[str, Optional[int]]:
        """End every process (SIGINT, then SIGTERM, then SIGKILL); return name -> exit code."""
        return self.group.stop_all(timeout)

    # In-process nodes --------------------------------------------------------------------
    @property
    def context(self):
        """Return the rclpy context of the in-process nodes (initialised on first use)."""
        if self._context is None:
            import rclpy
            from rclpy.signals import SignalHandlerOptions
            context = rclpy.Context()
            rclpy.init(context=context, domain_id=self.domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
            self._context = context
        return self._context

    @property
    def executor(self):
        """Return the executor that spins the in-process nodes."""
        if self._executor is None:
            from rclpy.executors import SingleThreadedExecutor
            self._executor = SingleThreadedExecutor(context=self.context)
        return self._executor

    def add(self, node_factory, *args, **kwargs):
        """Create an in-process node on the graph's context and spin it with the others."""
        node = node_factory(*args, context=self.context, **kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout: float) -> bool:
        """Spin the in-process nodes (or sleep) until ``predicate()``; return whether it held."""
        spin = self._executor.spin_once if self._executor is not None else None
        return wait_until(predicate, timeout, spin)

    # End ----------------------------------------------------------------------------------
    def close(self):
        """End every process, then the in-process nodes and their context (also on errors)."""
        with holding_signals():
            try:
                self.stop_all()
            finally:
                for node in self.nodes:
                    node.destroy_node()
                self.nodes = []
                if self._executor is not None:
                    self._executor.shutdown()
                if self._context is not None:
                    import rclpy
                    rclpy.shutdown(context=self._context)
                self._executor = self._context = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
