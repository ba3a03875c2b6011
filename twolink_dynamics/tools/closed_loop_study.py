"""
Open-loop and closed-loop studies of the feedforward on the simulated (MuJoCo) arm.

Offline, without ROS, with the controller code of the effort_controller node
(:class:`twolink_dynamics.control.pd_feedforward.EffortController`):

- open loop: the feedforward alone (kp = kd = 0) on the exact model without friction;
- closed loop: PD with feedforward against PD alone, on an arm with viscous and Coulomb
  friction and an extra payload (20 % of m2 at the tip by default) the model does not know.

``--ros CASE`` runs one case through the real ROS graph instead (trajectory_node,
dynamics_node, effort_controller and sim_arm as processes with use_sim_time) and records
/joint_states and the other topics to a bag.
"""

import argparse
import math
import os
import sys
import tempfile
import time
from typing import NamedTuple

import numpy as np

from ..config_paths import case_file, robot_file
from ..control.pd_feedforward import EffortController
from ..model.bang_bang_profile import bang_bang_profile
from ..model.paper_cases import PAPER_CASES
from ..model.robot_params import load_robot_params, RobotParams, RobotParamsError
from ..model.torque_split import torque_split_one
from ..sim.mujoco_model import SimArm, SimOptions, simulate

#: Gains of the closed-loop study, per joint: kp [N m/rad], kd [N m s/rad].
DEFAULT_KP = (100.0, 100.0)
DEFAULT_KD = (10.0, 10.0)
#: Friction of the closed-loop study's arm, per joint (unknown to the model).
DEFAULT_VISCOUS = (0.1, 0.1)
DEFAULT_COULOMB = (0.1, 0.1)
#: Unknown payload of the closed-loop study, as a fraction of m2, at the tip.
DEFAULT_PAYLOAD_FRACTION = 0.2


class CaseResult(NamedTuple):
    """Tracking errors [rad] of one simulated case, per joint."""

    case: str
    final: np.ndarray
    peak: np.ndarray
    rms: np.ndarray
    run: object


def reference_for(case):
    """Return ``reference(t) -> (q, qd, qdd)`` of a paper case's bang-bang motion."""
    paper = PAPER_CASES[case]
    start, goal, duration = paper.start_positions, paper.goal_positions, paper.duration

    def reference(t):
        motion = bang_bang_profile([t], start, goal, duration)
        return motion.q[0], motion.qd[0], motion.qdd[0]
    return reference


def run_case(case, model_params: RobotParams, arm: SimArm, kp, kd, use_feedforward=True,
             setpoint_rate=None, hold=0.0) -> CaseResult:
    """
    Simulate one paper case with :class:`EffortController`; return its tracking errors.

    Setpoints and the feedforward (TOTAL of ``model_params``, from the exact bang-bang
    accelerations) reach the controller stamped like the samples of trajectory_node at
    ``setpoint_rate`` (default: the simulation rate); errors are over the whole run.
    """
    paper = PAPER_CASES[case]
    reference = reference_for(case)
    events = []
    controller = EffortController(kp, kd, use_feedforward, max_age=1.0,
                                  on_event=lambda state, text: events.append(state))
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
            controller.add_feedforward(due_ns,
                                       torque_split_one(model_params, q_des, qd_des, qdd_des)[-1])
            last_ns[0] = due_ns
        command = controller.update(now_ns, q, qd)
        return command.effort, command.feedforward

    run = simulate(arm, paper.duration, control, lambda t: reference(t)[:2], hold=hold)
    if set(events) != {'tracking'}:
        raise RuntimeError(f'{case}: the controller left tracking: {events}')
    error = run.q - run.q_des
    return CaseResult(case, np.abs(error[-1]), np.abs(error).max(axis=0),
                      np.sqrt(np.mean(error ** 2, axis=0)), run)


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


# ROS run ------------------------------------------------------------------------------------
SIM_ARM = 'twolink_dynamics.nodes.sim_arm'
CONTROLLER = 'twolink_dynamics.nodes.effort_controller'
DYNAMICS = 'twolink_dynamics.nodes.dynamics_node'
TRAJECTORY = 'twolink_dynamics.nodes.trajectory_node'
RECORDER = 'twolink_dynamics.nodes.bag_recorder'
BAG_TOPICS = ['/joint_states', 'joint_setpoints', 'feedforward_effort', 'effort_command']


def sim_arm_args(params: RobotParams, case, viscous=DEFAULT_VISCOUS, coulomb=DEFAULT_COULOMB,
                 payload_fraction=DEFAULT_PAYLOAD_FRACTION, real_time_factor=1.0):
    """Return the ``-p`` arguments of sim_arm for the closed-loop study's arm."""
    start = PAPER_CASES[case].start_positions
    return ['-p', f'initial_positions:=[{start[0]!r}, {start[1]!r}]',
            '-p', f'viscous_friction:=[{float(viscous[0])!r}, {float(viscous[1])!r}]',
            '-p', f'coulomb_friction:=[{float(coulomb[0])!r}, {float(coulomb[1])!r}]',
            '-p', f'extra_payload_mass:={payload_fraction * params.m2!r}',
            '-p', f'real_time_factor:={float(real_time_factor)!r}']


def start_sim_graph(group, robot_path, case, params, bag=None, use_feedforward=True,
                    kp=DEFAULT_KP, kd=DEFAULT_KD, rate=1000.0, extra_sim_args=(),
                    real_time_factor=1.0):
    """
    Start sim_arm, effort_controller, dynamics_node (and bag_recorder) in ``group``.

    trajectory_node is not started: call :func:`start_trajectory` once the others are up.
    Returns a dict of the processes by name.
    """
    sim_time = ['-p', 'use_sim_time:=true']
    processes = {}
    arm_args = sim_arm_args(params, case, real_time_factor=real_time_factor)
    processes['sim_arm'] = group.start(SIM_ARM, [
        '--params-file', robot_path, *arm_args, '-p', f'rate:={float(rate)!r}',
        *extra_sim_args])
    processes['effort_controller'] = group.start(CONTROLLER, [
        *sim_time, '-p', f'kp:=[{kp[0]!r}, {kp[1]!r}]', '-p', f'kd:=[{kd[0]!r}, {kd[1]!r}]',
        '-p', f'use_feedforward:={str(bool(use_feedforward)).lower()}',
        # sim_arm steps in lockstep with the controller, and the controller waits for fresh
        # setpoints and feedforward: simulated time never runs ahead of the ROS pipeline.
        '-p', 'wait_for_inputs:=true'])
    # dynamics_node opens its input once the controller (and the recorder) can hear it.
    listeners = 1 + (bag is not None)
    processes['dynamics_node'] = group.start(DYNAMICS, [
        '--params-file', robot_path, *sim_time, '-p', f'wait_for_subscribers:={listeners}'])
    if bag is not None:
        topics = ', '.join(BAG_TOPICS)
        processes['bag_recorder'] = group.start(RECORDER, [
            '--params-file', robot_path, '--params-file', case_file(case), *sim_time,
            '-p', f'output:={bag}', '-p', f'topics:=[{topics}]', '-p', 'overwrite:=true'])
    return processes


def start_trajectory(group, case, rate=1000.0, subscribers=3):
    """Start trajectory_node with use_sim_time, holding the goal after the motion."""
    return group.start(TRAJECTORY, [
        '--params-file', case_file(case), '-p', 'use_sim_time:=true',
        '-p', f'rate:={float(rate)!r}', '-p', f'wait_for_subscribers:={int(subscribers)}',
        '-p', 'hold_goal:=true'])


def ros_run(case, robot_path, bag, domain_id=None, log_dir=None, use_feedforward=True,
            timeout=60.0, rate=1000.0, setpoint_rate=100.0, hold=0.5):
    """Run ``case`` through the ROS graph and record it to ``bag``; return the bag path."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from ..ros.collector import Collector
    from ..ros.processes import holding_signals, isolated_env, ProcessGroup, wait_until
    from .run_case import default_domain_id

    params = load_robot_params(robot_path)
    domain_id = default_domain_id() if domain_id is None else domain_id
    log_dir = log_dir or tempfile.mkdtemp(prefix=f'twolink_sim_{case}_')
    context = rclpy.Context()
    # The tool's own handlers (main: stop_on_signals) stop the nodes; rclpy's would shut the
    # context down under the running graph.
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    collector = Collector({'/joint_states': JointState, 'joint_setpoints': JointState},
                          name=f'closed_loop_study_{os.getpid()}', context=context)
    executor.add_node(collector)
    duration = PAPER_CASES[case].duration
    try:
        with ProcessGroup(isolated_env(domain_id), log_dir) as group:
            processes = start_sim_graph(group, robot_path, case, params, bag,
                                        use_feedforward, rate=rate)
            # joint_setpoints: effort_controller, dynamics_node, bag_recorder.
            trajectory = start_trajectory(group, case, setpoint_rate, subscribers=3)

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
                raise RuntimeError(f'{case}: the simulated run did not complete\n{text}')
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
        'feedforward on the MuJoCo arm (offline), or one case through the ROS graph (--ros).')
    parser.add_argument('cases', nargs='*', metavar='CASE',
                        help=f'paper cases (default: all of {", ".join(PAPER_CASES)})')
    parser.add_argument('--robot', default=None,
                        help='robot parameter file (default: config/paper_robot.yaml)')
    parser.add_argument('--kp', type=float, nargs=2, default=DEFAULT_KP, metavar=('J1', 'J2'))
    parser.add_argument('--kd', type=float, nargs=2, default=DEFAULT_KD, metavar=('J1', 'J2'))
    parser.add_argument('--viscous', type=float, nargs=2, default=DEFAULT_VISCOUS,
                        metavar=('J1', 'J2'), help='viscous friction [N m s/rad]')
    parser.add_argument('--coulomb', type=float, nargs=2, default=DEFAULT_COULOMB,
                        metavar=('J1', 'J2'), help='Coulomb friction [N m]')
    parser.add_argument('--payload-fraction', type=float, default=DEFAULT_PAYLOAD_FRACTION,
                        help='unknown tip payload as a fraction of m2')
    parser.add_argument('--ros', metavar='CASE', default=None,
                        help='run CASE through the ROS graph and record a bag instead')
    parser.add_argument('--pd-only', action='store_true',
                        help='with --ros: run the controller without feedforward')
    parser.add_argument('--output', default=None, help='with --ros: bag directory '
                        '(default: runs/<date-time>/sim_<case>)')
    parser.add_argument('--domain-id', type=int, default=None)
    args = parser.parse_args(argv)
    for case in args.cases + ([args.ros] if args.ros else []):
        if case not in PAPER_CASES:
            parser.error(f'unknown case {case!r}; known: {", ".join(PAPER_CASES)}')
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    robot_path = args.robot or robot_file()
    try:
        params = load_robot_params(robot_path)
    except RobotParamsError as exc:
        print(f'closed_loop_study: {exc}', file=sys.stderr)
        return 2
    if args.ros:
        bag = args.output or os.path.join('runs', time.strftime('%Y%m%d-%H%M%S'),
                                          f'sim_{args.ros}')
        os.makedirs(os.path.dirname(bag) or '.', exist_ok=True)
        from ..ros.processes import Interrupted, stop_on_signals
        with stop_on_signals():
            try:
                ros_run(args.ros, robot_path, bag, args.domain_id,
                        use_feedforward=not args.pd_only)
            except RuntimeError as exc:
                print(f'closed_loop_study: {exc}', file=sys.stderr)
                return 1
            except Interrupted as exc:
                print(f'closed_loop_study: interrupted by {exc.name}; every node was stopped '
                      f'(bag {bag} is cut short)', file=sys.stderr)
                return exc.exit_code
        print(f'{args.ros}: recorded the simulated run to {bag}')
        return 0
    cases = args.cases or list(PAPER_CASES)
    print(f'robot {robot_path}: {params}\n')
    print('Open loop: feedforward alone, exact model, no friction (MuJoCo RK4, 1 ms)\n')
    lines, _ = open_loop_table(params, cases)
    print('\n'.join(lines), flush=True)
    options = study_options(params, args.viscous, args.coulomb, args.payload_fraction)
    print(f'\nClosed loop: kp = {list(args.kp)} N m/rad, kd = {list(args.kd)} N m s/rad; '
          f'arm with viscous friction {list(args.viscous)} N m s/rad, Coulomb friction '
          f'{list(args.coulomb)} N m and an unknown tip payload of '
          f'{options.extra_payload_mass:g} kg\n')
    lines, results = closed_loop_table(params, cases, options, args.kp, args.kd)
    print('\n'.join(lines))
    print('\n' + reduction_summary(results, cases))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
