"""
The closed loop on the ROS graph, with every node a process on simulated time.

trajectory_node, dynamics_node, effort_controller and sim_arm run with use_sim_time (sim_arm
publishes /clock), and bag_recorder records the run: the paper's arm on fig36, and a short
motion of the 6-joint UR5 from its URDF (example-robot-data).
"""

import math
import os

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from stamped_messages import joint_state, stamp_ns
from std_msgs.msg import Float64MultiArray, String

from twolink_dynamics.bag.reader import read_messages
from twolink_dynamics.config_paths import robot_file
from twolink_dynamics.model.fourier_trajectory import load_fourier_trajectory, PlayedExcitation
from twolink_dynamics.model.paper_cases import PAPER_CASES
from twolink_dynamics.model.robot_params import load_robot_params
from twolink_dynamics.nodes.effort_controller import FEEDFORWARD_USED_TOPIC
from twolink_dynamics.ros.collector import Collector
from twolink_dynamics.ros.qos import STREAM_QOS
from twolink_dynamics.ros.robot_model import ROBOT_DESCRIPTION_QOS
from twolink_dynamics.sim.closed_loop import urdf_study
from twolink_dynamics.tools import closed_loop_study, excitation_trajectory
from twolink_dynamics.tools.closed_loop_ros import (paper_graph_arm, start_sim_graph,
                                                    start_trajectory, urdf_graph_arm)
from urdf_references import robot_path

CASE = 'fig36'
UR5 = robot_path('ur_description/urdf/ur5_robot.urdf')


@pytest.mark.ros
def test_closed_loop_tracks_holds_when_feedforward_stops_and_records(ros_graph, tmp_path):
    robot_path = robot_file()
    params = load_robot_params(robot_path)
    bag = str(tmp_path / 'sim_bag')
    topics = {'/joint_states': JointState, 'joint_setpoints': JointState,
              'feedforward_effort': JointState, FEEDFORWARD_USED_TOPIC: JointState}
    # Keep every message even when this test process falls behind a loaded machine.
    keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                          reliability=ReliabilityPolicy.RELIABLE)
    collector = ros_graph.add(Collector, topics, qos=keep_all)
    arm = paper_graph_arm(CASE, robot_path, params)
    processes = start_sim_graph(ros_graph, arm, bag=bag)
    assert ros_graph.spin_until(
        lambda: collector.publishers_matched(['/joint_states', FEEDFORWARD_USED_TOPIC]), 30.0)
    trajectory = start_trajectory(ros_graph, arm, rate=100.0, subscribers=4)
    duration = PAPER_CASES[CASE].duration

    def sim_time():
        states = collector.messages['/joint_states']
        return stamp_ns(states[-1]) * 1e-9 if states else 0.0

    def setpoint_span():
        setpoints = collector.messages['joint_setpoints']
        if not setpoints:
            return 0.0
        return (stamp_ns(setpoints[-1]) - stamp_ns(setpoints[0])) * 1e-9

    def alive():
        return all(p.poll() is None for p in list(processes.values()) + [trajectory])

    assert ros_graph.spin_until(lambda: setpoint_span() >= duration + 0.3 or not alive(),
                                90.0), 'the run did not advance'
    assert alive(), '\n'.join(p.output() for p in processes.values())
    assert 'feedforward chain /dynamics_node listening' in trajectory.output()

    # Tracking: the arm at the setpoints' stamps (the state of the nearest 1 kHz step). This
    # process may have received /joint_states less far than the setpoints: wait until it has.
    setpoints = list(collector.messages['joint_setpoints'])
    assert ros_graph.spin_until(lambda: sim_time() >= stamp_ns(setpoints[-1]) * 1e-9, 60.0)
    states = collector.messages['/joint_states']
    state_stamps = np.array([stamp_ns(m) for m in states])
    errors = []
    for setpoint in setpoints:
        k = int(np.argmin(np.abs(state_stamps - stamp_ns(setpoint))))
        if abs(state_stamps[k] - stamp_ns(setpoint)) <= 1_000_000:
            errors.append(np.subtract(states[k].position, setpoint.position))
    errors = np.degrees(np.array(errors))
    # fig36 and the 0.3 s after it give about 130 setpoints, each within a step of a state.
    assert len(errors) >= 100, (len(errors), len(setpoints))
    # The peak is the sag of link 2 under PD alone while the arm waits for the first setpoint
    # (m2 g a2 / 2 / kp = 2.8 deg). The controller waits for fresh setpoints and feedforward
    # (wait_for_inputs) and sim_arm for the controller (lockstep), so stalls of the processes
    # do not add to it: several runs with both cores busy gave 2.91-2.92 deg.
    peak, rms = np.abs(errors).max(axis=0), np.sqrt((errors ** 2).mean(axis=0))
    assert np.all(peak < 5.0) and np.all(rms < 2.0), (peak, rms)
    used = collector.messages[FEEDFORWARD_USED_TOPIC]
    assert any(abs(m.effort[1]) > 1.0 for m in used), 'the feedforward was never applied'

    # Feedforward stops: the controller says so and holds the arm with zero feedforward.
    controller = processes['effort_controller']
    processes['dynamics_node'].stop()

    def last_feedforward():
        # The stamp of the last feedforward published, whatever this process's lag.
        return stamp_ns(collector.messages['feedforward_effort'][-1]) * 1e-9
    assert ros_graph.spin_until(
        lambda: 'feedforward_effort stopped arriving' in controller.output()
        and sim_time() > last_feedforward() + 0.5, 60.0), controller.output()
    stopped_at = last_feedforward()
    assert '[stale_feedforward]' in controller.output()
    after = [m for m in collector.messages[FEEDFORWARD_USED_TOPIC]
             if stamp_ns(m) * 1e-9 > stopped_at + 0.2]
    assert after and all(list(m.effort) == [0.0, 0.0] for m in after)
    held = np.array([m.position for m in collector.messages['/joint_states']
                     if stamp_ns(m) * 1e-9 > stopped_at + 0.2])
    # PD alone holds against gravity with a sag of a few degrees, no runaway.
    assert np.degrees(np.ptp(held, axis=0)).max() < 10.0
    assert processes['sim_arm'].poll() is None and controller.poll() is None

    # The bag: /joint_states with position, velocity and effort, as a real arm's.
    trajectory.stop()
    assert processes['bag_recorder'].stop() == 0, processes['bag_recorder'].output()
    recorded = [m for m in read_messages(bag) if m.topic == '/joint_states']
    assert len(recorded) > 1000
    for message in recorded[::50]:
        msg = message.msg
        assert list(msg.name) == ['joint1', 'joint2']
        assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 2
    assert any(abs(m.msg.effort[1]) > 1.0 for m in recorded)
    assert math.isfinite(recorded[-1].msg.position[0])


@pytest.mark.ros
def test_ur5_from_its_urdf_tracks_on_the_graph(ros_graph):
    # A short motion of all six joints with the friction and unknown payload of the table.
    study = urdf_study(UR5, start=[0.0, -1.57, 1.57, -1.57, -1.57, 0.0],
                       goal=[0.2, -1.4, 1.4, -1.7, -1.4, 0.2], duration=0.5,
                       viscous=[1.0, 1.0, 1.0, 0.2, 0.2, 0.2],
                       coulomb=[1.0, 1.0, 1.0, 0.2, 0.2, 0.2], payload_mass=1.0,
                       payload_link='tool0')
    arm = urdf_graph_arm(study)
    names = list(study.model.joint_names)
    keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                          reliability=ReliabilityPolicy.RELIABLE)
    collector = ros_graph.add(Collector, {'/joint_states': JointState,
                                          'joint_setpoints': JointState,
                                          FEEDFORWARD_USED_TOPIC: JointState}, qos=keep_all)
    processes = start_sim_graph(ros_graph, arm)
    assert ros_graph.spin_until(
        lambda: collector.publishers_matched(['/joint_states', FEEDFORWARD_USED_TOPIC]), 60.0)
    trajectory = start_trajectory(ros_graph, arm, rate=100.0, subscribers=3)

    def alive():
        return all(p.poll() is None for p in list(processes.values()) + [trajectory])

    def span(topic):
        messages = collector.messages[topic]
        return (stamp_ns(messages[-1]) - stamp_ns(messages[0])) * 1e-9 if messages else 0.0
    assert ros_graph.spin_until(lambda: span('joint_setpoints') >= 0.7 or not alive(), 120.0)
    assert alive(), '\n'.join(p.output() for p in processes.values())
    setpoints = list(collector.messages['joint_setpoints'])
    assert ros_graph.spin_until(lambda: stamp_ns(collector.messages['/joint_states'][-1])
                                >= stamp_ns(setpoints[-1]), 60.0)
    states = collector.messages['/joint_states']
    assert list(states[-1].name) == names and len(states[-1].effort) == 6
    by_stamp = {stamp_ns(m): m for m in states}
    errors = np.degrees([np.subtract(by_stamp[stamp_ns(s)].position, s.position)
                         for s in setpoints if stamp_ns(s) in by_stamp])
    assert len(errors) >= 60, len(errors)
    # Before the first setpoint PD alone holds the start (link sag up to ~2.5 deg on the
    # shoulder); the feedforward then carries the arm and its known load.
    assert np.all(np.abs(errors).max(axis=0) < 5.0), np.abs(errors).max(axis=0)
    # At the goal: the loaded shoulder and elbow within 1.5 deg (a run gave 0.33 and 0.91),
    # every joint within 3.5 (wrist 3 sticks in its Coulomb friction at kp = 6.9: 2.1).
    end = np.abs(errors[-20:]).max(axis=0)
    assert end[1] < 1.5 and end[2] < 1.5 and np.all(end < 3.5), end
    used = collector.messages[FEEDFORWARD_USED_TOPIC]
    assert max(abs(m.effort[1]) for m in used) > 10.0   # gravity on the shoulder, N m
    assert all(np.all(np.isfinite(m.effort)) for m in states)


@pytest.mark.ros
@pytest.mark.parametrize('node, args, named', [
    ('sim_arm', ['-p', 'rate:=0.0'], "'rate'"),
    ('sim_arm', ['-p', 'viscous_friction:=[0.1]'], "'viscous_friction'"),
    ('sim_arm', ['-p', 'command_type:=twist'], "'command_type'"),
    ('sim_arm', ['-p', 'use_sim_time:=true'], "'use_sim_time'"),
    ('effort_controller', ['-p', 'kp:=[1.0, -1.0]'], "'kp'"),
    ('effort_controller', ['-p', 'max_age:=0.0'], "'max_age'"),
    ('effort_controller', ['-p', 'kd:=[1.0, 2.0, 3.0]'], "'kd' needs 2"),
    ('effort_controller', ['-p', 'joint_names:=[a, b, c]', '-p', 'kp:=[1.0, 2.0]'],
     "'kp' needs 3"),
    ('sim_arm', ['-p', f'robot_description_file:={UR5}', '-p', 'viscous_friction:=[0.1, 0.1]'],
     "'viscous_friction' needs 6"),
    ('sim_arm', ['-p', f'robot_description_file:={UR5}', '-p', 'joint_names:=[elbow]'],
     "joint 'elbow'"),
    ('sim_arm', ['-p', f'robot_description_file:={UR5}', '-p', 'extra_payload_mass:=1.0',
                 '-p', 'payload_link:=gripper'], "payload_link 'gripper'"),
    ('sim_arm', ['-p', f'robot_description_file:={UR5}',
                 '-p', 'robot_description_topic:=/robot_description'],
     'robot_description_topic'),
    ('sim_arm', ['-p', 'extra_payload_offset:=[0.1]'], 'extra_payload_offset'),
])
def test_bad_parameters_are_refused(node, args, named, ros_graph):
    ros_graph.assert_refuses(node, args, named)


@pytest.mark.ros
def test_sim_arm_ignores_bad_commands_and_takes_float64_multiarray(ros_graph):
    sim = ros_graph.start('sim_arm', '-p', 'command_type:=float64_multi_array',
                          '-p', 'real_time_factor:=0.0', '-p', 'error_log_period:=0.0',
                          '-p', 'initial_positions:=[0.0, -1.5707963267948966]')
    collector = ros_graph.add(Collector, {'/joint_states': JointState})
    source = ros_graph.add(Node, 'command_source')
    publisher = source.create_publisher(Float64MultiArray, 'effort_command', STREAM_QOS)
    assert ros_graph.spin_until(lambda: publisher.get_subscription_count() >= 1
                                and collector.count('/joint_states') > 0, 30.0), sim.output()
    publisher.publish(Float64MultiArray(data=[1.0]))
    publisher.publish(Float64MultiArray(data=[float('nan'), 0.0]))
    assert ros_graph.spin_until(lambda: 'bad_effort' in sim.output(), 20.0), sim.output()
    assert stamp_ns(collector.messages['/joint_states'][-1]) == 0   # waits for a command
    publisher.publish(Float64MultiArray(data=[0.5, 0.0]))
    assert ros_graph.spin_until(
        lambda: stamp_ns(collector.messages['/joint_states'][-1]) > 0, 20.0)
    last = collector.messages['/joint_states'][-1]
    assert list(last.effort) == [0.5, 0.0] and sim.poll() is None


@pytest.mark.ros
def test_controller_waits_for_fresh_inputs_before_answering_a_state(ros_graph):
    controller = ros_graph.start('effort_controller', '-p', 'wait_for_inputs:=true',
                                 '-p', 'input_wait_timeout:=1.0', '-p', 'feedback_timeout:=0.0',
                                 '-p', 'error_log_period:=0.0')
    collector = ros_graph.add(Collector, {'effort_command': JointState,
                                          FEEDFORWARD_USED_TOPIC: JointState})
    source = ros_graph.add(Node, 'input_source')
    publishers = {topic: source.create_publisher(JointState, topic, STREAM_QOS)
                  for topic in ('joint_setpoints', 'feedforward_effort', '/joint_states')}
    assert ros_graph.spin_until(
        lambda: all(p.get_subscription_count() >= 1 for p in publishers.values())
        and collector.publishers_matched(['effort_command', FEEDFORWARD_USED_TOPIC]), 30.0)
    ms = 1_000_000
    q, qd = (0.05, -0.1), (0.2, 0.3)
    answers = collector.messages[FEEDFORWARD_USED_TOPIC]

    def answer_to(t_ns):
        return [m for m in answers if stamp_ns(m) == t_ns]

    def publish_inputs(t_ns, position, effort):
        publishers['joint_setpoints'].publish(joint_state(t_ns, position, (0.0, 0.0)))
        publishers['feedforward_effort'].publish(joint_state(t_ns, effort=effort))

    def track_from(t_ns):
        """Send states stamped t_ns + k ns until one is answered with fresh inputs."""
        for k in range(1, 200):
            publishers['/joint_states'].publish(joint_state(t_ns + k, q, qd))
            if ros_graph.spin_until(lambda: answer_to(t_ns + k), 5.0) and any(
                    m.effort[0] != 0.0 for m in answer_to(t_ns + k)):
                return
        raise AssertionError(controller.output())

    # Tracking with the setpoint and feedforward stamped 0.
    publish_inputs(0, (0.1, 0.2), (1.0, 2.0))
    track_from(0)

    # A state 100 ms on: the setpoint is stale. The state waits 1 s (wall), then is answered
    # with the arm held and zero feedforward, and the controller says why.
    publishers['/joint_states'].publish(joint_state(100 * ms, q, qd))
    assert ros_graph.spin_until(lambda: answer_to(100 * ms), 30.0), controller.output()
    assert list(answer_to(100 * ms)[0].effort) == [0.0, 0.0]
    assert ros_graph.spin_until(lambda: '[input_wait] waited' in controller.output(), 10.0)
    line = next(x for x in controller.output().splitlines() if '[input_wait]' in x)
    assert 'stale_setpoint' in line and 't = 0.100 s' in line
    waited = float(line.split('waited ')[1].split(' s')[0])
    assert waited >= 1.0, line

    # Fresh inputs again, then a state that arrives before its setpoint and feedforward: it is
    # answered once, with them, whatever order the three arrive in.
    publish_inputs(200 * ms, (0.3, 0.4), (3.0, 4.0))
    track_from(200 * ms)
    commands = collector.messages['effort_command']
    publishers['/joint_states'].publish(joint_state(300 * ms, q, qd))
    ros_graph.spin_for(0.3)   # gives the state a head start; the result must not depend on it
    publish_inputs(300 * ms, (0.5, 0.6), (5.0, 6.0))
    assert ros_graph.spin_until(
        lambda: [m for m in commands if stamp_ns(m) == 300 * ms], 30.0), controller.output()
    ros_graph.spin_for(0.2)
    assert [list(m.effort) for m in answer_to(300 * ms)] == [[5.0, 6.0]]
    (command,) = [m for m in commands if stamp_ns(m) == 300 * ms]
    expected = [100.0 * (sp - x) + 10.0 * (0.0 - v) + f
                for sp, x, v, f in zip((0.5, 0.6), q, qd, (5.0, 6.0))]
    assert np.allclose(command.effort, expected, rtol=0, atol=1e-12)
    assert controller.poll() is None


@pytest.mark.ros
def test_controller_ignores_an_input_with_a_second_publisher(ros_graph):
    """Two setpoint publishers: the arm is held (zero feedforward) until one is left."""
    controller = ros_graph.start('effort_controller', '-p', 'feedback_timeout:=0.0',
                                 '-p', 'error_log_period:=0.0')
    collector = ros_graph.add(Collector, {FEEDFORWARD_USED_TOPIC: JointState})
    source = ros_graph.add(Node, 'input_source')
    publishers = {topic: source.create_publisher(JointState, topic, STREAM_QOS)
                  for topic in ('joint_setpoints', 'feedforward_effort', '/joint_states')}
    assert ros_graph.spin_until(
        lambda: all(p.get_subscription_count() >= 1 for p in publishers.values())
        and collector.publishers_matched([FEEDFORWARD_USED_TOPIC]), 30.0)
    answers = collector.messages[FEEDFORWARD_USED_TOPIC]
    ms = 1_000_000
    steps = iter(range(1, 10_000))

    def feedforward_until(wanted, also=lambda: True):
        """Send inputs and a state 10 ms apart until the answer's feedforward is ``wanted``."""
        for _ in range(300):
            t_ns = next(steps) * 10 * ms
            publishers['joint_setpoints'].publish(joint_state(t_ns, (0.1, 0.2), (0.0, 0.0)))
            publishers['feedforward_effort'].publish(joint_state(t_ns, effort=(1.0, 2.0)))
            publishers['/joint_states'].publish(joint_state(t_ns, (0.1, 0.2), (0.0, 0.0)))
            if ros_graph.spin_until(lambda: any(stamp_ns(m) == t_ns for m in answers), 5.0):
                answer = next(m for m in answers if stamp_ns(m) == t_ns)
                if list(answer.effort) == wanted and also():
                    return
        raise AssertionError(controller.output())

    feedforward_until([1.0, 2.0])
    rival_node = ros_graph.add(Node, 'rival_source')
    rival = rival_node.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
    feedforward_until([0.0, 0.0], lambda: '[multiple_publishers]' in controller.output())
    line = next(x for x in controller.output().splitlines() if '[multiple_publishers]' in x)
    assert '/joint_setpoints has 2 publishers (' in line, line   # names as discovery has them
    feedforward_until([0.0, 0.0])                   # still held while the rival is there
    rival_node.destroy_publisher(rival)
    feedforward_until([1.0, 2.0], lambda: 'has one publisher again' in controller.output())
    assert controller.poll() is None


@pytest.mark.ros
def test_closed_loop_study_plays_an_excitation_on_the_urdf_arm(domain_id, tmp_path):
    """closed_loop_study --excitation: trajectory_node plays the file; sim_arm follows it."""
    excitation = str(tmp_path / 'excitation.yaml')
    assert excitation_trajectory.main(['--robot-description', UR5, '--output', excitation,
                                       '--period', '1.5', '--evaluations', '0',
                                       '--velocity-fraction', '0.2']) == 0
    bag = str(tmp_path / 'run')
    assert closed_loop_study.main(['--robot-description', UR5, '--excitation', excitation,
                                   '--ros', 'motion', '--output', bag,
                                   '--domain-id', str(domain_id)]) == 0
    played = PlayedExcitation(load_fourier_trajectory(excitation), 1)
    setpoints = [m.msg for m in read_messages(bag, ['/joint_setpoints'])]
    t0 = stamp_ns(setpoints[0])
    t = np.array([(stamp_ns(m) - t0) * 1e-9 for m in setpoints])
    assert t[-1] >= played.duration
    q, qd, _ = played.evaluate(t)
    np.testing.assert_allclose([m.position for m in setpoints], q, rtol=0, atol=1e-12)
    np.testing.assert_allclose([m.velocity for m in setpoints], qd, rtol=0, atol=1e-12)
    states = {stamp_ns(m.msg): m.msg for m in read_messages(bag, ['/joint_states'])}
    errors = np.degrees([np.subtract(states[stamp_ns(s)].position, s.position)
                         for s in setpoints if stamp_ns(s) in states])
    assert len(errors) >= 0.9 * len(setpoints)
    assert np.all(np.abs(errors).max(axis=0) < 5.0), np.abs(errors).max(axis=0)
    assert all(len(m.effort) == 6 for m in states.values())


@pytest.mark.ros
def test_sim_arm_builds_its_arm_from_the_latched_robot_description(ros_graph):
    """robot_description_topic: an unusable URDF is one error line; the next usable one runs."""
    source = ros_graph.add(Node, 'robot_state_publisher')
    publisher = source.create_publisher(String, 'robot_description', ROBOT_DESCRIPTION_QOS)
    with open(UR5, encoding='utf-8') as stream:
        publisher.publish(String(data=stream.read()))      # 6 joints: 2 frictions are wrong
    states = ros_graph.add(Collector, {'/joint_states': JointState})
    sim = ros_graph.start('sim_arm', '-p', 'robot_description_topic:=/robot_description',
                          '-p', 'viscous_friction:=[0.1, 0.2]', '-p', 'real_time_factor:=0.0',
                          '-p', 'lockstep:=false')
    assert ros_graph.spin_until(lambda: '[robot_description]' in sim.output(), 60), \
        sim.output()
    assert "'viscous_friction'" in sim.output() and sim.poll() is None
    assert states.count('/joint_states') == 0
    with open(os.path.join(os.path.dirname(robot_file()), 'paper_arm.urdf'),
              encoding='utf-8') as stream:
        publisher.publish(String(data=stream.read()))      # the paper's arm: 2 joints
    assert ros_graph.spin_until(lambda: states.count('/joint_states') >= 5, 60), sim.output()
    message = states.messages['/joint_states'][-1]
    assert list(message.name) == ['joint1', 'joint2'] and len(message.effort) == 2
    assert 'simulating' in sim.output() and sim.poll() is None
