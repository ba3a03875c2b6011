"""
Every wrong parameter value refuses to start, wherever on the command line it is.

rcl keeps a parameter's first type and drops later values of another type without a word;
the nodes read the command line's sources themselves and refuse those values by name.
"""

import os

import pytest
from ros_graph import created_in_process

from twolink_dynamics.config_paths import case_file, robot_file
from twolink_dynamics.node_parameters import PACKAGE_PARAMETERS, RCLPY_PARAMETERS
from twolink_dynamics.ros.parameter_sources import (ParameterSourceError,
                                                    requested_parameters, unknown_keys)
from twolink_dynamics.tools import check_model, run_case


def write(path, text):
    path.write_text(text)
    return str(path)


def test_sources_are_read_in_order_and_the_last_wins(tmp_path):
    first = write(tmp_path / 'a.yaml', '/**:\n  ros__parameters:\n    m1: 2.0\n    m2: 3.0\n'
                  'other_node:\n  ros__parameters:\n    m1: 9.0\n')
    second = write(tmp_path / 'b.yaml', 'dynamics_node:\n  ros__parameters:\n'
                   '    m2: "heavy"\n    nested:\n      depth: 1\n')
    argv = ['prog', '--ros-args', '--params-file', first, '-r', 'x:=y', '--params-file',
            second, '-p', 'm1:=abc', '-p', 'other_node:g:=1.0', '--', 'positional']
    requested = requested_parameters(argv, 'dynamics_node')
    assert {k: v.value for k, v in requested.values.items()} == {
        'm1': 'abc', 'm2': 'heavy', 'nested.depth': 1}
    assert 'command line' in requested.values['m1'].source
    assert "b.yaml' (dynamics_node: m2)" in requested.values['m2'].source
    assert set(requested.shared_keys) == {'m1', 'm2'}
    lines = unknown_keys(requested, 'dynamics_node', declared={'m1', 'm2'})
    assert len(lines) == 1 and "'nested.depth' is not a parameter of dynamics_node" in lines[0]


@pytest.mark.parametrize('text, message', [
    (None, 'cannot be read'),
    ('/**:\n  ros__parameters:\n    m1: [1\n', r'is not valid YAML \(line 4\)'),
    ('m1: 1.0\n', 'is not a ROS 2 params file'),
])
def test_broken_params_files_are_one_line_errors(tmp_path, text, message):
    path = str(tmp_path / 'p.yaml') if text is None else write(tmp_path / 'p.yaml', text)
    with pytest.raises(ParameterSourceError, match=message):
        requested_parameters(['x', '--ros-args', '--params-file', path], 'dynamics_node')


def test_a_typo_in_a_shared_file_is_named_but_other_nodes_keys_are_not(tmp_path):
    path = write(tmp_path / 'p.yaml', '/**:\n  ros__parameters:\n    m_2: 7.0\n'
                 '    case: fig22\n    kp: [1.0, 2.0]\n')
    requested = requested_parameters(['x', '--ros-args', '--params-file', path],
                                     'dynamics_node')
    lines = unknown_keys(requested, 'dynamics_node', declared={'m1', 'm2'})
    assert len(lines) == 1 and "'m_2' is not a parameter of any twolink_dynamics node" in \
        lines[0]


BAD_LATER_VALUES = {
    'string after a file': (['-p', 'm1:=abc'], "'m1' must be a double", "gives 'abc'"),
    'comma decimal': (['-p', 'm2:=1,5'], "'m2' must be a double", "gives '1,5'"),
    'integer for a double': (['-p', 'd1:=2'], "'d1'", "'2' of type 'INTEGER'"),
    'empty list': (['-p', 'joint_names:=[]'], "'joint_names' is an empty list", ''),
    'missing file': (['--params-file', '/nonexistent/robot.yaml'], 'cannot be read', ''),
    'no :=': (['-p', 'm1'], '-p needs name:=value', ''),
}


@pytest.mark.ros
@pytest.mark.parametrize('case', sorted(BAD_LATER_VALUES))
def test_dynamics_node_refuses_a_wrong_value_anywhere(case, ros_graph):
    args, named, detail = BAD_LATER_VALUES[case]
    output = ros_graph.assert_refuses('dynamics_node', ['--params-file', robot_file(), *args],
                                      named)
    assert detail in output


@pytest.mark.ros
def test_a_later_params_file_with_a_wrong_type_refuses(ros_graph, tmp_path):
    heavy = write(tmp_path / 'heavy.yaml', '/**:\n  ros__parameters:\n    m1: "heavy"\n')
    ros_graph.assert_refuses('dynamics_node', ['--params-file', robot_file(),
                                               '--params-file', heavy], "'m1' must be a double")
    broken = write(tmp_path / 'broken.yaml', '/**:\n  ros__parameters:\n    rate: [1\n')
    ros_graph.assert_refuses('trajectory_node', ['--params-file', case_file('fig22'),
                                                 '--params-file', broken], 'not valid YAML')
    ros_graph.assert_refuses('trajectory_node', ['--params-file', case_file('fig22'),
                                                 '-p', 'rate:=fast'], "parameter 'rate'")


@pytest.mark.ros
def test_a_typo_in_a_shared_params_file_is_warned_about_once(domain_id, tmp_path):
    """The node starts (a shared file may hold other nodes' keys) and warns of the typo once."""
    typo = write(tmp_path / 'typo.yaml', '/**:\n  ros__parameters:\n    m_2: 7.0\n')
    args = ['--params-file', robot_file(), '--params-file', typo,
            '--params-file', case_file('fig22')]
    with created_in_process('dynamics_node', args, domain_id) as (node, output):
        assert node is not None, output
    assert output.count("'m_2' is not a parameter of any twolink_dynamics node") == 1, output
    assert 'case' not in output.split('is not a parameter')[0][-40:]


@pytest.mark.parametrize('tool', ['run_case', 'check_model'])
def test_tools_refuse_a_robot_file_with_an_unknown_key(tool, tmp_path, capsys):
    typo = write(tmp_path / 'typo.yaml', '/**:\n  ros__parameters:\n    m1: 1.0\n'
                 '    m_2: 7.0\n')
    if tool == 'run_case':
        code = run_case.main(['fig22', '--robot', typo, '--no-record'])
    else:
        code = check_model.main([typo])
    assert code == 2
    err = capsys.readouterr().err
    assert "unknown key(s) ['m_2']" in err and 'Traceback' not in err


REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
REFERENCE_BAG = os.path.join(REPO_ROOT,
                             'bags', 'fig22')
NODES = ['bag_player', 'bag_recorder', 'dynamics_node', 'effort_controller', 'sim_arm',
         'trajectory_annotator', 'trajectory_node']


@pytest.mark.parametrize('node_name', NODES)
def test_the_parameter_list_is_what_each_node_declares(node_name, domain_id, tmp_path):
    """PACKAGE_PARAMETERS, which the unknown-key warnings use, matches the nodes."""
    needs = {'trajectory_node': ['case:=fig22'], 'bag_player': [f'bag:={REFERENCE_BAG}'],
             'bag_recorder': [f'output:={tmp_path / "bag"}']}
    args = [t for value in needs.get(node_name, []) for t in ('-p', value)]
    with created_in_process(node_name, args, domain_id) as (node, output):
        assert node is not None, output
        declared = set(node.get_parameters_by_prefix('')) - set(RCLPY_PARAMETERS)
    if node_name == 'bag_recorder':
        declared -= {'bag'}            # it records every other parameter it is given
    assert declared == set(PACKAGE_PARAMETERS[node_name])
