"""Declaring validated ROS 2 parameters and turning them into model objects."""

import math
from typing import Optional

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterUninitializedException)
from rclpy.parameter import Parameter

from .parameter_sources import RequestedParameters, same_value, value_kind
from ..model.robot_params import RobotParams, RobotParamsError
from ..parameter_schema import group_schema, node_schema, ParameterSpec

#: Default values of the robot parameters (config/paper_robot.yaml, an assumption).
ROBOT_DEFAULTS = RobotParams().as_dict()

#: What the command line of this process asks for (set by ros/node_main before the node).
_requested: Optional[RequestedParameters] = None


class ParameterError(ValueError):
    """A node parameter has a wrong type or value; the message names the parameter."""


def use_requested(requested: Optional[RequestedParameters]):
    """Make :func:`declare` check each value against what the command line asked for."""
    global _requested
    _requested = requested


def _check_requested(node, name, value):
    """Refuse a value the command line asked for that rcl dropped or typed differently."""
    requested = _requested.values.get(name) if _requested is not None else None
    if requested is None:
        return
    if isinstance(requested.value, list) and not requested.value:
        raise ParameterError(f'parameter {name!r} is an empty list in {requested.source}; '
                             'give at least one value')
    declared = Parameter.Type(node.describe_parameter(name).type).name.lower()
    given = value_kind(requested.value) or type(requested.value).__name__
    if given != declared:
        raise ParameterError(f'parameter {name!r} must be a {declared}, but '
                             f'{requested.source} gives {requested.value!r} (a {given})')
    if not same_value(value, requested.value):
        raise ParameterError(f'parameter {name!r}: {requested.source} gives '
                             f'{requested.value!r}, but the node received {value!r}')


def declare(node, name, default, description, low=None, high=None, read_only=True):
    """
    Declare ``name`` with a description and an optional inclusive range; return its value.

    ``default`` may be a value or an rclpy ``Parameter.Type`` (declared without a value).
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None or high is not None:
        if isinstance(default, int) and not isinstance(default, bool):
            descriptor.integer_range = [IntegerRange(
                from_value=int(low), to_value=int(high), step=0)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(low), to_value=float(high), step=0.0)]
    try:
        node.declare_parameter(name, default, descriptor)
    except InvalidParameterTypeException as exc:
        raise ParameterError(f'parameter {name!r} has the wrong type: {exc}') from None
    except InvalidParameterValueException as exc:
        raise ParameterError(
            f'parameter {name!r} is out of its range [{low}, {high}]: {exc}') from None
    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        value = None
    _check_requested(node, name, value)
    if value is None and isinstance(default, (list, tuple)):
        raise ParameterError(f'parameter {name!r} is an empty list; give at least one value')
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f'parameter {name!r} must be finite, got {value!r}')
    return value


def declare_spec(node, spec: ParameterSpec, read_only: bool = True):
    """Declare one described parameter (or read it, if declared already); validate it."""
    if node.has_parameter(spec.name):
        try:
            return node.get_parameter(spec.name).value
        except ParameterUninitializedException:
            return None
    default = (Parameter.Type[spec.kind.upper()] if spec.default is None
               else spec.default)
    bounds = spec.bounds or (None, None)
    value = declare(node, spec.name, default, spec.description, *bounds, read_only=read_only)
    problem = spec.problem(value)
    if problem:
        raise ParameterError(f'parameter {spec.name!r} {problem}')
    return value


class ParameterValues(dict):
    """The declared values by name, also as attributes (``params.rate``), as gpl's Params."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


def declare_parameters(node, writable=()) -> ParameterValues:
    """
    Declare every parameter of ``parameters/<node.NODE_NAME>.yaml``; return their values.

    Parameters are read-only (set at start-up) except those named in ``writable``.
    """
    return ParameterValues((name, declare_spec(node, spec, read_only=name not in writable))
                           for name, spec in node_schema(node.NODE_NAME).items())


def declare_group(node, group: str) -> dict:
    """Declare the parameters of ``group`` (parameters/groups.yaml); return name -> value."""
    return {name: declare_spec(node, spec) for name, spec in group_schema(group).items()}


def robot_params(node, values: dict, audit=False, allow=False) -> RobotParams:
    """
    Build the paper arm's RobotParams from declared ``values``; validate them.

    With ``audit``, the physical-consistency check of model/inertia_audit.py runs first and
    refuses impossible bodies, unless ``allow`` is true (then it warns).
    """
    values = {name: values[name] for name in ROBOT_DEFAULTS}
    if audit:
        from ..model.inertia_audit import audit_robot
        result = audit_robot(values)
        if not result.ok:
            suspects = [n for n in ('m1', 'm2', 'd1', 'a2') if not values[n] > 0.0] + [
                n for n in ('link1_axial_inertia', 'payload_mass') if not values[n] >= 0.0]
            text = (f'robot parameter(s) {", ".join(repr(n) for n in suspects)} describe no '
                    'physical body: ' + '; '.join(result.findings))
            finite = all(math.isfinite(v) for v in values.values())
            if not allow or not finite:
                raise ParameterError(text + ' (set allow_nonphysical_inertia:=true to use '
                                     'them anyway)' if finite else text)
            node.get_logger().warning(text + '; using them because '
                                      'allow_nonphysical_inertia is true')
            try:
                return RobotParams.nonphysical(**values)
            except RobotParamsError as exc:
                raise ParameterError(str(exc)) from None
    try:
        return RobotParams(**values)
    except RobotParamsError as exc:
        raise ParameterError(str(exc)) from None


def per_joint(parameters: dict, name: str, n: int, default: float = 0.0) -> tuple:
    """Return the declared per-joint array ``name``: n finite values; not given: ``default``."""
    from ..control.pd_feedforward import joint_vector
    try:
        return joint_vector(repr(name), parameters[name], n, default=default)
    except ValueError as exc:
        raise ParameterError(f'parameter {exc}') from None


def joint_limits(name, values, joint_names):
    """One limit > 0 per joint of ``joint_names`` from a declared limit's values."""
    n = len(joint_names)
    if len(values) not in (1, n) or not all(v > 0.0 for v in values):
        raise ParameterError(f'parameter {name!r} needs one value > 0 for every joint or one '
                             f'per joint of {list(joint_names)} (.inf: no limit), got {values}')
    return list(values) * n if len(values) == 1 else list(values)
