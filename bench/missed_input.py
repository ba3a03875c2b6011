"""
Missed-input probe: setpoints at increasing rates into dynamics_node, missed counts checked.

For each rate a fresh ``dynamics_node`` process runs on a graph of its own (its own
ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ``diagnostics_period:=0.2``,
``wait_for_subscribers:=1``). This process is its one peer: a publisher of valid JointState
setpoints on ``joint_setpoints`` (joints joint1 and joint2, position and velocity of a
smooth sine motion, stamps exactly one period apart so that no stamp gap exists), a
subscriber of ``feedforward_effort`` (which opens the node's input gate) and a subscriber
of ``/diagnostics``. Once both ends of the setpoint topic see each other (our publisher
matched to the node's subscription, and the node's diagnostics reporting one publisher),
N setpoints go out paced at the rate (sleep, then busy-wait to the absolute schedule;
"burst" publishes as fast as ``publish()`` returns), and the publisher waits until the
node's reader has acknowledged them (``wait_for_all_acked``). Then the diagnostics are read
until ``accepted + rejected + missed == sent``, or until the node's counts have not changed
for a while (a loss that no later sequence number reveals would never close the sum).

Per rate it reports: sent, computed (the node's ``accepted``), missed as reported (the
node's ``missed``, with its parts), truly missed (``sent - accepted - rejected``), what the
middleware reported lost, and whether reported == true. The Markdown table goes to
bench/MISSED_RESULTS.md (``--output``) and to stdout. Exit status 0 if reported == true
at every rate, 1 if not (or a rate could not run), 128 + the signal's number if a signal
stopped it; every process it started is stopped in every case.

Run from the repository root:

    .venv-test/bin/python bench/missed_input.py [--rates 1000 5000 20000 50000 burst]
        [--seconds 4] [--max-count 20000] [--domain-base 224] [--output FILE]
"""

import argparse
import array
import datetime
import math
import os
import shlex
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from bench.peers import machine_note, probe_on_domain  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.duration import Duration as RclDuration  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from twolink_dynamics.config_paths import robot_file  # noqa: E402
from twolink_dynamics.ros.processes import (  # noqa: E402
    Interrupted, isolated_env, ProcessGroup, stop_on_signals, wait_until)
from twolink_dynamics.ros.qos import DIAGNOSTICS_QOS, STREAM_QOS  # noqa: E402

DEFAULT_RATES = ('1000', '5000', '20000', '50000', 'burst')
BURST = 'burst'
JOINTS = ['joint1', 'joint2']
#: Motion of each joint: amplitude [rad], frequency [Hz], phase [rad].
MOTION = ((0.8, 0.5, 0.0), (0.5, 0.7, 1.0))
#: Counters of the node's /diagnostics this probe reads (numeric strings).
COUNTERS = ('accepted', 'rejected', 'missed', 'missed.sequence_gaps', 'missed.before_join',
            'missed.stamp_gaps', 'missed.middleware_reported', 'publishers')
#: The feedforward is only subscribed to open the node's gate: best effort, depth 1, so this
#: process spends nothing on it and the node's writer never waits for it.
FEEDFORWARD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.BEST_EFFORT)
#: How long the publisher waits for the node's reader to acknowledge the last samples [s].
ACK_TIMEOUT_S = 30.0
#: Busy-wait only the last part of each period, sleep the rest (two shared cores).
SPIN_MARGIN_S = 100e-6


class Probe(Node):
    """Setpoint publisher, feedforward subscriber and /diagnostics reader in one node."""

    def __init__(self, context):
        super().__init__(f'missed_input_probe_{os.getpid()}', context=context)
        self.publisher = self.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
        self.feedforward = self.create_subscription(
            JointState, 'feedforward_effort', lambda _msg: None, FEEDFORWARD_QOS)
        self.diagnostics = self.create_subscription(
            DiagnosticArray, '/diagnostics', self.on_diagnostics, DIAGNOSTICS_QOS)
        self.counts = None      # the latest report of dynamics_node: key -> int

    def on_diagnostics(self, msg):
        """Keep the counters of dynamics_node's latest report."""
        for status in msg.status:
            if status.hardware_id.rsplit('/', 1)[-1] != 'dynamics_node':
                continue
            values = {kv.key: kv.value for kv in status.values}
            self.counts = {key: int(values[key]) for key in COUNTERS}


def setpoints(count, period_ns):
    """Return ``count`` (sec, nanosec, position, velocity) of the motion, ``period_ns`` apart."""
    start_ns = (time.time_ns() // 1_000_000_000) * 1_000_000_000
    samples = []
    for i in range(count):
        stamp_ns = start_ns + i * period_ns
        t = i * period_ns * 1e-9
        q = array.array('d', (a * math.sin(2 * math.pi * f * t + p) for a, f, p in MOTION))
        qd = array.array('d', (a * 2 * math.pi * f * math.cos(2 * math.pi * f * t + p)
                               for a, f, p in MOTION))
        samples.append((stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000, q, qd))
    return samples


def send(publisher, samples, period_s):
    """Publish ``samples`` on an absolute schedule ``period_s`` apart (None: at once)."""
    msg = JointState(name=JOINTS)
    stamp = msg.header.stamp
    clock = time.perf_counter
    start = clock()
    for i, (sec, nanosec, q, qd) in enumerate(samples):
        if period_s is not None:
            due = start + i * period_s
            ahead = due - clock()
            if ahead > SPIN_MARGIN_S:
                time.sleep(ahead - SPIN_MARGIN_S)
            while clock() < due:
                pass
        stamp.sec = sec
        stamp.nanosec = nanosec
        msg.position = q
        msg.velocity = qd
        publisher.publish(msg)      # serializes at once, so the message can be refilled
    return clock() - start


def stranger(probe):
    """Describe endpoints on the probe's topics that are neither ours nor the node's."""
    found = []
    for topic in ('/joint_setpoints', '/feedforward_effort', '/diagnostics'):
        n_pub = len(probe.get_publishers_info_by_topic(topic))
        n_sub = len(probe.get_subscriptions_info_by_topic(topic))
        if (n_pub, n_sub) != (1, 1):
            found.append(f'{topic}: {n_pub} publisher(s), {n_sub} subscription(s)')
    return '; '.join(found)


def closed(counts, sent):
    """Tell whether the node accounted for every sent setpoint: computed, rejected or missed."""
    return counts['accepted'] + counts['rejected'] + counts['missed'] == sent


def run_rate(label, rate, count, period_ns, domain_id, work_dir, settle_s, log):
    """Run one rate against a fresh dynamics_node; return its row of figures."""
    run_dir = os.path.join(work_dir, f'{label}-domain{domain_id}')
    env = isolated_env(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    row = {'label': label, 'rate': rate, 'domain_id': domain_id, 'sent': 0,
           'period_ns': period_ns, 'log_dir': run_dir}
    with probe_on_domain(domain_id, Probe) as (probe, executor):
        samples = setpoints(count, period_ns)
        with ProcessGroup(env, run_dir) as group:
            node = group.start('twolink_dynamics.nodes.dynamics_node', [
                '--params-file', robot_file(), '-p', 'diagnostics_period:=0.2',
                '-p', 'wait_for_subscribers:=1'])

            def graph_ready():
                if node.poll() is not None:
                    raise RuntimeError(f'dynamics_node exited with {node.poll()}:\n'
                                       + node.output()[-2000:])
                return (probe.publisher.get_subscription_count() == 1
                        and probe.counts is not None and probe.counts['publishers'] == 1)
            if not wait_until(graph_ready, 60.0, executor.spin_once):
                raise RuntimeError(f'no graph within 60 s on domain {domain_id}: '
                                   f'{probe.publisher.get_subscription_count()} '
                                   f'subscription(s), diagnostics {probe.counts}')
            before = dict(probe.counts)
            if before['accepted'] or before['rejected'] or before['missed'] or stranger(probe):
                raise RuntimeError(f'domain {domain_id} is in use by another graph: {before}, '
                                   f'{stranger(probe)}')
            row['elapsed_s'] = send(probe.publisher, samples,
                                    None if rate is None else 1.0 / rate)
            row['sent'] = count
            # Every sample still in the writer's history reached the node's reader: the
            # tail is delivered, so its last sequence number reveals every gap before it.
            row['all_acked'] = bool(probe.publisher.wait_for_all_acked(
                RclDuration(seconds=ACK_TIMEOUT_S)))
            last, changed = None, time.monotonic()

            def accounted():
                nonlocal last, changed
                now = tuple(probe.counts[k] for k in ('accepted', 'rejected', 'missed'))
                if now != last:
                    last, changed = now, time.monotonic()
                return (closed(probe.counts, count)
                        or time.monotonic() - changed > settle_s or node.poll() is not None)
            wait_until(accounted, 300.0, executor.spin_once)
            row.update(probe.counts)
            if stranger(probe):
                raise RuntimeError(f'domain {domain_id}: another graph joined during the run: '
                                   f'{stranger(probe)}')
            row['closed'] = closed(probe.counts, count)
            row['node_exit'] = group.stop_all().get('dynamics_node')
    row['true_missed'] = row['sent'] - row['accepted'] - row['rejected']
    row['ok'] = row['missed'] == row['true_missed']
    log(f'  {label}: {row}')
    return row


#: The packages whose versions the report names.
PACKAGES = ('rclpy', 'rmw_fastrtps_cpp', 'ros_fastrtps')


def markdown(rows, command, started, load_start, load_end, failures):
    """Return the report as Markdown: context lines, the table, and what it means."""
    out = ['# Missed input of dynamics_node at increasing setpoint rates', '',
           f'Command: `{command}`', '',
           f'Date: {started:%Y-%m-%d %H:%M %Z}. Machine: {machine_note(PACKAGES)}. Load average '
           f'(1 min) {load_start:.2f} at the start, {load_end:.2f} at the end.', '',
           'Each rate runs a fresh `dynamics_node` process (`diagnostics_period:=0.2`, '
           '`wait_for_subscribers:=1`) on its own ROS_DOMAIN_ID with localhost discovery. '
           'One in-process rclpy publisher sends valid JointState setpoints with STREAM_QOS '
           '(reliable, keep-last 2000) on `joint_setpoints`, stamps exactly one period apart '
           '(burst: 10 us apart), after both ends of the topic have matched. *computed* is '
           "the node's `accepted`; *reported* is its `missed` (sequence gaps + before join "
           '+ stamp gaps); *true* is sent - accepted - rejected; *middleware* is '
           '`missed.middleware_reported` (the message-lost event, not part of `missed`); '
           '*all acked* is `wait_for_all_acked` after the last publish (the tail reached the '
           'node).', '',
           '| rate | sent | send time [s] | achieved [msg/s] | computed | rejected '
           '| all acked | missed reported | seq gaps / before join / stamp gaps | truly missed '
           '| middleware reported | reported == true |',
           '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        achieved = r['sent'] / r['elapsed_s'] if r.get('elapsed_s') else 0.0
        out.append(
            f"| {r['label']} | {r['sent']} | {r['elapsed_s']:.3f} | {achieved:.0f} "
            f"| {r['accepted']} | {r['rejected']} | {'yes' if r['all_acked'] else 'no'} "
            f"| {r['missed']} "
            f"| {r['missed.sequence_gaps']} / {r['missed.before_join']} / "
            f"{r['missed.stamp_gaps']} | {r['true_missed']} "
            f"| {r['missed.middleware_reported']} | {'yes' if r['ok'] else '**NO**'} |")
    out.append('')
    if failures:
        out += ['Rates that could not run:', ''] + [f'- {f}' for f in failures] + ['']
    bad = [r['label'] for r in rows if not r['ok']]
    open_rows = [r['label'] for r in rows if not r['closed']]
    if bad:
        out.append(f"**Reported != true at {', '.join(bad)}.**")
    elif rows and not failures:
        out.append('Reported == true at every rate.')
    head = [r['label'] for r in rows if r['missed.before_join']]
    if head:
        out.append(f"Before join at {', '.join(head)}: both ends had matched before the first "
                   'publish, so these are the first samples of the stream lost from the '
                   'queue, which the node counts as a late join (the total is still right).')
    if open_rows:
        out.append(f"accepted + rejected + missed never reached sent at {', '.join(open_rows)} "
                   "before the node's counts settled: setpoints lost with no later sequence "
                   'number to reveal them.')
    out.append('')
    return '\n'.join(out)


def parse_args(argv):
    """Parse and check the command line."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--rates', nargs='+', default=list(DEFAULT_RATES),
                        help=f'setpoint rates [Hz], or {BURST!r} for as fast as possible')
    parser.add_argument('--seconds', type=float, default=4.0,
                        help='send rate * seconds setpoints per rate ...')
    parser.add_argument('--max-count', type=int, default=20000, help='... but at most this')
    parser.add_argument('--burst-period-us', type=int, default=10,
                        help='stamp interval of the burst [us]')
    parser.add_argument('--settle', type=float, default=5.0,
                        help='stop waiting once the counts have not changed for this [s]')
    parser.add_argument('--domain-base', type=int, default=224,
                        help='ROS_DOMAIN_ID of the first rate; the next ones count up')
    parser.add_argument('--output', default=os.path.join(HERE, 'MISSED_RESULTS.md'))
    args = parser.parse_args(argv)
    for rate in args.rates:
        if rate != BURST and not (rate.isdigit() and 0 < int(rate) <= 1_000_000_000
                                  and 1_000_000_000 % int(rate) == 0):
            parser.error(f'rate {rate!r}: a whole number of Hz that divides 1e9 (so stamps '
                         f'are exactly one period apart) or {BURST!r}')
    return args


def command_line(argv):
    """Return the command as typed from the repository root."""
    def short(path):
        path = os.path.abspath(path)
        return os.path.relpath(path, ROOT) if path.startswith(ROOT + os.sep) else path
    return shlex.join([short(sys.executable), short(sys.argv[0])] + list(argv))


def _main(argv):
    args = parse_args(argv)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'   # this process's graph too
    started = datetime.datetime.now().astimezone()
    load_start = os.getloadavg()[0]
    work_dir = tempfile.mkdtemp(prefix='twolink_missed_')
    rows, failures = [], []
    for i, label in enumerate(args.rates):
        if label == BURST:
            rate, count, period_ns = None, args.max_count, args.burst_period_us * 1000
        else:
            rate = int(label)
            count = min(args.max_count, int(round(rate * args.seconds)))
            period_ns = 1_000_000_000 // rate
        label = BURST if rate is None else f'{rate} Hz'
        print(f'{label}: {count} setpoints ...', flush=True)
        try:
            rows.append(run_rate(label, rate, count, period_ns, args.domain_base + i,
                                 work_dir, args.settle, lambda s: print(s, flush=True)))
        except RuntimeError as exc:
            failures.append(f'{label}: {exc}')
            print(f'  {label} failed: {exc}', file=sys.stderr, flush=True)
    text = markdown(rows, command_line(argv), started, load_start, os.getloadavg()[0],
                    failures)
    with open(args.output, 'w') as stream:
        stream.write(text)
    print(text)
    print(f'wrote {args.output}; node logs in {work_dir}')
    return 0 if rows and not failures and all(r['ok'] for r in rows) else 1


def main(argv=None):
    """Run the probe; return the exit status."""
    argv = sys.argv[1:] if argv is None else argv
    with stop_on_signals():
        try:
            return _main(argv)
        except Interrupted as exc:
            print(f'missed_input: interrupted by {exc.name}; every node was stopped',
                  file=sys.stderr, flush=True)
            return exc.exit_code


if __name__ == '__main__':
    raise SystemExit(main())
