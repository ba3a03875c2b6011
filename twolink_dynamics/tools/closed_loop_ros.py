"""
The closed loop on the ROS graph: ``closed_loop_study --ros``.

trajectory_node, dynamics_node, effort_controller and sim_arm run as processes of a
:class:`~twolink_dynamics.ros.graph.NodeGraph` with use_sim_time (sim_arm publishes /clock
and steps in lockstep with the controller), and bag_recorder records /joint_states and the
other topics.  The arm, its motion, the gains and what the model does not know are those of
the offline study (:mod:`twolink_dynamics.sim.closed_loop`), as parameter dicts.
"""

import os
import tempfile
import time
from typing import Dict, NamedTuple, Sequence

from ..config_paths import case_file
from ..model.motion import Motion
from ..model.robot_params import RobotParams
from ..ros.graph import NodeGraph
from ..sim.closed_loop import (case_motion, DEFAULT_KD, DEFAULT_KP, study_options,
                               UrdfStudy)
from ..sim.mujoco_model import SimOptions

BAG_TOPICS = ['/joint_states', 'joint_setpoints', 'feedforward_effort', 'effort_command']


class GraphArm(NamedTuple):
    """What a ROS run passes to the nodes: the robot, its motion, the gains, the unknowns."""

    name: str
    robot_files: Sequence[str]    # params files that choose the robot (sim_arm, dynamics...)
    robot: Dict[str, object]      # parameters that choose it (robot_description_file)
    joints: Dict[str, object]     # joint_names for every node, {} for the paper's default
    motion_files: Sequence[str]   # trajectory_node's motion: params files
    motion_parameters: Dict[str, object]  # ... and parameters
    motion: Motion                # or a PlayedExcitation (start, goal, duration)
    kp: tuple
    kd: tuple
    options: SimOptions


def paper_graph_arm(case, robot_path, params: RobotParams, kp=DEFAULT_KP,
                    kd=DEFAULT_KD) -> GraphArm:
    """Return the paper's arm on ``case`` with the closed-loop study's friction and payload."""
    return GraphArm(case, [robot_path], {}, {}, [case_file(case)], {}, case_motion(case),
                    tuple(kp), tuple(kd), study_options(params))


def urdf_graph_arm(study: UrdfStudy, excitation_file=None, excitation=None) -> GraphArm:
    """
    Return the URDF study's arm and motion for the ROS graph.

    With ``excitation_file`` and its ``excitation`` (PlayedExcitation), trajectory_node
    plays the excitation instead of the study's bang-bang motion.
    """
    motion = study.motion
    parameters = {'start_positions': [float(q) for q in motion.start],
                  'goal_positions': [float(q) for q in motion.goal],
                  'duration': float(motion.duration)}
    if excitation_file:
        parameters = {'excitation_file': os.path.abspath(excitation_file),
                      'excitation_periods': int(excitation.periods)}
        motion = excitation
    return GraphArm('excitation' if excitation_file else 'motion', [],
                    {'robot_description_file': study.path},
                    {'joint_names': list(study.model.joint_names)}, [], parameters,
                    motion, study.kp, study.kd, study.options)


def sim_arm_parameters(arm: GraphArm, real_time_factor=1.0) -> Dict[str, object]:
    """Return sim_arm's parameters for the study's arm (start, friction, payload)."""
    options = arm.options
    parameters = {
        'initial_positions': [float(q) for q in arm.motion.start],
        'viscous_friction': [float(v) for v in options.viscous_friction],
        'coulomb_friction': [float(v) for v in options.coulomb_friction],
        'extra_payload_mass': float(options.extra_payload_mass),
        'real_time_factor': float(real_time_factor)}
    if options.payload_link:
        parameters['payload_link'] = options.payload_link
    if options.extra_payload_offset:
        parameters['extra_payload_offset'] = [float(v) for v in options.extra_payload_offset]
    return parameters


def start_sim_graph(graph: NodeGraph, arm: GraphArm, bag=None, use_feedforward=True,
                    rate=1000.0, sim_parameters=None, real_time_factor=1.0):
    """
    Start sim_arm, effort_controller, dynamics_node (and bag_recorder) in ``graph``.

    trajectory_node is not started: call :func:`start_trajectory` once the others are up.
    ``sim_parameters`` are more parameters of sim_arm.  Returns a dict of the processes by
    name.
    """
    sim_time = {'use_sim_time': True}
    robot = {**arm.robot, **arm.joints}
    processes = {}
    processes['sim_arm'] = graph.start('sim_arm', {
        **robot, **sim_arm_parameters(arm, real_time_factor), 'rate': float(rate),
        **(sim_parameters or {})}, arm.robot_files)
    processes['effort_controller'] = graph.start('effort_controller', {
        **sim_time, **arm.joints, 'kp': [float(v) for v in arm.kp],
        'kd': [float(v) for v in arm.kd], 'use_feedforward': bool(use_feedforward),
        # sim_arm steps in lockstep with the controller, and the controller waits for fresh
        # setpoints and feedforward: simulated time never runs ahead of the ROS pipeline.
        'wait_for_inputs': True})
    # dynamics_node opens its input once the controller (and the recorder) can hear it.
    listeners = 1 + (bag is not None)
    processes['dynamics_node'] = graph.start('dynamics_node', {
        **robot, **sim_time, 'wait_for_subscribers': listeners}, arm.robot_files)
    if bag is not None:
        processes['bag_recorder'] = graph.start('bag_recorder', {
            **robot, **arm.motion_parameters, **sim_time, 'output': bag,
            'topics': BAG_TOPICS, 'overwrite': True}, [*arm.robot_files, *arm.motion_files])
    return processes


def start_trajectory(graph: NodeGraph, arm: GraphArm, rate=1000.0, subscribers=3):
    """Start trajectory_node with use_sim_time, holding the goal after the motion."""
    return graph.start('trajectory_node', {
        **arm.motion_parameters, **arm.joints, 'use_sim_time': True, 'rate': float(rate),
        'wait_for_subscribers': int(subscribers), 'hold_goal': True}, arm.motion_files)


def ros_run(arm: GraphArm, bag, domain_id=None, log_dir=None, use_feedforward=True,
            timeout=60.0, rate=1000.0, setpoint_rate=100.0, hold=0.5):
    """Run ``arm``'s motion through the ROS graph and record it to ``bag``; return the bag."""
    from sensor_msgs.msg import JointState

    from ..ros.collector import Collector

    log_dir = log_dir or tempfile.mkdtemp(prefix=f'twolink_sim_{arm.name}_')
    duration = arm.motion.duration
    with NodeGraph(domain_id, log_dir) as graph:
        collector = graph.add(Collector, {'/joint_states': JointState,
                                          'joint_setpoints': JointState},
                              name=f'closed_loop_study_{os.getpid()}')
        processes = start_sim_graph(graph, arm, bag, use_feedforward, rate=rate)
        # joint_setpoints: effort_controller, dynamics_node, bag_recorder.
        trajectory = start_trajectory(graph, arm, setpoint_rate, subscribers=3)

        def setpoint_seconds():
            msgs = collector.messages['joint_setpoints']
            if len(msgs) < 2:
                return 0.0
            first, last = msgs[0].header.stamp, msgs[-1].header.stamp
            return (last.sec - first.sec) + (last.nanosec - first.nanosec) * 1e-9

        # The lockstep graph runs slower than real time on a loaded machine: give up only
        # when simulated time stops advancing for ``timeout`` s, not after a fixed time.
        progress = {'seconds': -1.0, 'since': time.monotonic()}

        def finished_or_stalled():
            seconds = setpoint_seconds()
            if seconds > progress['seconds']:
                progress.update(seconds=seconds, since=time.monotonic())
            return (seconds >= duration + hold or time.monotonic() - progress['since'] > timeout
                    or any(p.poll() is not None for p in processes.values()))

        graph.spin_until(finished_or_stalled, float('inf'))
        done = setpoint_seconds() >= duration + hold
        failed = graph.ended()
        if failed or not done:
            text = '\n'.join(f'--- {p.name}:\n{p.output()}' for p in failed)
            raise RuntimeError(f'{arm.name}: the simulated run did not complete (simulated '
                               f'time stopped at {setpoint_seconds():.3f} s of '
                               f'{duration + hold:g} s for {timeout:g} s)\n{text}')
        trajectory.stop()
        if processes['bag_recorder'].stop() != 0:
            raise RuntimeError(f'bag_recorder failed:\n{processes["bag_recorder"].output()}')
    return bag
