"""
The graph runner (twolink_dynamics/ros/graph.py): parameter dicts to ``-p`` and back.

Each value is rendered once, by ``render_value``; what the nodes' own reader of the command
line (ros/parameter_sources) and rcl itself (a node process that declares every override)
read back must be the same value with the same type.  Values the command line cannot carry
are refused by name.
"""

import json
import math
import os

import numpy as np
import pytest

from twolink_dynamics.ros.graph import (node_arguments, NodeGraph, parameter_arguments,
                                        ParameterValueError, render_value)
from twolink_dynamics.ros.parameter_sources import requested_parameters, same_value, value_kind

TEST_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: name -> (value given, value read back)
VALUES = {
    'flag_true': (True, True), 'flag_false': (False, False), 'count': (3, 3),
    'negative': (-7, -7), 'big': (2 ** 40, 2 ** 40), 'zero': (0, 0),
    'ratio': (0.1, 0.1), 'whole': (100.0, 100.0), 'tiny': (1e-05, 1e-05),
    'huge': (1e+20, 1e+20), 'small_negative': (-2.5e-300, -2.5e-300),
    'negative_zero': (-0.0, -0.0), 'third': (1 / 3, 1 / 3), 'not_a_number': (math.nan, math.nan),
    'infinite': (math.inf, math.inf), 'minus_infinite': (-math.inf, -math.inf),
    'topic': ('joint_states', 'joint_states'), 'absolute': ('/joint_states', '/joint_states'),
    'path': ('/tmp/a b/arm.urdf', '/tmp/a b/arm.urdf'), 'true_text': ('true', 'true'),
    'false_text': ('False', 'False'), 'yes_text': ('yes', 'yes'), 'y_text': ('y', 'y'),
    'on_text': ('On', 'On'), 'null_text': ('null', 'null'), 'tilde': ('~', '~'),
    'float_text': ('1.0', '1.0'), 'exponent_text': ('1e5', '1e5'), 'octal_text': ('010', '010'),
    'nan_text': ('nan', 'nan'), 'inf_text': ('inf', 'inf'), 'empty': ('', ''),
    'colon': ('a: b', 'a: b'), 'hash': ('# x', '# x'), 'dash': ('-x', '-x'),
    'quotes': ('it\'s "q"', 'it\'s "q"'), 'backslash': ('a\\b', 'a\\b'),
    'newline': ('a\nb', 'a\nb'), 'brackets': ('[a, b]', '[a, b]'), 'unicode': ('é ü', 'é ü'),
    'floats': ([0.5, -1e-05, 3.0], [0.5, -1e-05, 3.0]), 'ints': ([1, -2, 3], [1, -2, 3]),
    'ints_and_floats': ([1, 2.5], [1.0, 2.5]), 'bools': ([True, False], [True, False]),
    'strings': (['a', 'true', '1.0', '', 'b c'], ['a', 'true', '1.0', '', 'b c']),
    'tuple': ((1.0, 2.0), [1.0, 2.0]), 'numpy_array': (np.array([1.0, 2.0]), [1.0, 2.0]),
    'numpy_float': (np.float64(0.25), 0.25), 'numpy_int': (np.int64(4), 4),
    'numpy_bool': (np.bool_(True), True),
}

KINDS = {bool: 'BOOL', int: 'INTEGER', float: 'DOUBLE', str: 'STRING'}


def expected_type(value):
    """Return the rclpy type name of a read-back value."""
    if isinstance(value, list):
        return KINDS[type(value[0])] + '_ARRAY'
    return KINDS[type(value)]


def test_rendered_values_read_back_the_same_by_the_nodes_reader():
    argv = ['--ros-args', *parameter_arguments({n: v for n, (v, _) in VALUES.items()})]
    requested = requested_parameters(argv, 'any_node').values
    for name, (_given, wanted) in VALUES.items():
        got = requested[name].value
        assert same_value(got, wanted), (name, render_value(_given), got)
        assert value_kind(got) == expected_type(wanted).lower(), (name, got)


def test_floats_have_a_dot_or_a_yaml_exponent():
    assert render_value(1e-05) == '1.0e-05'
    assert render_value(1e+20) == '1.0e+20'
    assert render_value(2.5e-300) == '2.5e-300'
    assert render_value(100.0) == '100.0'
    assert render_value(math.nan) == '.nan'
    assert render_value([1, 2.5]) == '[1.0, 2.5]'
    assert render_value(True) == 'true' and render_value(np.bool_(False)) == 'false'
    assert render_value('true') == '"true"' and render_value('') == '""'
    assert render_value('/tmp/arm.urdf') == '/tmp/arm.urdf'


@pytest.mark.parametrize('value, says', [
    (None, 'NoneType'), ({'a': 1}, 'dict'), ([], 'empty list'), ([1, 'a'], 'one type'),
    ([[1.0]], 'one type'), ([None], 'one type'), (b'abc', 'bytes'), (object(), 'object'),
    ('a\0b', 'NUL'), ({1.0}, 'set'),
])
def test_values_the_command_line_cannot_carry_are_refused_by_name(value, says):
    with pytest.raises(ParameterValueError) as refused:
        parameter_arguments({'gain': value})
    assert "'gain'" in str(refused.value) and says in str(refused.value), refused.value


@pytest.mark.parametrize('name', ['', 'a:=b', ' gain', 3])
def test_bad_parameter_names_are_refused(name):
    with pytest.raises(ParameterValueError, match='is not a parameter name'):
        parameter_arguments({name: 1.0})


def test_params_files_come_first_so_the_dict_wins_then_remaps_then_raw_arguments(tmp_path):
    args = node_arguments({'rate': 50.0}, ['a.yaml', tmp_path / 'b.yaml'], {'input': 'x'},
                          ['--log-level', 'warn'])
    assert args == ['--params-file', 'a.yaml', '--params-file', str(tmp_path / 'b.yaml'),
                    '-p', 'rate:=50.0', '-r', 'input:=x', '--log-level', 'warn']


@pytest.mark.ros
def test_a_node_process_declares_every_rendered_value_as_given(domain_id, tmp_path):
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (TEST_DIR, env.get('PYTHONPATH')) if p)
    with NodeGraph(domain_id, str(tmp_path / 'logs'), env=env) as graph:
        echo = graph.start('parameter_echo', {n: v for n, (v, _) in VALUES.items()},
                           module='parameter_echo')
        assert echo.wait(60) == 0, echo.output()
        assert graph.processes['parameter_echo'] is echo and graph.ended() == [echo]
    line = next(x for x in echo.output().splitlines() if x.startswith('parameters: '))
    declared = json.loads(line[len('parameters: '):])
    assert set(declared) == set(VALUES)
    for name, (_given, wanted) in VALUES.items():
        kind, got = declared[name]
        if isinstance(wanted, float) and math.isnan(wanted):
            assert (kind, got) == ('DOUBLE', 'NaN'), name
            continue
        assert kind == expected_type(wanted), (name, kind, render_value(_given))
        assert got == wanted and (not isinstance(wanted, float)
                                  or math.copysign(1, got) == math.copysign(1, wanted)), \
            (name, got, render_value(_given))


@pytest.mark.ros
def test_the_graph_ends_its_processes_and_its_context(domain_id, tmp_path):
    from rclpy.node import Node
    graph = NodeGraph(domain_id, str(tmp_path / 'logs'))
    with graph:
        trajectory = graph.start('trajectory_node', {'case': 'fig36', 'rate': 100.0})
        listener = graph.add(Node, 'listener')
        assert graph.spin_until(lambda: 'trajectory_node' in listener.get_node_names(), 30.0)
        context = graph.context
    assert trajectory.poll() is not None and not context.ok()
