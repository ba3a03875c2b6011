"""
What the command line asks a node's parameters to be: ``-p`` values and ``--params-file`` files.

rcl merges the sources in order and keeps the type of a parameter's first value: a later
``-p m1:=abc`` or a later file's ``m1: "heavy"`` after a file's ``m1: 1.0`` is dropped
without a word. This module reads the same sources itself, so that ``ros/params.declare``
can refuse such a value by name. Plain Python and PyYAML, no ROS import.
"""

import fnmatch
import math
from typing import Dict, List, NamedTuple, Optional, Sequence

import yaml

from ..model.yaml_file import read_yaml_file, Yaml12FloatLoader
from ..node_parameters import ALL_PARAMETERS, RCLPY_PARAMETERS

#: Options of ``--ros-args`` that take one argument (besides -p and --params-file).
_OPTIONS_WITH_ARGUMENT = {'-r', '--remap', '--log-level', '--log-config-file', '-e',
                          '--enclave', '--log-file-name'}


class ParameterSourceError(ValueError):
    """A params file is missing or malformed, or a ``-p`` value is unusable."""


class Requested(NamedTuple):
    """A value the command line asks for, and where it comes from (for messages)."""

    value: object
    source: str


class RequestedParameters(NamedTuple):
    """Every parameter value the command line asks a node for, the last source winning."""

    values: Dict[str, Requested]
    #: Keys of ``/**`` sections (shared by every node) and their sources.
    shared_keys: Dict[str, str]
    #: Keys meant for this node alone: ``-p name:=v`` and ``<node_name>:`` sections.
    own_keys: Dict[str, str]


def ros_arguments(argv: Sequence[str]) -> List[str]:
    """Return the tokens inside ``--ros-args ... [--]`` sections, in order."""
    tokens, inside = [], False
    for token in argv:
        if token == '--ros-args':
            inside = True
        elif token == '--' and inside:
            inside = False
        elif inside:
            tokens.append(token)
    return tokens


def _parse_value(text: str, source: str):
    try:
        return yaml.load(text, Loader=Yaml12FloatLoader) if text.strip() else ''
    except yaml.YAMLError as exc:
        raise ParameterSourceError(f'{source}: cannot parse the value {text!r}: '
                                   f'{str(exc).splitlines()[0]}') from None


def _flatten(mapping: dict, prefix: str = ''):
    for key, value in mapping.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            yield from _flatten(value, name + '.')
        else:
            yield name, value


def _section_applies(key: str, node_name: str) -> bool:
    """Tell whether a params-file section key (``/**``, ``node``, ``/ns/node``) names us."""
    key = str(key)
    if key in ('/**', '**', '/*'):
        return True
    pattern = key if key.startswith('/') else '/' + key
    return (fnmatch.fnmatchcase('/' + node_name, pattern.replace('**', '*'))
            or pattern.rsplit('/', 1)[-1] == node_name)


def read_params_file(path: str) -> dict:
    """Load a ROS 2 params file; one-line error for a missing or malformed one."""
    document = read_yaml_file(path, 'params file', ParameterSourceError)
    if not isinstance(document, dict) or not all(
            isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict)
            for section in document.values()):
        raise ParameterSourceError(
            f'params file {path!r} is not a ROS 2 params file: expected '
            '"<node name or /**>: ros__parameters: {name: value, ...}"')
    return document


def requested_parameters(argv: Sequence[str], node_name: str) -> RequestedParameters:
    """Read every ``-p`` and ``--params-file`` of ``argv`` that applies to ``node_name``."""
    values: Dict[str, Requested] = {}
    shared: Dict[str, str] = {}
    own: Dict[str, str] = {}
    tokens = ros_arguments(argv)
    i = 0
    while i < len(tokens):
        option = tokens[i]
        argument: Optional[str] = tokens[i + 1] if i + 1 < len(tokens) else None
        if option in ('-p', '--param'):
            if argument is None or ':=' not in argument:
                raise ParameterSourceError(
                    f'{option} needs name:=value, got {argument!r}')
            name, _, text = argument.partition(':=')
            target, _, bare = name.rpartition(':')
            if not target or target == node_name:
                source = f'the command line ({option} {argument})'
                values[bare] = Requested(_parse_value(text, source), source)
                own[bare] = source
            i += 2
        elif option == '--params-file':
            if argument is None:
                raise ParameterSourceError('--params-file needs a file name')
            document = read_params_file(argument)
            for key, section in document.items():
                if not _section_applies(key, node_name):
                    continue
                for name, value in _flatten(section['ros__parameters']):
                    source = f'params file {argument!r} ({key}: {name})'
                    values[name] = Requested(value, source)
                    (shared if str(key) in ('/**', '**', '/*') else own)[name] = source
            i += 2
        elif option in _OPTIONS_WITH_ARGUMENT:
            i += 2
        else:
            i += 1
    return RequestedParameters(values, shared, own)


def value_kind(value) -> Optional[str]:
    """Return the ROS 2 parameter type a YAML value has (``double``, ``string_array``...)."""
    scalar = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}
    if type(value) in scalar:
        return scalar[type(value)]
    if isinstance(value, list):
        kinds = {value_kind(v) for v in value}
        if len(kinds) == 1 and next(iter(kinds)) in scalar.values():
            return next(iter(kinds)) + '_array'
        if kinds == {'integer', 'double'}:
            return 'mixed integer/double array'
    return None


def same_value(actual, requested) -> bool:
    """Tell whether a declared parameter's value is the requested one (NaN equals NaN)."""
    if isinstance(requested, list):
        actual = list(actual) if actual is not None else None
        return (actual is not None and len(actual) == len(requested)
                and all(same_value(a, r) for a, r in zip(actual, requested)))
    if isinstance(requested, float) and isinstance(actual, float):
        return actual == requested or (math.isnan(actual) and math.isnan(requested))
    return actual == requested and type(actual) is type(requested)


def unknown_keys(requested: RequestedParameters, node_name: str, declared) -> List[str]:
    """
    One warning line per key that no parameter stands behind, in the order given.

    Keys of a shared ``/**`` section are compared with every node of the package; keys
    meant for this node alone (``-p``, a section with its name) with what it ``declared``.
    """
    lines = []
    for name, source in requested.shared_keys.items():
        if name not in ALL_PARAMETERS and name not in declared:
            lines.append(f'{source}: {name!r} is not a parameter of any twolink_dynamics node '
                         '(a typo?); it is ignored')
    for name, source in requested.own_keys.items():
        if name not in declared and name not in RCLPY_PARAMETERS:
            lines.append(f'{source}: {name!r} is not a parameter of {node_name}; it is '
                         'ignored')
    return lines
