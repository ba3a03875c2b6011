"""
Open-loop and closed-loop studies of the feedforward on the simulated (MuJoCo) arm.

Offline, without ROS, with the controller code of the effort_controller node
(:class:`twolink_dynamics.control.pd_feedforward.EffortController`):

- open loop: the feedforward alone (kp = kd = 0) on the exact model without friction;
- closed loop: PD with feedforward against PD alone, on an arm with viscous and Coulomb
  friction and an extra payload (20 % of m2 at the tip by default) the model does not know.

``--robot-description URDF`` runs the closed loop on any serial arm from its URDF instead: a
bang-bang motion of every joint, the feedforward of :class:`UrdfChainModel` of that URDF,
and the simulated arm (MuJoCo, from the same URDF) with friction and a payload the model does
not know; ``--write-table FILE`` writes the table with the command that made it.

``--ros CASE`` (or ``--ros motion`` with ``--robot-description``) runs through the real ROS
graph instead (trajectory_node, dynamics_node, effort_controller and sim_arm as processes
with use_sim_time) and records /joint_states and the other topics to a bag.
"""

import argparse
import math
import os
import shlex
import sys
import tempfile
import time
from typing import NamedTuple

import numpy as np

from ..config_paths import case_file, robot_file
from ..control.pd_feedforward import EffortController, joint_vector
from ..model.bang_bang_profile import bang_bang_profile
from ..model.dynamics_model import DynamicsModel, PaperArmModel
from ..model.motion import Motion
from ..model.paper_cases import PAPER_CASES
from ..model.robot_params import load_robot_params, RobotParams, RobotParamsError
from ..model.urdf_model import RobotDescriptionError, UrdfChainModel
from ..sim.mujoco_model import SimArm, SimOptions, simulate

#: Gains of the closed-loop study, per joint: kp [N m/rad], kd [N m s/rad].
DEFAULT_KP = (100.0, 100.0)
DEFAULT_KD = (10.0, 10.0)
#: Friction of the closed-loop study's arm, per joint (unknown to the model).
DEFAULT_VISCOUS = (0.1, 0.1)
DEFAULT_COULOMB = (0.1, 0.1)
#: Unknown payload of the closed-loop study, as a fraction of m2, at the tip.
DEFAULT_PAYLOAD_FRACTION = 0.2
#: URDF arms: the gains' bandwidth [rad/s], the motion's duration [s], the payload [kg].
DEFAULT_BANDWIDTH = 20.0
DEFAULT_DURATION = 2.0
DEFAULT_URDF_PAYLOAD = 1.0


class CaseResult(NamedTuple):
    """Tracking errors [rad] of one simulated case, per joint."""

    case: str
    final: np.ndarray
    peak: np.ndarray
    rms: np.ndarray
    run: object


class UrdfStudy(NamedTuple):
    """A URDF arm, one motion, the gains, and what the simulated arm has that the model lacks."""

    path: str
    text: str
    model: UrdfChainModel      # what the feedforward computes (no unknown payload)
    motion: Motion
    kp: tuple
    kd: tuple
    options: SimOptions        # friction and the unknown payload


def motion_reference(motion: Motion):
    """Return ``reference(t) -> (q, qd, qdd)`` of a bang-bang motion."""
    def reference(t):
        profile = bang_bang_profile([t], motion.start, motion.goal, motion.duration)
        return profile.q[0], profile.qd[0], profile.qdd[0]
    return reference


def case_motion(case) -> Motion:
    """Return the motion of a paper case."""
    paper = PAPER_CASES[case]
    return Motion(list(paper.start_positions), list(paper.goal_positions), paper.duration)


def reference_for(case):
    """Return ``reference(t) -> (q, qd, qdd)`` of a paper case's bang-bang motion."""
    return motion_reference(case_motion(case))


def run_motion(name, motion: Motion, model: DynamicsModel, arm: SimArm, kp, kd,
               use_feedforward=True, setpoint_rate=None, hold=0.0) -> CaseResult:
    """
    Simulate ``motion`` with :class:`EffortController`; return its tracking errors.

    Setpoints and the feedforward (TOTAL of ``model``, from the exact bang-bang
    accelerations) reach the controller stamped like the samples of trajectory_node at
    ``setpoint_rate`` (default: the simulation rate); errors are over the whole run.
    """
    reference = motion_reference(motion)
    events = []
    controller = EffortController(kp, kd, use_feedforward, max_age=1.0,
                                  on_event=lambda state, text: events.append(state),
                                  n=model.n)
    step_ns = int(round(arm.timestep * 1e9))
    rate = setpoint_rate or 1.0 / arm.timestep
    period_ns = int(round(1e9 / rate))
    last_ns = [-1]

    def control(t, q, qd):
        now_ns = int(round(t * 1e9 / step_ns)) * step_ns
        due_ns = now_ns // period_ns * period_ns
        if due_ns > last_ns[0]:
            q_des, qd_des, qdd_des = reference(due_ns * 1e-9)
            controller.add_setpoint(due_ns, q_des, qd_des)
            controller.add_feedforward(due_ns, model.split_one(q_des, qd_des, qdd_des)[-1])
            last_ns[0] = due_ns
        command = controller.update(now_ns, q, qd)
        return command.effort, command.feedforward

    run = simulate(arm, motion.duration, control, lambda t: reference(t)[:2], hold=hold)
    if set(events) != {'tracking'}:
        raise RuntimeError(f'{name}: the controller left tracking: {events}')
    error = run.q - run.q_des
    return CaseResult(name, np.abs(error[-1]), np.abs(error).max(axis=0),
                      np.sqrt(np.mean(error ** 2, axis=0)), run)


def run_case(case, model_params: RobotParams, arm: SimArm, kp, kd, use_feedforward=True,
             setpoint_rate=None, hold=0.0) -> CaseResult:
    """Simulate one paper case with the closed form of ``model_params`` as feedforward."""
    return run_motion(case, case_motion(case), PaperArmModel(model_params), arm, kp, kd,
                      use_feedforward, setpoint_rate, hold)


def open_loop(case, params: RobotParams, timestep=1e-3, integrator='RK4') -> CaseResult:
    """Feedforward alone on the exact model, no friction."""
    paper = PAPER_CASES[case]
    arm = SimArm(params, SimOptions(timestep=timestep, integrator=integrator),
                 q0=paper.start_positions)
    return run_case(case, params, arm, (0.0, 0.0), (0.0, 0.0), True)


def study_options(params: RobotParams, viscous=DEFAULT_VISCOUS, coulomb=DEFAULT_COULOMB,
                  payload_fraction=DEFAULT_PAYLOAD_FRACTION, timestep=1e-3) -> SimOptions:
    """Return the options of the closed-loop study: friction and an unknown tip payload."""
    return SimOptions(viscous_friction=tuple(viscous), coulomb_friction=tuple(coulomb),
                      extra_payload_mass=payload_fraction * params.m2, timestep=timestep)


def closed_loop(case, params: RobotParams, options: SimOptions, kp=DEFAULT_KP, kd=DEFAULT_KD,
                use_feedforward=True) -> CaseResult:
    """PD (with or without feedforward) on an arm with ``options`` the model does not know."""
    arm = SimArm(params, options, q0=PAPER_CASES[case].start_positions)
    return run_case(case, params, arm, kp, kd, use_feedforward)


# URDF arms ----------------------------------------------------------------------------------
def per_joint(name, values, n, low=-math.inf) -> tuple:
    """Return one value per joint from one value (every joint) or n values."""
    values = list(values)
    return joint_vector(name, values * n if len(values) == 1 else values, n, low)


def default_gains(model: DynamicsModel, q, bandwidth=DEFAULT_BANDWIDTH):
    """
    Return kp, kd per joint: critically damped at ``bandwidth`` [rad/s] on M_ii(q).

    ``kp_i = M_ii w^2``, ``kd_i = 2 M_ii w``, each joint as if it moved alone with the inertia
    it sees at ``q`` (the paper's 100 and 10 are w = 17 rad/s, damping 0.87 on joint 2).
    """
    inertia = np.diag(model.mass_matrix(q))
    return tuple(inertia * bandwidth ** 2), tuple(2.0 * inertia * bandwidth)


def urdf_study(path, joint_names=None, start=None, goal=None, duration=DEFAULT_DURATION,
               kp=None, kd=None, viscous=DEFAULT_VISCOUS[:1], coulomb=DEFAULT_COULOMB[:1],
               payload_mass=DEFAULT_URDF_PAYLOAD, payload_link='', payload_offset=(),
               timestep=1e-3, bandwidth=DEFAULT_BANDWIDTH) -> UrdfStudy:
    """
    Return the study of the URDF at ``path``; RobotDescriptionError or ValueError if bad.

    Defaults: every joint from 0 to +0.5 rad (-0.5 where the upper limit is closer) in
    ``duration`` s, the gains of :func:`default_gains` at the start, 1 kg unknown payload on
    the child link of the last joint, the friction of the paper's study on every joint.
    """
    model = UrdfChainModel.from_urdf_file(path, joint_names)
    with open(path, 'r', encoding='utf-8') as stream:
        text = stream.read()
    n = model.n
    start = per_joint('start', [0.0] if start is None else start, n)
    if goal is None:
        upper = [limits[1] for limits in model.position_limits]
        goal = tuple(q + (0.5 if q + 0.5 <= top else -0.5) for q, top in zip(start, upper))
    goal = per_joint('goal', goal, n)
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'duration must be > 0 s, got {duration}')
    gains = default_gains(model, start, bandwidth)
    kp = gains[0] if kp is None else per_joint('kp', kp, n, 0.0)
    kd = gains[1] if kd is None else per_joint('kd', kd, n, 0.0)
    options = SimOptions(viscous_friction=per_joint('viscous', viscous, n, 0.0),
                         coulomb_friction=per_joint('coulomb', coulomb, n, 0.0),
                         extra_payload_mass=float(payload_mass), payload_link=payload_link,
                         extra_payload_offset=tuple(payload_offset), timestep=timestep)
    study = UrdfStudy(path, text, model, Motion(list(start), list(goal), float(duration)),
                      kp, kd, options)
    SimArm(model, options, urdf_text=text)       # refuses a bad payload link or option now
    return study


def run_urdf(study: UrdfStudy, use_feedforward=True, options=None, kp=None,
             kd=None) -> CaseResult:
    """Run the study's motion on its arm (``options`` default: the study's)."""
    options = study.options if options is None else options
    arm = SimArm(study.model, options, q0=study.motion.start, urdf_text=study.text)
    return run_motion(study.model.robot_name or 'urdf', study.motion, study.model, arm,
                      study.kp if kp is None else kp, study.kd if kd is None else kd,
                      use_feedforward)


def _deg(values):
    return [math.degrees(v) for v in values]


def open_loop_table(params, cases):
    """Run the open-loop study; return (Markdown lines, results)."""
    lines = ['| case | final err. j1 [deg] | final err. j2 [deg] | peak err. j1 [deg] '
             '| peak err. j2 [deg] |', '|---|---|---|---|---|']
    results = {}
    for case in cases:
        result = open_loop(case, params)
        results[case] = result
        final, peak = _deg(result.final), _deg(result.peak)
        lines.append(f'| {case} | {final[0]:.4f} | {final[1]:.4f} | {peak[0]:.4f} '
                     f'| {peak[1]:.4f} |')
    return lines, results


def closed_loop_table(params, cases, options, kp=DEFAULT_KP, kd=DEFAULT_KD):
    """Run PD and PD + feedforward on every case; return (Markdown lines, results)."""
    lines = ['| case | RMS j1 PD [deg] | RMS j1 PD+FF [deg] | RMS j2 PD [deg] '
             '| RMS j2 PD+FF [deg] | peak j1 PD / PD+FF [deg] | peak j2 PD / PD+FF [deg] '
             '| RMS factor j1 | RMS factor j2 |', '|---|---|---|---|---|---|---|---|---|']
    results = {}
    for case in cases:
        pd = closed_loop(case, params, options, kp, kd, use_feedforward=False)
        ff = closed_loop(case, params, options, kp, kd, use_feedforward=True)
        results[case] = (pd, ff)
        rms_pd, rms_ff = _deg(pd.rms), _deg(ff.rms)
        peak_pd, peak_ff = _deg(pd.peak), _deg(ff.peak)
        factor = [f'{a / b:.1f}' if a > 1e-9 else 'n/a (no error)'
                  for a, b in zip(pd.rms, ff.rms)]
        lines.append(
            f'| {case} | {rms_pd[0]:.4f} | {rms_ff[0]:.4f} | {rms_pd[1]:.4f} '
            f'| {rms_ff[1]:.4f} | {peak_pd[0]:.4f} / {peak_ff[0]:.4f} '
            f'| {peak_pd[1]:.4f} / {peak_ff[1]:.4f} | {factor[0]} | {factor[1]} |')
    return lines, results


def reduction_summary(results, cases):
    """Return one line with the range of the RMS reduction factors, per joint and overall."""
    pd_rms = np.array([results[c][0].rms for c in cases])
    ff_rms = np.array([results[c][1].rms for c in cases])
    parts = []
    for j in range(2):
        moving = pd_rms[:, j] > 1e-9
        factors = pd_rms[moving, j] / ff_rms[moving, j]
        parts.append(f'joint {j + 1} {factors.min():.1f} to {factors.max():.1f}')
    both = np.sqrt((pd_rms ** 2).sum(1) / (ff_rms ** 2).sum(1))
    return (f'RMS reduction factor PD / (PD + FF): {", ".join(parts)}; both joints together '
            f'(root of summed squares) {both.min():.1f} to {both.max():.1f}')


def urdf_table(study: UrdfStudy):
    """Run PD and PD + feedforward on the URDF arm; return (Markdown lines, (pd, ff))."""
    pd = run_urdf(study, use_feedforward=False)
    ff = run_urdf(study, use_feedforward=True)
    lines = ['| joint | RMS PD [deg] | RMS PD+FF [deg] | peak PD [deg] | peak PD+FF [deg] '
             '| RMS factor |', '|---|---|---|---|---|---|']
    for j, name in enumerate(study.model.joint_names):
        rms_pd, rms_ff, peak_pd, peak_ff = _deg((pd.rms[j], ff.rms[j], pd.peak[j], ff.peak[j]))
        factor = f'{pd.rms[j] / ff.rms[j]:.1f}' if pd.rms[j] > 1e-9 else 'n/a (no error)'
        lines.append(f'| {name} | {rms_pd:.4f} | {rms_ff:.4f} | {peak_pd:.4f} | {peak_ff:.4f} '
                     f'| {factor} |')
    return lines, (pd, ff)


def urdf_conditions(study: UrdfStudy, gains_note='') -> str:
    """Return one paragraph saying what the URDF study ran."""
    def values(vector, digits=4):
        return '[' + ', '.join(f'{v:.{digits}g}' for v in vector) + ']'
    options, motion = study.options, study.motion
    link = options.payload_link or 'the child link of the last joint'
    where = (f'offset {values(options.extra_payload_offset)} m'
             if options.extra_payload_offset else 'at its origin')
    return (f'URDF {study.model.robot_name!r}, {study.model.n} joints '
            f'({", ".join(study.model.joint_names)}), gravity {values(study.model.gravity)} '
            f'm/s^2. Motion: bang-bang from {values(motion.start)} to {values(motion.goal)} rad '
            f'in {motion.duration:g} s, setpoints and feedforward at 1 kHz, MuJoCo '
            f'{options.integrator} at {options.timestep * 1e3:g} ms. Gains kp = '
            f'{values(study.kp)} N m/rad, kd = {values(study.kd)} N m s/rad{gains_note}. The '
            'simulated arm has what the model does not know: viscous friction '
            f'{values(options.viscous_friction)} N m s/rad, '
            f'Coulomb friction {values(options.coulomb_friction)} N m and a payload of '
            f'{options.extra_payload_mass:g} kg on {link} ({where}). Errors '
            'are |q - q_des| over [0, T].')


# ROS run ------------------------------------------------------------------------------------
SIM_ARM = 'twolink_dynamics.nodes.sim_arm'
CONTROLLER = 'twolink_dynamics.nodes.effort_controller'
DYNAMICS = 'twolink_dynamics.nodes.dynamics_node'
TRAJECTORY = 'twolink_dynamics.nodes.trajectory_node'
RECORDER = 'twolink_dynamics.nodes.bag_recorder'
BAG_TOPICS = ['/joint_states', 'joint_setpoints', 'feedforward_effort', 'effort_command']


class GraphArm(NamedTuple):
    """What a ROS run passes to the nodes: the robot, its motion, the gains, the unknowns."""

    name: str
    robot_args: list      # chooses the robot for sim_arm, dynamics_node (and the recorder)
    joint_args: list      # joint_names for every node, [] for the paper's default
    motion_args: list     # trajectory_node's motion
    motion: Motion
    kp: tuple
    kd: tuple
    options: SimOptions


def _list(values) -> str:
    return '[' + ', '.join(repr(float(v)) for v in values) + ']'


def paper_graph_arm(case, robot_path, params: RobotParams, kp=DEFAULT_KP,
                    kd=DEFAULT_KD) -> GraphArm:
    """Return the paper's arm on ``case`` with the closed-loop study's friction and payload."""
    return GraphArm(case, ['--params-file', robot_path], [], ['--params-file', case_file(case)],
                    case_motion(case), tuple(kp), tuple(kd), study_options(params))


def urdf_graph_arm(study: UrdfStudy) -> GraphArm:
    """Return the URDF study's arm and motion for the ROS graph."""
    names = '[' + ', '.join(study.model.joint_names) + ']'
    motion = study.motion
    return GraphArm('motion', ['-p', f'robot_description_file:={study.path}'],
                    ['-p', f'joint_names:={names}'],
                    ['-p', f'start_positions:={_list(motion.start)}',
                     '-p', f'goal_positions:={_list(motion.goal)}',
                     '-p', f'duration:={float(motion.duration)!r}'],
                    motion, study.kp, study.kd, study.options)


def sim_arm_args(arm: GraphArm, real_time_factor=1.0):
    """Return the ``-p`` arguments of sim_arm for the study's arm (friction, payload)."""
    options = arm.options
    args = ['-p', f'initial_positions:={_list(arm.motion.start)}',
            '-p', f'viscous_friction:={_list(options.viscous_friction)}',
            '-p', f'coulomb_friction:={_list(options.coulomb_friction)}',
            '-p', f'extra_payload_mass:={float(options.extra_payload_mass)!r}',
            '-p', f'real_time_factor:={float(real_time_factor)!r}']
    if options.payload_link:
        args += ['-p', f'payload_link:={options.payload_link}']
    if options.extra_payload_offset:
        args += ['-p', f'extra_payload_offset:={_list(options.extra_payload_offset)}']
    return args


def start_sim_graph(group, arm: GraphArm, bag=None, use_feedforward=True, rate=1000.0,
                    extra_sim_args=(), real_time_factor=1.0):
    """
    Start sim_arm, effort_controller, dynamics_node (and bag_recorder) in ``group``.

    trajectory_node is not started: call :func:`start_trajectory` once the others are up.
    Returns a dict of the processes by name.
    """
    sim_time = ['-p', 'use_sim_time:=true']
    processes = {}
    processes['sim_arm'] = group.start(SIM_ARM, [
        *arm.robot_args, *arm.joint_args, *sim_arm_args(arm, real_time_factor),
        '-p', f'rate:={float(rate)!r}', *extra_sim_args])
    processes['effort_controller'] = group.start(CONTROLLER, [
        *sim_time, *arm.joint_args, '-p', f'kp:={_list(arm.kp)}', '-p', f'kd:={_list(arm.kd)}',
        '-p', f'use_feedforward:={str(bool(use_feedforward)).lower()}',
        # sim_arm steps in lockstep with the controller, and the controller waits for fresh
        # setpoints and feedforward: simulated time never runs ahead of the ROS pipeline.
        '-p', 'wait_for_inputs:=true'])
    # dynamics_node opens its input once the controller (and the recorder) can hear it.
    listeners = 1 + (bag is not None)
    processes['dynamics_node'] = group.start(DYNAMICS, [
        *arm.robot_args, *arm.joint_args, *sim_time,
        '-p', f'wait_for_subscribers:={listeners}'])
    if bag is not None:
        topics = ', '.join(BAG_TOPICS)
        processes['bag_recorder'] = group.start(RECORDER, [
            *arm.robot_args, *arm.joint_args, *arm.motion_args, *sim_time,
            '-p', f'output:={bag}', '-p', f'topics:=[{topics}]', '-p', 'overwrite:=true'])
    return processes


def start_trajectory(group, arm: GraphArm, rate=1000.0, subscribers=3):
    """Start trajectory_node with use_sim_time, holding the goal after the motion."""
    return group.start(TRAJECTORY, [
        *arm.motion_args, *arm.joint_args, '-p', 'use_sim_time:=true',
        '-p', f'rate:={float(rate)!r}', '-p', f'wait_for_subscribers:={int(subscribers)}',
        '-p', 'hold_goal:=true'])


def ros_run(arm: GraphArm, bag, domain_id=None, log_dir=None, use_feedforward=True,
            timeout=60.0, rate=1000.0, setpoint_rate=100.0, hold=0.5):
    """Run ``arm``'s motion through the ROS graph and record it to ``bag``; return the bag."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from ..ros.collector import Collector
    from ..ros.processes import holding_signals, isolated_env, ProcessGroup, wait_until
    from .run_case import default_domain_id

    domain_id = default_domain_id() if domain_id is None else domain_id
    log_dir = log_dir or tempfile.mkdtemp(prefix=f'twolink_sim_{arm.name}_')
    context = rclpy.Context()
    # The tool's own handlers (main: stop_on_signals) stop the nodes; rclpy's would shut the
    # context down under the running graph.
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    collector = Collector({'/joint_states': JointState, 'joint_setpoints': JointState},
                          name=f'closed_loop_study_{os.getpid()}', context=context)
    executor.add_node(collector)
    duration = arm.motion.duration
    try:
        with ProcessGroup(isolated_env(domain_id), log_dir) as group:
            processes = start_sim_graph(group, arm, bag, use_feedforward, rate=rate)
            # joint_setpoints: effort_controller, dynamics_node, bag_recorder.
            trajectory = start_trajectory(group, arm, setpoint_rate, subscribers=3)

            def setpoint_seconds():
                msgs = collector.messages['joint_setpoints']
                if len(msgs) < 2:
                    return 0.0
                first, last = msgs[0].header.stamp, msgs[-1].header.stamp
                return (last.sec - first.sec) + (last.nanosec - first.nanosec) * 1e-9

            done = wait_until(lambda: setpoint_seconds() >= duration + hold
                              or any(p.poll() is not None for p in processes.values()),
                              timeout + duration, executor.spin_once)
            failed = [p for p in list(processes.values()) + [trajectory]
                      if p.poll() is not None]
            if failed or not done:
                text = '\n'.join(f'--- {p.name}:\n{p.output()}' for p in failed)
                raise RuntimeError(f'{arm.name}: the simulated run did not complete\n{text}')
            trajectory.stop()
            if processes['bag_recorder'].stop() != 0:
                raise RuntimeError(f'bag_recorder failed:\n{processes["bag_recorder"].output()}')
        return bag
    finally:
        with holding_signals():
            collector.destroy_node()
            executor.shutdown()
            rclpy.shutdown(context=context)


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='closed_loop_study', description='Open-loop and closed-loop studies of the '
        'feedforward on the MuJoCo arm (offline), or one run through the ROS graph (--ros).')
    parser.add_argument('cases', nargs='*', metavar='CASE',
                        help=f'paper cases (default: all of {", ".join(PAPER_CASES)})')
    parser.add_argument('--robot', default=None,
                        help='robot parameter file (default: config/paper_robot.yaml)')
    parser.add_argument('--robot-description', metavar='URDF', default=None,
                        help='URDF of the arm: run its closed loop instead of the paper cases')
    parser.add_argument('--joints', nargs='+', default=None, metavar='NAME',
                        help="URDF: the joints to move (default: the URDF's movable joints)")
    parser.add_argument('--start', type=float, nargs='+', default=None, metavar='Q',
                        help='URDF: start position per joint [rad] (default 0)')
    parser.add_argument('--goal', type=float, nargs='+', default=None, metavar='Q',
                        help='URDF: goal position per joint [rad] (default start + 0.5)')
    parser.add_argument('--duration', type=float, default=DEFAULT_DURATION,
                        help=f'URDF: duration of the motion [s] (default {DEFAULT_DURATION:g})')
    parser.add_argument('--kp', type=float, nargs='+', default=None, metavar='KP',
                        help=f'one value or one per joint [N m/rad] (paper: {DEFAULT_KP}; '
                        'URDF: see --bandwidth)')
    parser.add_argument('--kd', type=float, nargs='+', default=None, metavar='KD',
                        help=f'one value or one per joint [N m s/rad] (paper: {DEFAULT_KD})')
    parser.add_argument('--bandwidth', type=float, default=DEFAULT_BANDWIDTH,
                        help='URDF without --kp/--kd: kp = M_ii w^2, kd = 2 M_ii w at the '
                        f'start [rad/s] (default {DEFAULT_BANDWIDTH:g})')
    parser.add_argument('--viscous', type=float, nargs='+', default=DEFAULT_VISCOUS[:1],
                        metavar='FV', help='viscous friction, one value or one per joint '
                        f'[N m s/rad] (default {DEFAULT_VISCOUS[0]:g})')
    parser.add_argument('--coulomb', type=float, nargs='+', default=DEFAULT_COULOMB[:1],
                        metavar='FC', help='Coulomb friction, one value or one per joint '
                        f'[N m] (default {DEFAULT_COULOMB[0]:g})')
    parser.add_argument('--payload-fraction', type=float, default=DEFAULT_PAYLOAD_FRACTION,
                        help='paper: unknown tip payload as a fraction of m2')
    parser.add_argument('--payload-mass', type=float, default=DEFAULT_URDF_PAYLOAD,
                        help=f'URDF: unknown payload [kg] (default {DEFAULT_URDF_PAYLOAD:g})')
    parser.add_argument('--payload-link', default='',
                        help='URDF: link carrying it (default: the child link of the last '
                        'joint)')
    parser.add_argument('--payload-offset', type=float, nargs=3, default=(),
                        metavar=('X', 'Y', 'Z'), help="URDF: its position in the link's "
                        'frame [m] (default 0)')
    parser.add_argument('--write-table', metavar='FILE', default=None,
                        help='also write the tables as Markdown, with this command on top')
    parser.add_argument('--ros', metavar='CASE', default=None,
                        help="run CASE (URDF: 'motion') through the ROS graph and record a bag "
                        'instead')
    parser.add_argument('--pd-only', action='store_true',
                        help='with --ros: run the controller without feedforward')
    parser.add_argument('--output', default=None, help='with --ros: bag directory '
                        '(default: runs/<date-time>/sim_<case>)')
    parser.add_argument('--domain-id', type=int, default=None)
    args = parser.parse_args(argv)
    if args.robot_description:
        if args.cases or args.robot:
            parser.error('--robot-description runs one motion of the URDF arm: give no paper '
                         'case and no --robot')
        if args.ros not in (None, 'motion'):
            parser.error("with --robot-description, --ros takes 'motion'")
    else:
        for case in args.cases + ([args.ros] if args.ros else []):
            if case not in PAPER_CASES:
                parser.error(f'unknown case {case!r}; known: {", ".join(PAPER_CASES)}')
    return args


def example_robot_data_dir():
    """Return example-robot-data's robots folder when it is installed (pip), else None."""
    import importlib.metadata
    try:
        distribution = importlib.metadata.distribution('example-robot-data')
    except importlib.metadata.PackageNotFoundError:
        return None
    return str(distribution.locate_file('cmeel.prefix/share/example-robot-data/robots'))


def command_text(argv) -> str:
    """Return the command line of ``argv``, example-robot-data's folder as $ROBOTS."""
    robots = example_robot_data_dir()
    words, uses_robots = [], False
    for word in argv:
        if robots and os.path.abspath(word).startswith(robots + os.sep):
            words.append('"$ROBOTS/' + os.path.relpath(os.path.abspath(word), robots) + '"')
            uses_robots = True
        else:
            words.append(shlex.quote(word))
    lines = []
    if uses_robots:
        lines += ['pip install example-robot-data   # the URDFs, no Python code',
                  'ROBOTS=$(python -c "import importlib.metadata as m; print(m.distribution('
                  "'example-robot-data').locate_file('cmeel.prefix/share/example-robot-data/"
                  "robots'))\")"]
    lines.append(' '.join(['python -m twolink_dynamics.tools.closed_loop_study'] + words))
    return '\n'.join(lines)


def write_table(path, argv, sections):
    """Write ``sections`` (Markdown text) to ``path`` with the command that made them on top."""
    text = ('<!-- Written by closed_loop_study --write-table; do not edit, run again. -->\n'
            '# Closed loop on the simulated arm\n\nMade with:\n\n```bash\n'
            f'{command_text(argv)}\n```\n\n' + '\n\n'.join(sections) + '\n')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(text)


def _ros_main(args, arm: GraphArm):
    bag = args.output or os.path.join('runs', time.strftime('%Y%m%d-%H%M%S'),
                                      f'sim_{arm.name}')
    os.makedirs(os.path.dirname(bag) or '.', exist_ok=True)
    from ..ros.processes import Interrupted, stop_on_signals
    with stop_on_signals():
        try:
            ros_run(arm, bag, args.domain_id, use_feedforward=not args.pd_only)
        except RuntimeError as exc:
            print(f'closed_loop_study: {exc}', file=sys.stderr)
            return 1
        except Interrupted as exc:
            print(f'closed_loop_study: interrupted by {exc.name}; every node was stopped '
                  f'(bag {bag} is cut short)', file=sys.stderr)
            return exc.exit_code
    print(f'{arm.name}: recorded the simulated run to {bag}')
    return 0


def urdf_main(args, argv):
    """Run the closed loop of the URDF arm (offline table or --ros)."""
    gains_note = ''
    try:
        study = urdf_study(args.robot_description, args.joints, args.start, args.goal,
                           args.duration, args.kp, args.kd, args.viscous, args.coulomb,
                           args.payload_mass, args.payload_link, args.payload_offset,
                           bandwidth=args.bandwidth)
        if args.kp is None or args.kd is None:
            gains_note = (f' (kp = M_ii w^2, kd = 2 M_ii w at the start, w = '
                          f'{args.bandwidth:g} rad/s)')
    except (RobotDescriptionError, ValueError, OSError) as exc:
        print(f'closed_loop_study: {exc}', file=sys.stderr)
        return 2
    if args.ros:
        return _ros_main(args, urdf_graph_arm(study))
    conditions = urdf_conditions(study, gains_note)
    print(f'Closed loop, PD + feedforward against PD alone. {conditions}\n')
    lines, _ = urdf_table(study)
    print('\n'.join(lines))
    if args.write_table:
        write_table(args.write_table, argv, [
            f'## {study.model.robot_name}: PD + feedforward against PD alone',
            conditions, '\n'.join(lines)])
    return 0


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse_args(argv)
    if args.robot_description:
        return urdf_main(args, argv)
    robot_path = args.robot or robot_file()
    try:
        params = load_robot_params(robot_path)
        kp = per_joint('kp', args.kp or DEFAULT_KP, 2, 0.0)
        kd = per_joint('kd', args.kd or DEFAULT_KD, 2, 0.0)
        viscous = per_joint('viscous', args.viscous, 2, 0.0)
        coulomb = per_joint('coulomb', args.coulomb, 2, 0.0)
    except (RobotParamsError, ValueError) as exc:
        print(f'closed_loop_study: {exc}', file=sys.stderr)
        return 2
    if args.ros:
        return _ros_main(args, paper_graph_arm(args.ros, robot_path, params, kp, kd))
    cases = args.cases or list(PAPER_CASES)
    print(f'robot {robot_path}: {params}\n')
    open_title = 'Open loop: feedforward alone, exact model, no friction (MuJoCo RK4, 1 ms)'
    print(open_title + '\n')
    open_lines, _ = open_loop_table(params, cases)
    print('\n'.join(open_lines), flush=True)
    options = study_options(params, viscous, coulomb, args.payload_fraction)
    closed_title = (f'Closed loop: kp = {list(kp)} N m/rad, kd = {list(kd)} N m s/rad; arm '
                    f'with viscous friction {list(viscous)} N m s/rad, Coulomb friction '
                    f'{list(coulomb)} N m and an unknown tip payload of '
                    f'{options.extra_payload_mass:g} kg')
    print(f'\n{closed_title}\n')
    lines, results = closed_loop_table(params, cases, options, kp, kd)
    print('\n'.join(lines))
    summary = reduction_summary(results, cases)
    print('\n' + summary)
    if args.write_table:
        write_table(args.write_table, argv, [
            f'## {open_title}', '\n'.join(open_lines), f'## {closed_title}', '\n'.join(lines),
            summary])
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
