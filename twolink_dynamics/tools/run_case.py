"""
The main job: run paper cases through the real ROS graph and report peak torques.

Each case starts ``dynamics_node`` and ``trajectory_node`` as separate processes on an
isolated graph, collects every message they publish, checks that nothing was lost and prints
the peak |ACC|, |CENT|, |COR|, |GRV| and |TOTAL| per joint.
"""

import argparse
import os
import sys
import tempfile
import time
from typing import NamedTuple

import rclpy
from rclpy.executors import SingleThreadedExecutor

from ..config_paths import case_file, robot_file
from ..model.bang_bang_profile import sample_count
from ..model.paper_cases import PAPER_CASES
from ..model.robot_params import load_robot_params, RobotParamsError
from ..model.torque_split import PART_LABELS, PARTS
from ..nodes.dynamics_node import PART_TOPICS
from ..ros.collector import Collector
from ..ros.processes import isolated_env, ProcessGroup, wait_until

DYNAMICS = 'twolink_dynamics.nodes.dynamics_node'
TRAJECTORY = 'twolink_dynamics.nodes.trajectory_node'


class RunError(RuntimeError):
    """A run did not complete: a node failed, or messages were lost."""


class CaseRun(NamedTuple):
    """What one case produced: the collector's messages and the expected sample count."""

    case: str
    expected: int
    messages: dict
    parameters: dict


def default_domain_id():
    """ROS_DOMAIN_ID if set, else one derived from the process id (an isolated graph)."""
    if os.environ.get('ROS_DOMAIN_ID'):
        return int(os.environ['ROS_DOMAIN_ID'])
    return 100 + os.getpid() % 100


def run_case(case, robot_path, rate=100.0, input_topic='joint_states', domain_id=None,
             log_dir=None, timeout=60.0, extra_trajectory_args=(), extra_dynamics_args=()):
    """Run one case end to end; return a CaseRun with every message received."""
    domain_id = default_domain_id() if domain_id is None else domain_id
    env = isolated_env(domain_id)
    log_dir = log_dir or tempfile.mkdtemp(prefix=f'twolink_{case}_')
    duration = PAPER_CASES[case].duration if case in PAPER_CASES else None
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    executor = SingleThreadedExecutor(context=context)
    collector = None
    try:
        collector = Collector(name=f'twolink_run_collector_{os.getpid()}', context=context)
        executor.add_node(collector)
        with ProcessGroup(env, log_dir) as group:
            dynamics = group.start(DYNAMICS, [
                '--params-file', robot_path, '-p', f'input:={input_topic}',
                *extra_dynamics_args])
            feedforward_topics = list(PART_TOPICS.values())
            if not wait_until(lambda: collector.publishers_matched(feedforward_topics),
                              timeout, executor.spin_once):
                raise RunError(f'{case}: dynamics_node did not come up:\n{dynamics.output()}')
            trajectory = group.start(TRAJECTORY, [
                '--params-file', case_file(case) if case in PAPER_CASES else robot_path,
                '-p', f'rate:={float(rate)}',
                '-p', 'wait_for_subscribers:=2' if input_topic == 'joint_states'
                else 'wait_for_subscribers:=1',
                '-p', 'wait_for_trajectory_subscribers:='
                + ('1' if input_topic == 'joint_states' else '2'),
                *extra_trajectory_args])
            expected = sample_count(duration, rate) + 1 if duration else None
            if not wait_until(lambda: trajectory.poll() is not None, timeout + (duration or 0),
                              executor.spin_once):
                raise RunError(f'{case}: trajectory_node did not finish in time')
            if trajectory.poll() != 0:
                raise RunError(f'{case}: trajectory_node failed (exit {trajectory.poll()}):\n'
                               f'{trajectory.output()}')
            complete = wait_until(
                lambda: all(collector.count(t) >= expected for t in feedforward_topics),
                10.0, executor.spin_once)
            # Let a final diagnostics report arrive, then end the dynamics node.
            wait_until(lambda: False, 1.2, executor.spin_once)
            if dynamics.poll() is not None:
                raise RunError(f'{case}: dynamics_node died:\n{dynamics.output()}')
        counts = {t: collector.count(t) for t in collector.messages}
        if not complete:
            raise RunError(f'{case}: expected {expected} samples per feedforward topic, '
                           f'received {counts}')
        return CaseRun(case, expected, {t: list(m) for t, m in collector.messages.items()},
                       {'case': case, 'rate': rate, 'input': input_topic})
    finally:
        if collector is not None:
            collector.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=context)


def peak_table(run: CaseRun, joint_names=('joint1', 'joint2')):
    """Peak |torque| [N m] per part and joint from the received feedforward messages."""
    peaks = {}
    for part in PARTS:
        values = [msg.effort for msg in run.messages[PART_TOPICS[part]]]
        peaks[part] = [max((abs(v[j]) for v in values), default=0.0)
                       for j in range(len(joint_names))]
    return peaks


def format_peak_table(run: CaseRun, joint_names=('joint1', 'joint2')):
    peaks = peak_table(run, joint_names)
    lines = [f'{run.case}: {run.expected} samples per topic received',
             f'  {"peak |tau| [N m]":<18}' + ''.join(f'{j:>12}' for j in joint_names)]
    for part in PARTS:
        lines.append(f'  {PART_LABELS[part]:<18}' + ''.join(f'{v:12.6f}' for v in peaks[part]))
    return '\n'.join(lines)


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='run_case', description='Run paper cases through trajectory_node and '
        'dynamics_node (separate processes, isolated graph) and print peak torques.')
    parser.add_argument('cases', nargs='*', metavar='CASE',
                        help=f'paper cases to run (default: all of {", ".join(PAPER_CASES)})')
    parser.add_argument('--robot', default=None,
                        help='robot parameter file (default: config/paper_robot.yaml)')
    parser.add_argument('--rate', type=float, default=100.0, help='setpoint rate [Hz]')
    parser.add_argument('--input', choices=('joint_states', 'joint_trajectory'),
                        default='joint_states', help='dynamics_node input topic')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID of the run graph (default: $ROS_DOMAIN_ID, else '
                        'one derived from the process id)')
    parser.add_argument('--log-dir', default=None, help='where node logs go (default: temp)')
    args = parser.parse_args(argv)
    unknown = [c for c in args.cases if c not in PAPER_CASES]
    if unknown:
        parser.error(f'unknown case(s) {unknown}; known: {", ".join(PAPER_CASES)}')
    if not args.rate > 0:
        parser.error('--rate must be > 0')
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    robot_path = args.robot or robot_file()
    try:
        robot = load_robot_params(robot_path)
    except RobotParamsError as exc:
        print(f'run_case: {exc}', file=sys.stderr)
        return 2
    cases = args.cases or list(PAPER_CASES)
    print(f'robot {robot_path}: {robot} (the paper gives no numbers: assumed values)')
    for i, case in enumerate(cases, 1):
        started = time.monotonic()
        print(f'[{i}/{len(cases)}] {case} ...', flush=True)
        try:
            run = run_case(case, robot_path, args.rate, args.input, args.domain_id,
                           args.log_dir)
        except RunError as exc:
            print(f'run_case: {exc}', file=sys.stderr)
            return 1
        print(format_peak_table(run), f'\n  ({time.monotonic() - started:.1f} s)', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
