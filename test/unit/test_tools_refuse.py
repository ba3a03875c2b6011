"""
Tools that find nothing say so, and partial bags are shown as such.

plot_bags and report on bags that lack the topics a figure needs exit 2 with one line naming
what is missing; a bag marked partial in its custom_data is named PARTIAL by plot_bags,
report and bag_tools info; run_case refuses an unwritable --output and bag_recorder an empty
topic list with exit 2 and one line, no traceback.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from twolink_dynamics.bag import BagWriter, message_class, qos_profiles_yaml
from twolink_dynamics.bag.completeness import NOT_CLOSED, verdict_marks
from twolink_dynamics.ros.processes import isolated_env
from twolink_dynamics.tools import bag_tools, plot_bags, report

JS = 'sensor_msgs/msg/JointState'
TORQUE_TOPICS = ['/feedforward_effort', '/feedforward_effort/acc', '/feedforward_effort/cent',
                 '/feedforward_effort/cor', '/feedforward_effort/grv']
T0 = 1_700_000_000_000_000_000


def _joint_state(stamp, position=(), velocity=(), effort=()):
    header = message_class('std_msgs/msg/Header')(
        stamp=message_class('builtin_interfaces/msg/Time')(sec=stamp // 10**9,
                                                           nanosec=stamp % 10**9),
        frame_id='')
    return message_class(JS)(header=header, name=['joint1', 'joint2'],
                             position=np.array(position, dtype=float),
                             velocity=np.array(velocity, dtype=float),
                             effort=np.array(effort, dtype=float))


def write_bag(path, topics, custom_data=None, samples=21):
    """Write a bag with JointState ``topics`` (setpoints and/or torques) of ``samples``."""
    params = {'case': 'fig36', 'm1': 1.0, 'm2': 1.0, 'd1': 1.0, 'a2': 1.0, 'g': 9.80665,
              'link1_axial_inertia': 0.0, 'rate': 20.0}
    custom = {'twolink_dynamics.parameters': json.dumps(params), **(custom_data or {})}
    with BagWriter(path, custom_data=custom) as bag:
        for topic in topics:
            bag.add_topic(topic, JS, qos_profiles_yaml())
        for k in range(samples):
            stamp = T0 + k * 50_000_000
            for topic in topics:
                if topic == '/joint_setpoints':
                    msg = _joint_state(stamp, (0.01 * k, -0.02 * k), (0.2, -0.4))
                else:
                    msg = _joint_state(stamp, effort=(0.1 * k, 1.0 - 0.05 * k))
                bag.write_message(topic, stamp + 1000, msg)
    return str(path)


def pngs(folder):
    return [f for _, _, files in os.walk(folder) for f in files if f.endswith('.png')]


@pytest.mark.parametrize('topics, named', [
    (['/joint_setpoints'], '/feedforward_effort'),
    (TORQUE_TOPICS, '/joint_setpoints or /joint_states'),
    (['/joint_setpoints', '/feedforward_effort'], '/feedforward_effort/acc'),
])
def test_plot_bags_and_report_refuse_a_bag_without_the_topics(topics, named, tmp_path,
                                                              capsys):
    bag = write_bag(tmp_path / 'bags' / 'some', topics)
    assert plot_bags.main([bag, '--output', str(tmp_path / 'png')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and named in err and 'has no messages on' in err, err
    assert not pngs(tmp_path / 'png')
    output = tmp_path / 'site' / 'REPORT.md'
    assert report.main([str(tmp_path / 'bags'), '--output', str(output)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and named in err, err
    assert not output.exists() and not pngs(tmp_path / 'site')


def test_an_empty_topic_counts_as_missing(tmp_path, capsys):
    bag = write_bag(tmp_path / 'empty', ['/joint_setpoints'] + TORQUE_TOPICS, samples=0)
    assert plot_bags.main([bag, '--output', str(tmp_path / 'png')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and '/joint_setpoints' in err and '/feedforward_effort' in err


def test_partial_bag_is_shown_by_every_tool(tmp_path, capsys):
    reason = 'recording interrupted before the run ended: 21 of 601 samples'
    bag = write_bag(tmp_path / 'bags' / 'cut', ['/joint_setpoints'] + TORQUE_TOPICS,
                    verdict_marks('false', reason))
    assert plot_bags.main([bag, '--output', str(tmp_path / 'png')]) == 0
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and f'bag is PARTIAL: {reason}' in err, err
    assert pngs(tmp_path / 'png')
    output = tmp_path / 'REPORT.md'
    assert report.main([str(tmp_path / 'bags'), '--output', str(output)]) == 0
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and f'bag is PARTIAL: {reason}' in err, err
    assert f'`cut`: bag is PARTIAL: {reason}' in output.read_text(encoding='utf-8')
    assert bag_tools.main(['info', bag]) == 0
    out = capsys.readouterr().out
    assert [line for line in out.splitlines() if 'PARTIAL' in line] == \
        [f'bag is PARTIAL: {reason}'], out
    assert 'twolink_dynamics.complete: false' in out  # and the custom_data itself


def test_bag_tools_info_says_complete_and_never_closed(tmp_path, capsys):
    complete = write_bag(tmp_path / 'whole', ['/joint_setpoints'], verdict_marks('true'))
    assert bag_tools.main(['info', complete]) == 0
    out = capsys.readouterr().out
    assert 'complete:     yes' in out and 'PARTIAL' not in out
    opened = write_bag(tmp_path / 'open', ['/joint_setpoints'], verdict_marks('false', NOT_CLOSED))
    assert bag_tools.main(['info', opened]) == 0
    assert 'bag is PARTIAL: the recorder never closed the bag' in capsys.readouterr().out


def test_run_case_refuses_an_unwritable_output(tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    result = subprocess.run(
        [sys.executable, '-m', 'twolink_dynamics.tools.run_case', 'fig36', '--output',
         str(blocker / 'bags')], env=isolated_env(None), capture_output=True, text=True,
        timeout=120)
    assert result.returncode == 2, result
    assert 'Traceback' not in result.stderr and result.stderr.count('\n') == 1, result.stderr
    assert '--output' in result.stderr and str(blocker / 'bags') in result.stderr
