"""
Figures, report and compare on a URDF arm's bags (6 joints), and the robot each bag names.

The UR5 bag is written with the package's writer from the URDF model's own split (as
dynamics_node publishes it); every number checked is read back from the bag's messages
independently of the figure and report code.
"""

import hashlib
import json
import os
import re
import shutil

import numpy as np
import pytest
from twolink_dynamics.analysis.bag_comparison import compare_bags
from twolink_dynamics.bag import BagReader, BagWriter, message_class
from twolink_dynamics.bag import qos_profiles_yaml
from twolink_dynamics.model.torque_split import PARTS
from twolink_dynamics.model.urdf_model import UrdfChainModel
from twolink_dynamics.plots.figures import draw, figure_plan, load_run
from twolink_dynamics.plots.robot_identity import (
    bag_robot, PARAMETERS_KEY, ROBOT_KEY, robot_record, same_robot,
)
from twolink_dynamics.tools import bag_tools, plot_bags, report
from urdf_references import robot_path

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
BAGS = os.path.join(REPO_ROOT, 'bags')
UR5 = robot_path('ur_description/urdf/ur5_robot.urdf')
JS = 'sensor_msgs/msg/JointState'
T0 = 1_800_000_000_000_000_000
START = np.array([0.0, -1.2, 1.0, -0.5, 0.3, 0.0])
GOAL = np.array([1.0, -0.4, 1.8, 0.5, -0.6, 1.5])     # joint 6 travels the most
TOPICS = {'total': '/feedforward_effort', 'acc': '/feedforward_effort/acc',
          'cent': '/feedforward_effort/cent', 'cor': '/feedforward_effort/cor',
          'grv': '/feedforward_effort/grv'}


def _header(stamp):
    return message_class('std_msgs/msg/Header')(
        stamp=message_class('builtin_interfaces/msg/Time')(sec=stamp // 10**9,
                                                           nanosec=stamp % 10**9),
        frame_id='')


def write_run_bag(path, model, start, goal, parameters, duration=1.5, rate=100.0,
                  robot=None):
    """Write a run of a quintic motion, torques from ``model``, as run_case records one."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    s = t / duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    speed = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    travel = np.asarray(goal) - np.asarray(start)
    q = start + shape[:, None] * travel
    qd = speed[:, None] * travel
    qdd = np.zeros_like(qd)
    qdd[1:] = np.diff(qd, axis=0) * rate
    split = model.split(q, qd, qdd)
    names = list(model.joint_names)
    custom = {PARAMETERS_KEY: json.dumps({**parameters, 'rate': rate})}
    if robot is not None:
        custom[ROBOT_KEY] = json.dumps(robot)
    with BagWriter(path, overwrite=True, custom_data=custom) as bag:
        for topic in ['/joint_setpoints', *TOPICS.values()]:
            bag.add_topic(topic, JS, qos_profiles_yaml(depth=2000))
        for k, stamp in enumerate(T0 + (t * 1e9).round().astype(np.int64)):
            stamp = int(stamp)
            bag.write_message('/joint_setpoints', stamp, message_class(JS)(
                header=_header(stamp), name=names, position=q[k], velocity=qd[k],
                effort=np.zeros(0)))
            for part, topic in TOPICS.items():
                bag.write_message(topic, stamp, message_class(JS)(
                    header=_header(stamp), name=names, position=np.zeros(0),
                    velocity=np.zeros(0), effort=getattr(split, part)[k]))
    return str(path)


def bag_efforts(path):
    """Return part -> (N, n) efforts and the joint names, read straight from the messages."""
    efforts, names = {}, None
    with BagReader(path) as reader:
        for part, topic in TOPICS.items():
            messages = [m.msg for m in reader.messages([topic])]
            names = list(messages[0].name)
            efforts[part] = np.array([m.effort for m in messages])
    return efforts, names


@pytest.fixture(scope='module')
def ur5_bag(tmp_path_factory):
    """Write a 6-joint UR5 bag whose custom_data names its URDF as bag_recorder does."""
    folder = tmp_path_factory.mktemp('ur5')
    parameters = {'robot_description_file': UR5}
    return write_run_bag(folder / 'ur5_reach', UrdfChainModel.from_urdf_file(UR5), START,
                         GOAL, parameters, robot=robot_record(parameters))


def test_the_bag_names_its_urdf_by_sha256(ur5_bag):
    with BagReader(ur5_bag) as reader:
        robot = bag_robot(reader.custom_data)
    with open(UR5, 'rb') as stream:
        digest = hashlib.sha256(stream.read()).hexdigest()
    assert robot.model == 'urdf' and robot.record['sha256'] == digest
    assert robot.record['robot_description_file'] == os.path.abspath(UR5)
    assert robot.record['name'] == 'ur5' and 'sha256 ' + digest[:12] in robot.text
    # Reference bags name no robot: the paper arm of their recorded parameters.
    with BagReader(os.path.join(BAGS, 'fig22')) as reader:
        paper = bag_robot(reader.custom_data)
    assert paper.model == 'paper_arm' and paper.record['parameters']['m1'] == 1.0
    assert 'paper arm: m1 = 1 kg' in paper.text
    assert not bag_robot({}).known and same_robot(bag_robot({}), robot)


def test_six_joint_figures_have_one_panel_per_joint(ur5_bag):
    run = load_run(ur5_bag)
    assert len(run.joint_names) == 6 and run.moving_joint == 5
    plan = figure_plan(run)
    assert [s.filename for s in plan] == [
        'ur5_reach_tau_vs_theta6.png', 'ur5_reach_tau_vs_t.png', 'ur5_reach_theta_vs_t.png',
        'ur5_reach_qd_vs_t.png', 'ur5_reach_qdd_vs_t.png']
    efforts, names = bag_efforts(ur5_bag)
    for spec in plan:
        fig = draw(run, spec)
        assert len(fig.axes) == 6
        assert [ax.get_title() for ax in fig.axes] == [
            f'joint {k + 1}: {n}' for k, n in enumerate(names)]
        assert 'URDF "ur5"' in fig.get_suptitle()
        if spec.kind not in ('angle', 'time'):
            continue
        for joint, ax in enumerate(fig.axes):
            lines = ax.get_lines()
            assert [line.get_label() for line in lines] == ['ACC', 'CENT', 'COR', 'GRV',
                                                            'TOTAL']
            for part, line in zip(PARTS, lines):
                np.testing.assert_array_equal(line.get_ydata(), efforts[part][:, joint])
        if spec.kind == 'angle':       # against the angle of joint 6, in degrees
            np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_xdata()[[0, -1]],
                                       np.degrees([START[5], GOAL[5]]), atol=1e-9)


def test_plot_bags_draws_five_panel_figures(ur5_bag, tmp_path, capsys):
    assert plot_bags.main([ur5_bag, '--output', str(tmp_path / 'out'), '--dpi', '30']) == 0
    assert 'ur5_reach: 5 figures' in capsys.readouterr().out
    assert sorted(os.listdir(tmp_path / 'out')) == sorted(
        s.filename for s in figure_plan(load_run(ur5_bag)))


def _table_rows(text, first_header):
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(first_header))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith('|'):
            break
        rows.append([cell.strip() for cell in line.strip('|').split('|')])
    return lines[start], rows


def test_report_of_a_urdf_arm_has_n_joint_peaks_and_no_checks(ur5_bag, tmp_path, capsys):
    folder = tmp_path / 'bags'
    shutil.copytree(ur5_bag, folder / 'ur5_reach')
    output = tmp_path / 'REPORT.md'
    assert report.main([str(folder), '--output', str(output), '--dpi', '30']) == 0
    assert "observations: none (no bag of the paper's cases)" in capsys.readouterr().out
    text = output.read_text(encoding='utf-8')
    assert "Not checked: no bag here is one of the paper's cases" in text
    assert '**PASS**' not in text and '**SKIP**' not in text
    efforts, names = bag_efforts(ur5_bag)
    header, rows = _table_rows(text, '| bag | case | part |')
    assert header == '| bag | case | part | ' + ' | '.join(
        f'τ{k + 1} {n}' for k, n in enumerate(names)) + ' |'
    assert [row[2] for row in rows] == ['ACC', 'CENT', 'COR', 'GRV', 'TOTAL']
    for row, part in zip(rows, PARTS):
        assert row[:2] == ['ur5_reach', '-']
        np.testing.assert_allclose([float(c) for c in row[3:]],
                                   np.max(np.abs(efforts[part]), axis=0), rtol=5e-4)
    assert 'URDF "ur5" (sha256 ' in text
    images = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', text)
    assert len(images) == 5 and all(os.path.isfile(tmp_path / i) for i in images)


def test_report_of_a_mixed_folder_checks_only_the_paper_cases(ur5_bag, tmp_path, capsys):
    folder = tmp_path / 'bags'
    shutil.copytree(ur5_bag, folder / 'ur5_reach')
    shutil.copytree(os.path.join(BAGS, 'fig36'), folder / 'fig36')
    output = tmp_path / 'REPORT.md'
    assert report.main([str(folder), '--output', str(output), '--dpi', '30']) == 0
    assert 'observations: 1 PASS, 0 FAIL, 9 SKIP' in capsys.readouterr().out
    text = output.read_text(encoding='utf-8')
    assert re.search(r'\| Figs\. 7-9 \(all runs\) \|.*fig36 30/15 \|.*\*\*PASS\*\*', text)
    assert 'ur5_reach' not in text.split('## Peak')[0]       # not in the checks
    _, two = _table_rows(text, '| bag | case | ACC τ1 |')
    assert [row[:2] for row in two] == [['fig36', 'fig36']]
    _, six = _table_rows(text, '| bag | case | part |')
    assert len(six) == 5 and len(six[0]) == 3 + 6


def test_compare_refuses_bags_of_different_robots(ur5_bag, tmp_path, capsys):
    fig22 = os.path.join(BAGS, 'fig22')
    assert bag_tools.main(['compare', ur5_bag, fig22]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('bag_tools: error: the bags are of '
                                                   'different robots')
    assert 'URDF "ur5"' in err and 'paper arm: m1 = 1 kg' in err
    assert '--allow-different-robots' in err
    # Told to, it compares them (no common topic values: exceeded, exit 1, not refused).
    assert bag_tools.main(['compare', ur5_bag, fig22, '--allow-different-robots']) == 1
    out = capsys.readouterr().out
    assert 'different robots: compared because of --allow-different-robots' in out


def test_compare_of_one_robot_pairs_all_six_joints(ur5_bag, tmp_path, capsys):
    copy = shutil.copytree(ur5_bag, tmp_path / 'copy')
    assert bag_tools.main(['compare', ur5_bag, str(copy)]) == 0
    assert 'robot: URDF "ur5"' in capsys.readouterr().out
    result = compare_bags(ur5_bag, copy)
    efforts, names = bag_efforts(ur5_bag)
    assert set(result.topics['/feedforward_effort'].fields['effort']) == set(names)
    # The same URDF text elsewhere is the same robot; one changed mass is another.
    text = open(UR5, encoding='utf-8').read()
    moved = tmp_path / 'elsewhere.urdf'
    moved.write_text(text, encoding='utf-8')
    heavier = tmp_path / 'heavier.urdf'
    heavier.write_text(text.replace('<mass value="3.7"/>', '<mass value="3.8"/>', 1),
                       encoding='utf-8')
    assert heavier.read_text(encoding='utf-8') != text
    for urdf, code in ((moved, 0), (heavier, 2)):
        parameters = {'robot_description_file': str(urdf)}
        other = write_run_bag(tmp_path / urdf.stem, UrdfChainModel.from_urdf_file(UR5),
                              START, GOAL, parameters, robot=robot_record(parameters))
        assert bag_tools.main(['compare', ur5_bag, other]) == code, urdf
    assert 'heavier.urdf' in capsys.readouterr().err


def test_compare_of_paper_arms_compares_their_parameters(tmp_path, capsys):
    fig36 = os.path.join(BAGS, 'fig36')
    assert bag_tools.main(['compare', fig36, fig36]) == 0
    assert capsys.readouterr().out.startswith('robot: paper arm: m1 = 1 kg')
    with BagReader(fig36) as reader:
        parameters = json.loads(reader.custom_data[PARAMETERS_KEY])
    for change, code in (({}, 0), ({'link1_axial_inertia': 1.0 / 3.0}, 0),
                         ({'m2': 2.0}, 2), ({'payload_mass': 0.5}, 2)):
        bag = shutil.copytree(fig36, tmp_path / f'b{len(os.listdir(tmp_path))}')
        _set_custom_data(bag, {**parameters, **change})
        assert bag_tools.main(['compare', fig36, str(bag)]) == code, change
    assert 'm2 = 2 kg' in capsys.readouterr().err


def _set_custom_data(bag, parameters):
    """Rewrite a copied bag's recorded parameters (metadata.yaml) and robot record."""
    import yaml
    path = os.path.join(bag, 'metadata.yaml')
    with open(path, encoding='utf-8') as stream:
        metadata = yaml.safe_load(stream)
    custom = metadata['rosbag2_bagfile_information']['custom_data']
    custom[PARAMETERS_KEY] = json.dumps(parameters)
    custom[ROBOT_KEY] = json.dumps(robot_record(parameters))
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(metadata, stream)
