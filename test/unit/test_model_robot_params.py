"""Check loading, validation and writing of the robot parameters."""

import math
from pathlib import Path

import pytest

from twolink_dynamics.model.robot_params import (
    dump_robot_params, load_robot_params, robot_params_from_mapping, RobotParams,
    RobotParamsError)

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
PAPER_ROBOT = PACKAGE_ROOT / 'config' / 'paper_robot.yaml'
NAMES = ('m1', 'm2', 'd1', 'a2', 'g', 'link1_axial_inertia')


def _write(tmp_path, text, name='robot.yaml'):
    path = tmp_path / name
    path.write_text(text, encoding='utf-8')
    return str(path)


def _ros_params(values):
    lines = ['/**:', '  ros__parameters:'] + [f'    {k}: {v}' for k, v in values.items()]
    return '\n'.join(lines) + '\n'


def test_paper_robot_file():
    """config/paper_robot.yaml: m1 = m2 = 1 kg, d1 = a2 = 1 m, g = 9.80665, i1 = 1/3."""
    params = load_robot_params(str(PAPER_ROBOT))
    assert (params.m1, params.m2, params.d1, params.a2) == (1.0, 1.0, 1.0, 1.0)
    assert params.g == 9.80665
    assert params.link1_axial_inertia == 0.0
    assert params.i1 == pytest.approx(1.0 / 3.0, rel=1e-15)
    assert params == RobotParams()


def test_i1_uses_the_axial_inertia_when_given():
    """i1 is link1_axial_inertia when > 0, else m1 d1^2 / 3 (rod about its end)."""
    assert RobotParams(m1=3.0, d1=0.5).i1 == pytest.approx(0.25, rel=1e-15)
    assert RobotParams(m1=3.0, d1=0.5, link1_axial_inertia=0.7).i1 == 0.7


def test_flat_yaml_and_node_section(tmp_path):
    """A flat mapping and a section named after the node load as well as '/**'."""
    flat = _write(tmp_path, 'm1: 2\nm2: 0.5\nd1: 0.3\na2: 0.9\ng: 1.62\n', 'flat.yaml')
    params = load_robot_params(flat)
    assert (params.m1, params.m2, params.d1, params.a2, params.g) == (2.0, 0.5, 0.3, 0.9, 1.62)
    assert isinstance(params.m1, float)
    node = _write(tmp_path, 'dynamics_node:\n  ros__parameters:\n    m2: 4.0\n'
                  '    rate: 100.0\n', 'node.yaml')
    params = load_robot_params(node)
    assert params.m2 == 4.0 and params.m1 == 1.0


def test_other_node_parameters_are_ignored_in_a_file(tmp_path):
    """Keys of other node parameters in a params file do not disturb the robot's."""
    path = _write(tmp_path, _ros_params({'m1': 2.0, 'joint_names': '[a, b]', 'rate': 50}))
    assert load_robot_params(path).m1 == 2.0


@pytest.mark.parametrize('name', NAMES)
@pytest.mark.parametrize('value', [
    -1.0, math.nan, math.inf, -math.inf, '1.0', True, False, None, [1.0]])
def test_invalid_values_are_refused_naming_the_parameter(name, value):
    """Negative, NaN, infinite, string, bool, None and list values name the parameter."""
    with pytest.raises(RobotParamsError, match=name):
        RobotParams(**{name: value})
    with pytest.raises(RobotParamsError, match=name):
        robot_params_from_mapping({name: value})


@pytest.mark.parametrize('name', ['m1', 'm2', 'd1', 'a2'])
def test_zero_mass_or_length_is_refused(name):
    """Masses and lengths must be > 0."""
    with pytest.raises(RobotParamsError, match=name):
        RobotParams(**{name: 0.0})
    with pytest.raises(RobotParamsError, match=name):
        RobotParams(**{name: 0})


def test_zero_gravity_and_axial_inertia_are_allowed():
    """Zero g (no gravity) and link1_axial_inertia = 0 (paper's default) are valid."""
    params = RobotParams(g=0.0, link1_axial_inertia=0.0)
    assert params.g == 0.0 and params.i1 == pytest.approx(1.0 / 3.0)


@pytest.mark.parametrize('name, text', [
    ('m1', '-1.0'), ('m2', '0.0'), ('d1', '.nan'), ('a2', '.inf'), ('g', '-.inf'),
    ('link1_axial_inertia', '-0.1'), ('m1', "'1.0'"), ('a2', 'true'), ('d1', 'null'),
    ('g', 'abc'), ('m2', '[1.0]'),
])
def test_invalid_values_in_a_file_name_the_parameter(tmp_path, name, text):
    """The same checks apply to values read from a params file."""
    path = _write(tmp_path, _ros_params({name: text}))
    with pytest.raises(RobotParamsError, match=name):
        load_robot_params(path)


@pytest.mark.parametrize('key', ['m3', 'mass', 'M1', 'link1_axial_inertia_'])
def test_unknown_key_is_refused(key):
    """An unknown key of a mapping is refused, naming the key."""
    with pytest.raises(RobotParamsError, match=key):
        robot_params_from_mapping({'m1': 1.0, key: 1.0})


def test_not_a_mapping_is_refused(tmp_path):
    """A mapping is required, both in code and in a file."""
    with pytest.raises(RobotParamsError):
        robot_params_from_mapping([('m1', 1.0)])
    with pytest.raises(RobotParamsError):
        load_robot_params(_write(tmp_path, '- 1.0\n- 2.0\n'))
    with pytest.raises(RobotParamsError):
        load_robot_params(_write(tmp_path, 'rate: 10.0\n', 'none.yaml'))


def test_broken_and_missing_files(tmp_path):
    """Invalid YAML and an unreadable file give RobotParamsError naming the file."""
    broken = _write(tmp_path, '/**:\n  ros__parameters:\n    m1: [1.0\n    m2: 1.0\n')
    with pytest.raises(RobotParamsError, match='YAML'):
        load_robot_params(broken)
    missing = str(tmp_path / 'missing.yaml')
    with pytest.raises(RobotParamsError, match='missing.yaml'):
        load_robot_params(missing)
    with pytest.raises(RobotParamsError):
        load_robot_params(str(tmp_path))


def test_error_is_a_value_error():
    """Callers catching ValueError also catch RobotParamsError."""
    assert issubclass(RobotParamsError, ValueError)


@pytest.mark.parametrize('params', [
    RobotParams(),
    RobotParams(m1=0.1 + 0.2, m2=0.004, d1=123456.789, a2=2.0 / 3.0, g=0.0,
                link1_axial_inertia=math.pi),
    RobotParams(m1=7, m2=3, d1=2, a2=5, g=10, link1_axial_inertia=1),
])
def test_dump_round_trips(tmp_path, params):
    """dump_robot_params writes a ROS 2 params file that loads back to equal parameters."""
    path = str(tmp_path / 'dumped.yaml')
    text = dump_robot_params(params, path, comment='first line\n\nthird line')
    assert Path(path).read_text(encoding='utf-8') == text
    assert text.startswith('# first line\n#\n# third line\n/**:\n  ros__parameters:\n')
    loaded = load_robot_params(path)
    assert loaded == params
    for name in NAMES:
        assert getattr(loaded, name) == getattr(params, name)
    assert dump_robot_params(loaded) == dump_robot_params(params)


@pytest.mark.parametrize('params', [
    RobotParams(m2=1e-5),
    RobotParams(link1_axial_inertia=2e-06),
    RobotParams(d1=1e16),
])
def test_dump_round_trips_values_printed_in_exponent_notation(tmp_path, params):
    """Values whose repr has an exponent but no '.' (1e-05, 1e+16) load back as numbers."""
    path = str(tmp_path / 'dumped.yaml')
    dump_robot_params(params, path)
    assert load_robot_params(path) == params


def test_exponent_floats_without_a_dot_load_as_rcl_reads_them(tmp_path):
    """Read 1e-5 as a double, as ROS 2 does (plain PyYAML would read it as a string)."""
    path = tmp_path / 'robot.yaml'
    path.write_text('/**:\n  ros__parameters:\n    m2: 1e-5\n    payload_mass: 2E+1\n'
                    "    a2: '1.0'\n")
    with pytest.raises(RobotParamsError, match="'a2'"):
        load_robot_params(str(path))      # a quoted value stays a string and is refused
    path.write_text('/**:\n  ros__parameters:\n    m2: 1e-5\n    payload_mass: 2E+1\n')
    params = load_robot_params(str(path))
    assert params.m2 == 1e-5 and params.payload_mass == 20.0
