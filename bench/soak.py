"""
Soak run: trajectory_node at 1 kHz for 10 minutes into dynamics_node and bag_recorder.

Every node runs as a separate process on an isolated graph (ROS_DOMAIN_ID 231 unless
``--domain-id``).  The trajectory node runs fig22's start and goal over a motion of
``--minutes`` minutes, so it publishes exactly N + 1 = minutes * 60 * rate + 1 samples and
then exits.  An in-process counter subscribes to ``joint_setpoints`` and
``feedforward_effort``, checks that the stamps arrive once each and in order, and the bag is
read back at the end.  Every 10 s the VmRSS of each node process is read from
/proc/<pid>/status.

Verdict: no loss on any counted topic (collector and bag hold N + 1 of each), every process
alive until the end (the trajectory node exits 0, the recorder exits 0 on SIGINT), and no
process's RSS grows by more than ``--bound-mb`` (20 MB) above its value at the end of the
warm-up (the first minute, or a third of the run if that is shorter).  Exit status 0 if all
hold, 1 otherwise.

    python bench/soak.py [--minutes 10] [--rate 1000] [--domain-id 231]
                         [--executor single_threaded|events] [--markdown FILE]
"""

import argparse
import datetime
import os
import shutil
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from twolink_dynamics.bag.reader import BagReader  # noqa: E402
from twolink_dynamics.config_paths import case_file, robot_file  # noqa: E402
from twolink_dynamics.model.bang_bang_profile import sample_count  # noqa: E402
from twolink_dynamics.ros.node_main import EXECUTORS  # noqa: E402
from twolink_dynamics.ros.processes import (  # noqa: E402
    isolated_env, ProcessGroup, wait_until)
from twolink_dynamics.ros.qos import DIAGNOSTICS_QOS, STREAM_QOS  # noqa: E402

COUNTED = ('joint_setpoints', 'feedforward_effort')
RECORDED = ['joint_setpoints', 'feedforward_effort', '/diagnostics']
SAMPLE_PERIOD = 10.0


class Counter(Node):
    """Counts messages per topic and checks the stamps: each once, strictly increasing."""

    def __init__(self, context):
        super().__init__('soak_counter', context=context)
        self.count = dict.fromkeys(COUNTED, 0)
        self.out_of_order = dict.fromkeys(COUNTED, 0)
        self.last_ns = dict.fromkeys(COUNTED, None)
        self.subs = {t: self.create_subscription(JointState, t, self._on(t), STREAM_QOS)
                     for t in COUNTED}
        self.dynamics_accepted = 0
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 DIAGNOSTICS_QOS)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            for kv in status.values:
                if kv.key == 'accepted':
                    self.dynamics_accepted = int(kv.value)

    def _on(self, topic):
        def callback(msg):
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            last = self.last_ns[topic]
            if last is not None and ns <= last:
                self.out_of_order[topic] += 1
            self.last_ns[topic] = ns
            self.count[topic] += 1
        return callback


def rss_kb(pid):
    """Return VmRSS of ``pid`` in kB, or None when the process is gone."""
    try:
        with open(f'/proc/{pid}/status') as status:
            for line in status:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def recorder_subscribed(node, topics):
    return all(any(info.node_name == 'bag_recorder'
                   for info in node.get_subscriptions_info_by_topic(t)) for t in topics)


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--minutes', type=float, default=10.0, help='motion duration [min]')
    parser.add_argument('--rate', type=float, default=1000.0, help='setpoint rate [Hz]')
    parser.add_argument('--domain-id', type=int, default=231)
    parser.add_argument('--bound-mb', type=float, default=20.0,
                        help='allowed RSS growth per process after the warm-up [MB]')
    parser.add_argument('--warmup', type=float, default=60.0, help='warm-up [s]')
    parser.add_argument('--executor', choices=EXECUTORS, default='single_threaded',
                        help='executor the three node processes spin with')
    parser.add_argument('--keep', action='store_true', help='keep the bag and the logs')
    parser.add_argument('--markdown', default=None, help='append a result section here')
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    duration = args.minutes * 60.0
    expected = sample_count(duration, args.rate) + 1
    warmup = min(args.warmup, duration / 3.0)
    work = tempfile.mkdtemp(prefix='twolink_soak_')
    bag = os.path.join(work, 'bag')
    started_at = datetime.datetime.now().astimezone()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain_id)
    executor = SingleThreadedExecutor(context=context)
    counter = Counter(context)
    executor.add_node(counter)
    failures = []
    samples = []  # (elapsed s, {name: rss kB})
    codes = {}
    bag_counts = {}
    spin_with = ['-p', f'executor:={args.executor}']
    try:
        with ProcessGroup(isolated_env(args.domain_id), os.path.join(work, 'logs')) as group:
            recorder = group.start('twolink_dynamics.nodes.bag_recorder', [
                '-p', f'output:={bag}', '-p', f'topics:={RECORDED}'.replace("'", ''),
                '-p', f'rate:={args.rate}', *spin_with])
            dynamics = group.start('twolink_dynamics.nodes.dynamics_node',
                                   ['--params-file', robot_file(), *spin_with,
                                    '-p', 'wait_for_subscribers:=2'])
            ok = wait_until(lambda: counter.subs['feedforward_effort'].get_publisher_count()
                            >= 1 and recorder_subscribed(counter, ['feedforward_effort']),
                            60.0, executor.spin_once)
            if not ok:
                raise RuntimeError('dynamics_node / bag_recorder did not come up')
            trajectory = group.start('twolink_dynamics.nodes.trajectory_node', [
                '--params-file', case_file('fig22'), '-p', f'duration:={duration}',
                '-p', f'rate:={args.rate}', '-p', 'wait_for_subscribers:=3', *spin_with])
            processes = {'trajectory_node': trajectory, 'dynamics_node': dynamics,
                         'bag_recorder': recorder}
            t0 = time.monotonic()
            next_sample = t0 + 2.0  # the interpreters have started by then

            def sample_rss():
                nonlocal next_sample
                now = time.monotonic()
                if now >= next_sample:
                    samples.append((now - t0, {name: rss_kb(p.pid)
                                               for name, p in processes.items()}))
                    next_sample += SAMPLE_PERIOD
                    done = counter.count['feedforward_effort']
                    print(f'{now - t0:7.1f} s  {done}/{expected} feedforward  rss kB '
                          f'{samples[-1][1]}', flush=True)
                return trajectory.poll() is not None

            wait_until(sample_rss, duration + 120.0, executor.spin_once)
            codes['trajectory_node'] = trajectory.poll()
            wait_until(lambda: all(c >= expected for c in counter.count.values()), 30.0,
                       executor.spin_once)
            samples.append((time.monotonic() - t0, {name: rss_kb(p.pid)
                                                    for name, p in processes.items()
                                                    if p.poll() is None}))
            for name in ('dynamics_node', 'bag_recorder'):
                if processes[name].poll() is not None:
                    failures.append(f'{name} died (exit {processes[name].poll()})')
            wait_until(lambda: False, 1.5, executor.spin_once)
            codes['bag_recorder'] = recorder.stop()
            codes['dynamics_node'] = dynamics.stop()
        if codes['trajectory_node'] != 0:
            failures.append(f'trajectory_node exit {codes["trajectory_node"]}')
        if codes['bag_recorder'] != 0:
            failures.append(f'bag_recorder exit {codes["bag_recorder"]}')
        with BagReader(bag) as reader:
            bag_counts = {name.lstrip('/'): t.message_count
                          for name, t in reader.topics.items()}
    except Exception as exc:  # report, never hide
        failures.append(f'{type(exc).__name__}: {exc}')
    finally:
        counter.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=context)

    for topic in COUNTED:
        if counter.count[topic] != expected:
            failures.append(f'collector {topic}: {counter.count[topic]} of {expected}')
        if counter.out_of_order[topic]:
            failures.append(f'collector {topic}: {counter.out_of_order[topic]} out of order')
        if bag_counts and bag_counts.get(topic) != expected:
            failures.append(f'bag {topic}: {bag_counts.get(topic)} of {expected}')
    memory = {}
    for name in ('trajectory_node', 'dynamics_node', 'bag_recorder'):
        series = [(t, s[name]) for t, s in samples if s.get(name)]
        if not series:
            failures.append(f'no memory samples for {name}')
            continue
        after = [v for t, v in series if t >= warmup] or [series[-1][1]]
        base = after[0]
        growth = max(after) - base
        memory[name] = {'start': series[0][1], 'warm': base, 'end': series[-1][1],
                        'max': max(v for _, v in series), 'growth': growth}
        if growth > args.bound_mb * 1024:
            failures.append(f'{name}: RSS grew {growth / 1024:.1f} MB after the warm-up '
                            f'(bound {args.bound_mb} MB)')
    verdict = 'PASS' if not failures else 'FAIL'
    lines = [
        f'## Soak {started_at:%Y-%m-%d %H:%M %Z}: {verdict}', '',
        f'- duration {args.minutes:g} min at {args.rate:g} Hz, ROS_DOMAIN_ID '
        f'{args.domain_id}; nodes spun by the {args.executor} executor; expected {expected} '
        'samples per topic',
        '- collector: ' + ', '.join(f'{t} {counter.count[t]}' for t in COUNTED)
        + f'; out of order: {sum(counter.out_of_order.values())}',
        f'- dynamics_node accepted (its /diagnostics): {counter.dynamics_accepted}',
        '- bag: ' + ', '.join(f'{t} {n}' for t, n in sorted(bag_counts.items())),
        f'- exit codes: {codes}',
        f'- RSS bound: growth <= {args.bound_mb:g} MB after the first {warmup:g} s', '',
        '| process | RSS start [MB] | after warm-up [MB] | end [MB] | max [MB] '
        '| growth after warm-up [MB] |',
        '|---|---|---|---|---|---|',
    ]
    for name, m in memory.items():
        lines.append(f'| {name} | {m["start"] / 1024:.1f} | {m["warm"] / 1024:.1f} | '
                     f'{m["end"] / 1024:.1f} | {m["max"] / 1024:.1f} | '
                     f'{m["growth"] / 1024:.2f} |')
    lines += [''] + [f'- failure: {f}' for f in failures]
    lines.append('')
    lines.append('RSS samples every 10 s [MB] (t, trajectory, dynamics, recorder): '
                 + '; '.join(f'{t:.0f} s ' + '/'.join(
                     f'{(s.get(n) or 0) / 1024:.1f}'
                     for n in ('trajectory_node', 'dynamics_node', 'bag_recorder'))
                     for t, s in samples))
    report = '\n'.join(lines) + '\n'
    print(report)
    if args.markdown:
        with open(args.markdown, 'a') as out:
            out.write(report + '\n')
    if args.keep:
        print(f'bag and logs kept in {work}')
    else:
        shutil.rmtree(work, ignore_errors=True)
    return 0 if not failures else 1


if __name__ == '__main__':
    raise SystemExit(main())
