"""
The nodes' parameters as data: ``parameters/<node>.yaml``, without a ROS import.

The files use generate_parameter_library's layout (ros2_controllers describes its controllers'
parameters the same way): per parameter a ``type``, an optional ``default_value`` (none: the
parameter is unset unless given), a ``description`` and ``validation``. This module reads
them; ``ros/params.declare_parameters`` declares and validates a node's parameters from them,
and ``tools/parameter_docs`` writes docs/parameters.md from them. A file may ``include``
groups of ``parameters/groups.yaml`` that several nodes share.

Validators (generate_parameter_library's names): ``bounds<>: [low, high]`` (inclusive, also
set as the descriptor's range, so rcl enforces it), ``one_of<>: [[a, b]]``, ``not_empty<>``,
``unique<>``, ``fixed_size<>: [n]`` and ``lower_element_bounds<>: [low]``.
"""

import functools
import math
import os
from typing import Any, Dict, NamedTuple, Optional, Tuple

import yaml

SCHEMA_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'parameters')
TYPES = ('bool', 'int', 'double', 'string', 'bool_array', 'int_array', 'double_array',
         'string_array')
VALIDATORS = ('bounds<>', 'one_of<>', 'not_empty<>', 'unique<>', 'fixed_size<>',
              'lower_element_bounds<>')


class SchemaError(ValueError):
    """A parameter file of the package is malformed (a bug of the package, not of the user)."""


class ParameterSpec(NamedTuple):
    """One parameter: its type (``kind``), default (None: unset), text and validation."""

    name: str
    kind: str
    default: Any
    description: str
    validation: Dict[str, Any]

    @property
    def bounds(self) -> Optional[Tuple[float, float]]:
        """Return the inclusive range of ``bounds<>``, or None."""
        value = self.validation.get('bounds<>')
        return None if value is None else (value[0], value[1])

    def problem(self, value) -> Optional[str]:
        """Say in a few words why ``value`` breaks a validator, or return None."""
        rules = self.validation
        if value is None:
            return None
        choices = rules.get('one_of<>')
        if choices is not None and value not in choices[0]:
            return f'must be one of {list(choices[0])}, got {value!r}'
        if 'not_empty<>' in rules and isinstance(value, str) and not value:
            return 'must not be empty'
        if 'not_empty<>' in rules and not isinstance(value, str) and not all(value):
            return f'must not hold an empty value, got {list(value)}'
        if 'unique<>' in rules and len(set(value)) != len(value):
            return f'must hold distinct values, got {list(value)}'
        size = rules.get('fixed_size<>')
        if size is not None and len(value) != size[0]:
            return f'needs exactly {size[0]} values, got {list(value)}'
        low = rules.get('lower_element_bounds<>')
        if low is not None and not all(v >= low[0] for v in value):
            return f'needs every value >= {low[0]}, got {list(value)}'
        if self.kind == 'double' and not math.isfinite(value):
            return f'must be finite, got {value!r}'
        return None


def _spec(name: str, entry: dict, where: str) -> ParameterSpec:
    if not isinstance(entry, dict) or entry.get('type') not in TYPES:
        raise SchemaError(f'{where}: parameter {name!r} needs a type, one of {TYPES}')
    validation = dict(entry.get('validation') or {})
    unknown = [key for key in validation if key not in VALIDATORS]
    known = ('type', 'default_value', 'description', 'validation')
    extra = [key for key in entry if key not in known]
    if unknown or extra or not entry.get('description'):
        raise SchemaError(f'{where}: parameter {name!r}: unknown validators {unknown} or '
                          f'keys {extra}, or no description')
    default = entry.get('default_value')
    if entry['type'] == 'double' and isinstance(default, int):
        default = float(default)
    if entry['type'] == 'double_array' and default is not None:
        default = [float(v) for v in default]
    spec = ParameterSpec(name, entry['type'], default, ' '.join(entry['description'].split()),
                         validation)
    problem = spec.problem(default) if default not in ('', ['']) else None
    if problem:
        raise SchemaError(f'{where}: the default of {name!r} {problem}')
    return spec


def _read(file_name: str) -> dict:
    path = os.path.join(SCHEMA_DIR, file_name)
    try:
        with open(path, 'r', encoding='utf-8') as stream:
            return yaml.safe_load(stream) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise SchemaError(f'cannot read {path}: {exc}') from None


@functools.lru_cache(maxsize=None)
def group_schema(group: str) -> Dict[str, ParameterSpec]:
    """Return the parameters of ``group`` in ``parameters/groups.yaml``, in file order."""
    groups = _read('groups.yaml')
    if group not in groups:
        raise SchemaError(f'parameters/groups.yaml has no group {group!r}')
    return {name: _spec(name, entry, f'groups.yaml/{group}')
            for name, entry in groups[group].items()}


@functools.lru_cache(maxsize=None)
def node_schema(node_name: str) -> Dict[str, ParameterSpec]:
    """Return every parameter ``node_name`` declares: its included groups first, then its own."""
    document = _read(f'{node_name}.yaml')
    if node_name not in document:
        raise SchemaError(f'parameters/{node_name}.yaml has no section {node_name!r}')
    specs = {}
    for group in document.get('include', []):
        specs.update(group_schema(group))
    for name, entry in document[node_name].items():
        if name in specs:
            raise SchemaError(f'{node_name}: {name!r} is in an included group already')
        specs[name] = _spec(name, entry, f'{node_name}.yaml')
    return specs


def described_nodes() -> Tuple[str, ...]:
    """Return the nodes that have a parameter file, sorted."""
    return tuple(sorted(f[:-5] for f in os.listdir(SCHEMA_DIR)
                        if f.endswith('.yaml') and f != 'groups.yaml'))
