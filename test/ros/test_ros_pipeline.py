"""
End to end through the real ROS graph: trajectory_node and dynamics_node as processes.

Every sample must arrive, stamped start + k / rate exactly, and every part must equal the
closed form (2.39)/(2.40) evaluated on the setpoint that produced it.
"""

import numpy as np
import pytest
from stamped_messages import stamp_ns

from twolink_dynamics.config_paths import robot_file
from twolink_dynamics.model.bang_bang_profile import bang_bang_profile
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import load_robot_params
from twolink_dynamics.model.torque_split import PARTS, torque_split
from twolink_dynamics.nodes.dynamics_node import PART_TOPICS
from twolink_dynamics.tools.run_case import format_peak_table, peak_table, run_case


def check_run(run, rate, input_topic):
    """Check counts, stamps, setpoints and every torque part of a completed run."""
    case = PAPER_CASES[run.case]
    n = int(round(case.duration * rate))
    assert run.expected == n + 1
    setpoints = run.messages['joint_setpoints']
    trajectory = run.messages['joint_setpoint_trajectory']
    assert len(setpoints) == len(trajectory) == n + 1
    stamps = np.array([stamp_ns(m) for m in setpoints])
    step_ns = round(1e9 / rate)
    np.testing.assert_array_equal(stamps - stamps[0], np.arange(n + 1) * step_ns)
    assert [stamp_ns(m) for m in trajectory] == stamps.tolist()

    t = (stamps - stamps[0]) * 1e-9
    profile = bang_bang_profile(t, case.start_positions, case.goal_positions, case.duration)
    q = np.array([m.position for m in setpoints])
    qd = np.array([m.velocity for m in setpoints])
    np.testing.assert_allclose(q, profile.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd, profile.qd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(q[-1], case.goal_positions, rtol=0, atol=1e-12)
    qdd_exact = np.array([m.points[0].accelerations for m in trajectory])
    np.testing.assert_allclose(qdd_exact, profile.qdd, rtol=0, atol=1e-12)

    if input_topic == 'joint_states':
        # Backward difference of the sampled velocity; 0 on the first sample of the stream.
        qdd = np.vstack([np.zeros(2), np.diff(qd, axis=0) / np.diff(t)[:, None]])
        np.testing.assert_allclose(qdd[1:], profile.qdd[1:], rtol=0, atol=1e-9)
    else:
        qdd = qdd_exact
    expected = torque_split(load_robot_params(robot_file()), q, qd, qdd)

    by_stamp = {}
    for part in PARTS:
        msgs = run.messages[PART_TOPICS[part]]
        assert len(msgs) == n + 1, f'{part}: {len(msgs)} of {n + 1} samples arrived'
        assert [stamp_ns(m) for m in msgs] == stamps.tolist()
        assert all(list(m.name) == ['joint1', 'joint2'] for m in msgs)
        by_stamp[part] = np.array([m.effort for m in msgs])
        np.testing.assert_allclose(by_stamp[part], getattr(expected, part), rtol=0, atol=1e-9,
                                   err_msg=f'part {part}')
    parts_sum = sum(by_stamp[p] for p in ('acc', 'cent', 'cor', 'grv'))
    np.testing.assert_allclose(by_stamp['total'], parts_sum, rtol=0, atol=1e-12)
    return expected


@pytest.mark.ros
@pytest.mark.parametrize('case', ['fig22', 'fig05'])
@pytest.mark.parametrize('input_topic', ['joint_states', 'joint_trajectory'])
def test_paper_case_through_the_graph(case, input_topic, domain_id, tmp_path):
    run = run_case(case, robot_file(), 100.0, input_topic, domain_id, str(tmp_path))
    expected = check_run(run, 100.0, input_topic)
    # The motion started once the feedforward chain listened, on either setpoint topic.
    log = next(tmp_path.glob('trajectory_node-*.log')).read_text()
    assert 'feedforward chain /dynamics_node listening: starting the motion' in log, log
    # The paper's own statements hold on the received data.
    peaks = peak_table(run)
    if case == 'fig05':
        assert peaks['acc'][0] == peaks['cor'][0] == peaks['total'][0] == 0.0  # joint 1 rests
        # tau2 is almost all gravity, with its peak m2 a2 g / 2 where theta2 passes 0.
        theta2 = np.array([m.position[1] for m in run.messages['joint_setpoints']])
        grv2 = np.array([m.effort[1] for m in run.messages[PART_TOPICS['grv']]])
        assert np.argmax(grv2) == np.argmin(np.abs(theta2))
        np.testing.assert_allclose(peaks['grv'][1], 0.5 * 9.80665, rtol=1e-5)
        assert peaks['acc'][1] < 0.02 * peaks['grv'][1]
    assert np.all(expected.cent[:, 0] == 0) and np.all(expected.cor[:, 1] == 0)
    assert 'TOTAL' in format_peak_table(run)


@pytest.mark.ros
def test_one_kilohertz(domain_id, tmp_path):
    run = run_case('fig36', robot_file(), 1000.0, 'joint_states', domain_id, str(tmp_path))
    check_run(run, 1000.0, 'joint_states')


@pytest.mark.ros
def test_recorded_case_with_the_events_executor(domain_id, tmp_path):
    """Trajectory, dynamics and recorder all spun by the EventsExecutor: nothing is lost."""
    run = run_case('fig22', robot_file(), 100.0, 'joint_states', domain_id,
                   str(tmp_path / 'logs'), bag=str(tmp_path / 'fig22'), executor='events')
    check_run(run, 100.0, 'joint_states')
