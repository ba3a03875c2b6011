"""
The main job: run paper cases through the real ROS graph and report peak torques.

Each case starts ``dynamics_node`` and ``trajectory_node`` as separate processes on an
isolated graph, collects every message they publish, checks that nothing was lost and prints
the peak |ACC|, |CENT|, |COR|, |GRV| and |TOTAL| per joint.

Every run is checked (docs/reliability.md): each data topic must have received exactly N + 1
samples, each stamp once (a second graph on the same domain duplicates them), and the bag
must hold exactly what the run's own subscriber received.  SIGINT, SIGTERM and SIGHUP stop
every node and exit 128 + the signal (130 for Ctrl-C) with one line; a bag cut short says
so in its metadata.
"""

import argparse
import os
import sys
import tempfile
import time
from typing import NamedTuple

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ..bag.completeness import bag_custom_data, partial_line
from ..bag.reader import BagReader
from ..bag.typestore import BagError
from ..config_paths import case_file, robot_file
from ..model.bang_bang_profile import sample_count
from ..model.motion import motion_from_parameters, MotionError
from ..model.paper_cases import PAPER_CASES
from ..model.robot_params import load_robot_params, RobotParamsError
from ..model.torque_split import PART_LABELS, PARTS
from ..model.urdf_model import RobotDescriptionError, UrdfChainModel
from ..nodes.dynamics_node import PART_TOPICS
from ..ros.collector import Collector
from ..ros.node_main import EXECUTORS
from ..ros.parameter_sources import ParameterSourceError, read_params_file
from ..ros.processes import (
    holding_signals, Interrupted, isolated_env, ProcessGroup, stop_on_signals, wait_until)
from ..ros.stamps import stamp_to_ns

DYNAMICS = 'twolink_dynamics.nodes.dynamics_node'
TRAJECTORY = 'twolink_dynamics.nodes.trajectory_node'
RECORDER = 'twolink_dynamics.nodes.bag_recorder'
#: Topics of which a run publishes exactly N + 1 samples (besides the feedforward parts).
SETPOINT_TOPICS = ('joint_setpoints', 'joint_setpoint_trajectory')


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


def _recorder_subscribed(node, topics):
    """Tell whether bag_recorder's subscriptions to all ``topics`` are in the graph."""
    return all(any(info.node_name == 'bag_recorder'
                   for info in node.get_subscriptions_info_by_topic(topic))
               for topic in topics)


def motion_file_duration(path: str) -> float:
    """Return the duration T [s] of the motion a trajectory_node params file describes."""
    try:
        document = read_params_file(path)
        values = {}
        for key in ('/**', 'trajectory_node', '/trajectory_node'):
            values.update(document.get(key, {}).get('ros__parameters', {}))
        return motion_from_parameters(values).duration
    except (ParameterSourceError, MotionError) as exc:
        raise RunError(f'motion file {path!r}: {exc}') from None


def run_case(case, robot_path, rate=100.0, input_topic='joint_states', domain_id=None,
             log_dir=None, timeout=60.0, bag=None, storage='mcap', overwrite=False,
             progress=None, executor='single_threaded', robot_description=None,
             motion=None):
    """
    Run one case end to end; return a CaseRun with every message received.

    With ``bag`` (a directory), a bag_recorder process records the run there, and the run
    fails unless the bag holds every message the in-process collector received.
    ``executor`` is what the node processes spin with (``single_threaded`` or ``events``).
    ``robot_description``: a URDF file the dynamics node computes instead of the paper arm
    of ``robot_path``. ``motion``: a trajectory_node params file (joint_names,
    start_positions, goal_positions, duration) run instead of the paper case ``case``,
    which then only names the run.
    """
    domain_id = default_domain_id() if domain_id is None else domain_id
    env = isolated_env(domain_id)
    log_dir = log_dir or tempfile.mkdtemp(prefix=f'twolink_{case}_')
    case_params = motion or case_file(case)
    duration = motion_file_duration(motion) if motion else PAPER_CASES[case].duration
    if robot_description:
        # The motion file's /** section (joint_names, gravity, ...) is the URDF arm's too.
        robot_args = ['-p', f'robot_description_file:={robot_description}',
                      '--params-file', case_params]
    else:
        robot_args = ['--params-file', robot_path]
    expected = sample_count(duration, rate) + 1
    feedforward_topics = list(PART_TOPICS.values())
    counted_topics = feedforward_topics + list(SETPOINT_TOPICS)
    spin_with = ['-p', f'executor:={executor}']
    context = rclpy.Context()
    # No rclpy signal handlers: SIGINT/SIGTERM must not shut the context down under us, the
    # tool's own handlers (stop_on_signals) stop the nodes in order.
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    collector_executor = SingleThreadedExecutor(context=context)
    collector = None

    def spin_until(predicate, seconds):
        return wait_until(predicate, seconds, collector_executor.spin_once)

    try:
        collector = Collector(name=f'twolink_run_collector_{os.getpid()}', context=context)
        collector_executor.add_node(collector)
        with ProcessGroup(env, log_dir) as group:
            recorder = None
            if bag is not None:
                recorder = group.start(RECORDER, [
                    *robot_args, '--params-file', case_params,
                    '-p', f'rate:={float(rate)}', '-p', f'input:={input_topic}',
                    '-p', f'output:={bag}', '-p', f'storage:={storage}',
                    '-p', f'overwrite:={str(bool(overwrite)).lower()}',
                    '-p', f'expected_samples:={expected}', *spin_with])
            listeners = 1 + (recorder is not None)  # the collector, the recorder
            # dynamics_node opens its input once its writers have matched both listeners:
            # nothing it computes is then lost to a reader it does not know yet.
            dynamics = group.start(DYNAMICS, [
                *robot_args, '-p', f'input:={input_topic}', *spin_with,
                '-p', f'wait_for_subscribers:={listeners}',
                '-p', f'wait_for_part_subscribers:={listeners}'])
            recorder_ready = (lambda: True) if recorder is None else (
                lambda: _recorder_subscribed(collector, feedforward_topics + ['/diagnostics']))
            if not spin_until(lambda: collector.publishers_matched(feedforward_topics)
                              and recorder_ready(), timeout):
                for process in (dynamics, recorder):
                    if process is not None and process.poll() is not None:
                        raise RunError(f'{case}: {process.name} failed:\n{process.output()}')
                raise RunError(f'{case}: dynamics_node/bag_recorder did not come up')
            dynamics_on_states = input_topic == 'joint_states'
            trajectory = group.start(TRAJECTORY, [
                '--params-file', case_params, '-p', f'rate:={float(rate)}',
                '-p', f'wait_for_subscribers:={listeners + dynamics_on_states}',
                '-p', f'wait_for_trajectory_subscribers:={listeners + (not dynamics_on_states)}',
                *spin_with])

            def finished():
                if progress is not None:
                    progress(collector.count('feedforward_effort'), expected)
                return trajectory.poll() is not None
            if not spin_until(finished, timeout + duration):
                raise RunError(f'{case}: trajectory_node did not finish in time')
            if trajectory.poll() != 0:
                raise RunError(f'{case}: trajectory_node failed (exit {trajectory.poll()}):\n'
                               f'{trajectory.output()}')
            # The exact check (_check_samples) comes after the nodes have ended.
            spin_until(lambda: all(collector.count(t) >= expected for t in counted_topics),
                       10.0)
            # Let a final diagnostics report arrive, then end the nodes.
            spin_until(lambda: False, 1.2)
            for process in (dynamics, recorder):
                if process is not None and process.poll() is not None:
                    raise RunError(f'{case}: {process.name} died:\n{process.output()}')
            if recorder is not None and recorder.stop() != 0:
                raise RunError(f'{case}: bag_recorder failed:\n{recorder.output()}')
        _check_samples(case, collector.messages, counted_topics, expected, domain_id)
        if bag is not None:
            _check_bag(case, bag, collector.messages)
        return CaseRun(case, expected, {t: list(m) for t, m in collector.messages.items()},
                       {'case': case, 'rate': rate, 'input': input_topic, 'bag': bag})
    finally:
        with holding_signals():
            if collector is not None:
                collector.destroy_node()
            collector_executor.shutdown()
            rclpy.shutdown(context=context)


def _check_samples(case, messages, topics, expected, domain_id):
    """Fail unless every topic of ``topics`` received exactly ``expected`` stamps, each once."""
    problems, duplicated = [], False
    for topic in topics:
        stamps = [stamp_to_ns(m.header.stamp) for m in messages[topic]]
        repeated = len(stamps) - len(set(stamps))
        if repeated:
            duplicated = True
            problems.append(f'{topic}: {len(stamps)} samples, {repeated} of them a stamp '
                            'received before (duplicates)')
        elif len(stamps) != expected:
            problems.append(f'{topic}: {len(stamps)} samples')
    if not problems:
        return
    hint = (f' Another publisher is on ROS domain {domain_id} (a second run_case, node or '
            'bag replay?): give each run a domain of its own (--domain-id).' if duplicated
            else '')
    raise RunError(f'{case}: expected exactly {expected} samples per topic, each stamp once; '
                   f'{"; ".join(problems)}.{hint}')


def _fingerprint(msg):
    """Return what identifies one received sample: its stamp and its joint values."""
    stamp = stamp_to_ns(msg.header.stamp)
    if hasattr(msg, 'effort'):
        return (stamp, tuple(msg.name), tuple(float(v) for v in msg.position),
                tuple(float(v) for v in msg.velocity), tuple(float(v) for v in msg.effort))
    return (stamp, tuple(msg.joint_names), len(msg.points))


def _check_bag(case, bag, messages):
    """Fail unless the bag holds exactly the samples the collector got on every data topic."""
    received = {t: sorted(_fingerprint(m) for m in msgs) for t, msgs in messages.items()
                if t != '/diagnostics'}
    recorded = {t: [] for t in received}
    with BagReader(bag) as reader:
        wanted = [name for name in reader.topics if name.lstrip('/') in received]
        for message in reader.messages(wanted):
            recorded[message.topic.lstrip('/')].append(_fingerprint(message.msg))
    differ = {t: (len(received[t]), len(recorded[t])) for t in received
              if sorted(recorded[t]) != received[t]}
    if differ:
        raise RunError(f'{case}: bag {bag} disagrees with what was received '
                       f'(received, recorded): {differ}')


def run_joint_names(run: CaseRun):
    """Return the joint names of a run, as its feedforward messages give them."""
    messages = run.messages[PART_TOPICS['total']]
    return list(messages[0].name) if messages else ['joint1', 'joint2']


def peak_table(run: CaseRun, joint_names=None):
    """Peak |torque| [N m] per part and joint from the received feedforward messages."""
    joint_names = run_joint_names(run) if joint_names is None else joint_names
    peaks = {}
    for part in PARTS:
        values = [msg.effort for msg in run.messages[PART_TOPICS[part]]]
        peaks[part] = [max((abs(v[j]) for v in values), default=0.0)
                       for j in range(len(joint_names))]
    return peaks


def format_peak_table(run: CaseRun, joint_names=None):
    """Return the peak table as text: one row per part, one column per joint."""
    joint_names = run_joint_names(run) if joint_names is None else joint_names
    peaks = peak_table(run, joint_names)
    width = max([12] + [len(j) + 2 for j in joint_names])
    lines = [f'{run.case}: {run.expected} samples per topic received',
             f'  {"peak |tau| [N m]":<18}' + ''.join(f'{j:>{width}}' for j in joint_names)]
    for part in PARTS:
        lines.append(f'  {PART_LABELS[part]:<18}'
                     + ''.join(f'{v:{width}.6f}' for v in peaks[part]))
    return '\n'.join(lines)


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='run_case', description='Run paper cases through trajectory_node, dynamics_node '
        'and bag_recorder (separate processes, isolated graph), record each to a bag and '
        'print peak torques.')
    parser.add_argument('cases', nargs='*', metavar='CASE',
                        help=f'paper cases to run (default: all of {", ".join(PAPER_CASES)})')
    parser.add_argument('--robot-description', default=None, metavar='URDF',
                        help='URDF file of the arm to compute (default: the paper arm of '
                        '--robot)')
    parser.add_argument('--motion', default=None, metavar='PARAMS_FILE',
                        help='trajectory_node params file of the motion to run (joint_names, '
                        'start_positions, goal_positions, duration) instead of paper cases')
    parser.add_argument('--robot', default=None,
                        help='robot parameter file (default: config/paper_robot.yaml)')
    parser.add_argument('--rate', type=float, default=100.0, help='setpoint rate [Hz]')
    parser.add_argument('--input', choices=('joint_states', 'joint_trajectory'),
                        default='joint_states', help='dynamics_node input topic')
    parser.add_argument('--output', default=None,
                        help='folder for the bags, one per case (default: runs/<date-time>)')
    parser.add_argument('--no-record', action='store_true', help='do not record bags')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace bags already in the output folder')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID of the run graph (default: $ROS_DOMAIN_ID, else '
                        'one derived from the process id)')
    parser.add_argument('--log-dir', default=None, help='where node logs go (default: temp)')
    parser.add_argument('--executor', choices=EXECUTORS, default='single_threaded',
                        help='executor the node processes spin with')
    args = parser.parse_args(argv)
    unknown = [c for c in args.cases if c not in PAPER_CASES]
    if unknown:
        parser.error(f'unknown case(s) {unknown}; known: {", ".join(PAPER_CASES)}')
    if not args.rate > 0:
        parser.error('--rate must be > 0')
    if args.motion and args.cases:
        parser.error('give paper cases or --motion, not both')
    for path in (args.motion, args.robot_description):
        if path and not os.path.isfile(path):
            parser.error(f'no such file: {path}')
    return args


def progress_bar(label):
    """Return a callback drawing ``label [#####.....] k/n`` on one terminal line."""
    interactive = sys.stdout.isatty()
    shown = [-1]

    def draw(done, total):
        filled = int(30 * min(done, total) / max(total, 1))
        if interactive and filled != shown[0]:
            shown[0] = filled
            print(f'\r{label} [{"#" * filled}{"." * (30 - filled)}] {done}/{total}', end='',
                  flush=True)
    return draw


def _output_folder(path):
    """Create the bag folder ``path``; return None, or one line saying why it cannot be used."""
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        where = f' ({exc.filename})' if exc.filename and str(exc.filename) != path else ''
        return f'cannot write bags to --output {path}: {reason}{where}'
    return None


def _interrupted_line(exc, bag):
    """Return the one line printed when a signal stopped the run."""
    line = f'run_case: interrupted by {exc.name}; every node was stopped'
    if bag is not None and os.path.isdir(bag):
        partial = partial_line(bag_custom_data(bag))
        line += f'; {bag}: {partial}' if partial else f'; bag {bag} kept'
    return line


def main(argv=None):
    """Run the command line; return the exit status (128 + signal when interrupted)."""
    current = {'bag': None}
    with stop_on_signals():
        try:
            return _main(argv, current)
        except Interrupted as exc:
            if sys.stdout.isatty():
                print()
            print(_interrupted_line(exc, current['bag']), file=sys.stderr, flush=True)
            return exc.exit_code


def _main(argv, current):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    robot_path = args.robot or robot_file()
    try:
        robot = load_robot_params(robot_path)
    except RobotParamsError as exc:
        print(f'run_case: {exc}', file=sys.stderr)
        return 2
    try:
        if args.motion:
            motion_file_duration(args.motion)
        if args.robot_description:
            UrdfChainModel.from_urdf_file(args.robot_description)
    except (RunError, RobotDescriptionError) as exc:
        print(f'run_case: {exc}', file=sys.stderr)
        return 2
    if args.motion:
        cases = [os.path.splitext(os.path.basename(args.motion))[0]]
    else:
        cases = args.cases or list(PAPER_CASES)
    output = None
    if not args.no_record:
        output = args.output or os.path.join('runs', time.strftime('%Y%m%d-%H%M%S'))
        problem = _output_folder(output)
        if problem:
            print(f'run_case: {problem}', file=sys.stderr)
            return 2
    if args.robot_description:
        print(f'robot {args.robot_description} (URDF)')
    else:
        print(f'robot {robot_path}: {robot} (the paper gives no numbers: assumed values)')
    for i, case in enumerate(cases, 1):
        started = time.monotonic()
        label = f'[{i}/{len(cases)}] {case}'
        print(f'{label} ...', flush=True)
        bag = None if output is None else os.path.join(output, case)
        current['bag'] = bag
        try:
            run = run_case(case, robot_path, args.rate, args.input, args.domain_id,
                           args.log_dir, bag=bag, storage=args.storage,
                           overwrite=args.overwrite, progress=progress_bar(label),
                           executor=args.executor, robot_description=args.robot_description,
                           motion=args.motion)
        except (RunError, BagError) as exc:
            print(f'\nrun_case: {exc}', file=sys.stderr)
            return 1
        if sys.stdout.isatty():
            print()
        recorded = f', recorded to {bag}' if bag else ''
        print(format_peak_table(run), f'\n  ({time.monotonic() - started:.1f} s{recorded})',
              flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
