"""Figures drawn from bags: files, PNG validity, and that the drawn data is the bag's."""

import json
import math
import struct

import numpy as np
import pytest
from twolink_dynamics.bag import BagReader, BagWriter, message_class, qos_profiles_yaml
from twolink_dynamics.plots.figures import (
    figure_plan, load_run, motion_vs_time, save_figures, torque_vs_angle, torque_vs_time,
)
from twolink_dynamics.tools.plot_bags import main

JS = 'sensor_msgs/msg/JointState'
T0 = 1_800_000_000_000_000_000
N = 51
PARTS = ('acc', 'cent', 'cor', 'grv')


def _header(stamp):
    return message_class('std_msgs/msg/Header')(
        stamp=message_class('builtin_interfaces/msg/Time')(sec=stamp // 10**9,
                                                           nanosec=stamp % 10**9),
        frame_id='')


def _known(i):
    """Known data of sample i: theta2 sweeps -30..70 deg; TOTAL2 peaks at +2.5 / -1.25."""
    theta2 = math.radians(-30.0 + 100.0 * i / (N - 1))
    parts = {'acc': 0.1 * i, 'cent': 0.0, 'cor': -0.01 * i, 'grv': 0.0}
    total2 = 2.5 if i == 17 else (-1.25 if i == 40 else 0.5)
    return theta2, parts, total2


def write_synthetic_bag(path, case='synthetic', joint_order=('joint1', 'joint2')):
    params = {'case': case, 'm1': 1.0, 'm2': 2.0, 'd1': 0.5, 'a2': 0.8, 'g': 9.8,
              'link1_axial_inertia': 0.0, 'rate': 50.0}
    with BagWriter(path, overwrite=True,
                   custom_data={'twolink_dynamics.parameters': json.dumps(params)}) as bag:
        bag.add_topic('/joint_setpoints', JS, qos_profiles_yaml(depth=2000))
        bag.add_topic('/feedforward_effort', JS, qos_profiles_yaml(depth=2000))
        for part in PARTS:
            bag.add_topic(f'/feedforward_effort/{part}', JS, qos_profiles_yaml(depth=2000))
        for i in range(N):
            stamp = T0 + i * 20_000_000
            theta2, parts, total2 = _known(i)
            values = {'joint1': (0.01 * i, 0.5), 'joint2': (theta2, -1.0)}
            names = list(joint_order)
            bag.write_message('/joint_setpoints', stamp + 1000, message_class(JS)(
                header=_header(stamp), name=names,
                position=np.array([values[n][0] for n in names]),
                velocity=np.array([values[n][1] for n in names]), effort=np.zeros(0)))
            efforts = {'joint1': 0.3, 'joint2': total2}
            bag.write_message('/feedforward_effort', stamp + 2000, message_class(JS)(
                header=_header(stamp), name=names, position=np.zeros(0),
                velocity=np.zeros(0), effort=np.array([efforts[n] for n in names])))
            for part in PARTS:
                bag.write_message(f'/feedforward_effort/{part}', stamp + 3000, message_class(JS)(
                    header=_header(stamp), name=['joint1', 'joint2'], position=np.zeros(0),
                    velocity=np.zeros(0), effort=np.array([0.0, parts[part]])))
    return path


def png_size(path):
    with open(path, 'rb') as stream:
        head = stream.read(24)
    assert head[:8] == b'\x89PNG\r\n\x1a\n' and head[12:16] == b'IHDR'
    return struct.unpack('>II', head[16:24])


def test_known_torque_extremes_are_drawn(tmp_path):
    # Joint order in the messages reversed: the reader must map values by joint name.
    run = load_run(write_synthetic_bag(tmp_path / 'syn', joint_order=('joint2', 'joint1')))
    assert run.joint_names == ['joint2', 'joint1']
    run = load_run(write_synthetic_bag(tmp_path / 'syn'))
    assert run.moving_joint == 1
    fig = torque_vs_time(run, 1)
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ['ACC', 'CENT', 'COR', 'GRV', 'TOTAL']
    total = ax.get_lines()[4]
    assert max(total.get_ydata()) == 2.5 and min(total.get_ydata()) == -1.25
    assert total.get_xdata()[17] == pytest.approx(17 * 0.02)
    assert max(ax.get_lines()[0].get_ydata()) == pytest.approx(0.1 * (N - 1))
    assert 'N·m' in ax.get_ylabel() and 't [s]' == ax.get_xlabel()
    assert 'synthetic' in ax.get_title() and 'm2 = 2 kg' in ax.get_title()
    fig = torque_vs_angle(run, 1)
    ax = fig.axes[0]
    x, y = ax.get_lines()[4].get_xdata(), ax.get_lines()[4].get_ydata()
    assert x[int(np.argmax(y))] == pytest.approx(-30.0 + 100.0 * 17 / (N - 1))   # degrees
    assert 'deg' in ax.get_xlabel()
    assert ax.get_legend() is not None
    fig = motion_vs_time(run, 1, 'velocity')
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), math.degrees(-1.0))
    fig = motion_vs_time(run, 0, 'acceleration')   # backward difference of a constant speed
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), 0.0, atol=1e-9)
    with pytest.raises(ValueError):
        motion_vs_time(run, 0, 'jerk')


def test_save_figures_writes_valid_pngs(tmp_path):
    run = load_run(write_synthetic_bag(tmp_path / 'syn'))
    written = save_figures(run, tmp_path / 'out')
    assert len(written) == 10
    for spec, path in written:
        assert spec.filename.startswith('syn_')
        assert png_size(path) == (640, 480)
        assert 5_000 < path_size(path) < 200_000


def path_size(path):
    import os
    return os.path.getsize(path)


def test_reference_bag_figures_named_after_the_paper():
    run = load_run('bags/fig22')
    names = [s.filename for s in figure_plan(run)]
    assert names[:4] == ['fig22_tau1_vs_theta1.png', 'fig23_tau1_vs_t.png',
                         'fig24_tau2_vs_theta1.png', 'fig25_tau2_vs_t.png']
    assert 'run-fig22_theta2_vs_t.png' in names
    fig05 = [s.filename for s in figure_plan(load_run('bags/fig05'))]
    assert fig05[:5] == ['fig05_tau2_vs_theta2.png', 'fig06_tau2_vs_t.png',
                         'fig07_qdd2_vs_t.png', 'fig08_qd2_vs_t.png', 'fig09_theta2_vs_t.png']
    # The TOTAL line of Fig. 22 holds exactly the efforts recorded in the bag.
    with BagReader('bags/fig22') as reader:
        efforts = [m.msg.effort[0] for m in reader.messages(['/feedforward_effort'])]
    line = torque_vs_angle(run, 0).axes[0].get_lines()[4]
    assert max(line.get_ydata()) == max(efforts) and min(line.get_ydata()) == min(efforts)
    assert min(line.get_xdata()) == pytest.approx(-45.0) and max(line.get_xdata()) == \
        pytest.approx(45.0)


def test_plot_bags_cli(tmp_path, capsys):
    folder = tmp_path / 'bags'
    write_synthetic_bag(folder / 'a')
    write_synthetic_bag(folder / 'b', case='fig10')
    assert main([str(folder), '--output', str(tmp_path / 'out')]) == 0
    out = capsys.readouterr().out
    assert '[1/2] a: 10 figures' in out and '[2/2] b: 10 figures' in out
    assert (tmp_path / 'out' / 'a' / 'a_tau2_vs_theta2.png').is_file()
    # Case fig10 names the paper's Figs. 10-12 (moving joint 1 by the case table).
    assert (tmp_path / 'out' / 'b' / 'fig10_tau1_vs_theta1.png').is_file()
    assert (tmp_path / 'out' / 'b' / 'fig12_tau2_vs_t.png').is_file()
    assert main([str(folder / 'a'), '--output', str(tmp_path / 'one')]) == 0
    assert (tmp_path / 'one' / 'a_tau1_vs_t.png').is_file()
    capsys.readouterr()
    assert main([str(tmp_path / 'nothing'), '--output', str(tmp_path / 'x')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'nothing' in err
