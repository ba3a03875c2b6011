"""
Issue 11 latency goal: dynamics_node on a 7-joint URDF arm at 1 kHz, against the relay.

Goal: "dynamics_node with a 7-joint arm at 1 kHz for 60 s: nothing lost, p50 latency at
most 1.25 times the bare relay's."

The arm is example-robot-data's Panda (``panda_description/urdf/panda.urdf``) with
``joint_names:=[panda_joint1, ..., panda_joint7]``: the fingers are locked at 0, so seven
joints are computed by the compiled O(n) split.  Each run starts one target node as a
process on a graph of its own (its own ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST): ``dynamics_node`` on the Panda, or the relay (``bench/relay_node.py``), which
republishes each setpoint on ``feedforward_effort`` and does nothing else, with
dynamics_node's receive path (QoS, executor, draining of the queued messages).  The
optional ``naive_relay`` (one message per executor callback; add it to ``--sequence``) is
a reference without a verdict.  The runs follow ``--sequence`` (default relay,
dynamics_node, relay), so the relay is measured just before and just after the node, under
the same machine load; the ratio is the node's p50 over the p50 of all relay samples of
this attempt.

The relay is the baseline only if it is plausible (bench/baseline.py): every relay run lost
nothing and did not fall behind, and the ratio is at least bench.baseline.RATIO_FLOOR.
Otherwise the whole sequence is measured again, at most bench.baseline.RETRIES times, and
then the verdict is *invalid*, never met.

This process publishes the setpoints: ``--duration`` s at ``--rate`` Hz of JointState with
the names panda_joint1..7, position and velocity of a smooth sine motion inside the URDF's
position and velocity limits, and stamps exactly one period apart (so that the node's
backward-difference acceleration is smooth and no stamp gap exists); ``time.time_ns()`` is
taken just before each ``publish()``.  The receiver of ``bench/latency_peers.py`` (a
process of its own) stores, per ``feedforward_effort`` message, the stamp and
``time.time_ns()`` at the start of its callback.  Latency = receive time - publish time of
the sample with that stamp.  Lost = sent - distinct stamps received.  For dynamics_node
this process also reads its ``/diagnostics`` (``accepted``, ``rejected``, ``missed`` and
their parts) after the run.

The Markdown (command, date, machine, table, verdict) goes to ``--output``
(bench/URDF_LATENCY.md; ``--append`` adds a section instead of rewriting the file) and to
stdout.  Exit status 1 if any run lost, duplicated or rejected a sample (or did not run to
the end) or if the baseline stayed invalid, 0 otherwise, 128 + the signal's number if a
signal stopped it; every process it started is stopped in every case.  Run from the
repository root:

    .venv-test/bin/python bench/urdf_latency.py [--duration 60] [--rate 1000]
        [--sequence relay dynamics_node relay] [--executor single_threaded|events]
        [--domain-base 170] [--output bench/URDF_LATENCY.md] [--append] [--keep]
"""

import argparse
import array
import datetime
import math
import os
import shlex
import shutil
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from bench.baseline import (  # noqa: E402
    DRIFT_FACTOR, DRIFT_SLACK_US, measure_until_plausible, part_p50s, RATIO_FLOOR,
    ratio_problems, RETRIES, run_problems, verdict)
from bench.latency import percentiles, wait_file  # noqa: E402
from bench.peers import machine_note, probe_on_domain, wait_to_start  # noqa: E402
from bench.urdf_split import ROBOTS, ROBOTS_DIR  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from twolink_dynamics.model.urdf_model import UrdfChainModel  # noqa: E402
from twolink_dynamics.ros.node_main import EXECUTORS  # noqa: E402
from twolink_dynamics.ros.processes import (  # noqa: E402
    Interrupted, isolated_env, ProcessGroup, stop_on_signals, wait_until)
from twolink_dynamics.ros.qos import DIAGNOSTICS_QOS, STREAM_QOS  # noqa: E402

ROBOT = 'Panda (fingers locked)'
URDF_PATH = os.path.join(ROBOTS_DIR, ROBOTS[ROBOT][0])
JOINTS = list(ROBOTS[ROBOT][1])
TARGETS = ('relay', 'naive_relay', 'dynamics_node')
#: Counters of dynamics_node's /diagnostics read after each run.
COUNTERS = ('accepted', 'rejected', 'missed', 'missed.before_join', 'missed.sequence_gaps',
            'missed.stamp_gaps', 'missed.middleware_reported', 'publishers')
GOAL_RATIO = 1.25


class Probe(Node):
    """The setpoint publisher and, for dynamics_node, the /diagnostics reader."""

    def __init__(self, context):
        super().__init__(f'urdf_latency_probe_{os.getpid()}', context=context)
        self.publisher = self.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
        self.counts = None       # dynamics_node's latest report: key -> int
        self.rejected = {}       # its non-zero rejected.<reason> counters
        self.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics,
                                 DIAGNOSTICS_QOS)

    def on_diagnostics(self, msg):
        """Keep the counters of dynamics_node's latest report."""
        for status in msg.status:
            if status.hardware_id.rsplit('/', 1)[-1] != 'dynamics_node':
                continue
            values = {kv.key: kv.value for kv in status.values}
            self.counts = {key: int(values[key]) for key in COUNTERS if key in values}
            self.rejected = {key: int(value) for key, value in values.items()
                             if key.startswith('rejected.') and value != '0'}


def motion(model):
    """Return per joint (centre, amplitude, frequency, phase) of a motion inside the limits."""
    out = []
    for i, ((lower, upper), speed) in enumerate(zip(model.position_limits,
                                                    model.velocity_limits)):
        centre = 0.5 * (lower + upper)
        amplitude = min(0.25 * (upper - lower), 0.6)
        frequency = 0.1 + 0.02 * i
        if amplitude * 2.0 * math.pi * frequency > 0.5 * speed:
            raise ValueError(f'the motion of {model.joint_names[i]} is too fast for its limit')
        out.append((centre, amplitude, frequency, float(i)))
    return tuple(out)


def setpoints(joint_motion, count, period_ns, start_ns):
    """Return ``count`` (sec, nanosec, position, velocity), stamps ``period_ns`` apart."""
    samples = []
    for k in range(count):
        stamp_ns = start_ns + k * period_ns
        t = k * period_ns * 1e-9
        q = array.array('d', (c + a * math.sin(2 * math.pi * f * t + p)
                              for c, a, f, p in joint_motion))
        qd = array.array('d', (a * 2 * math.pi * f * math.cos(2 * math.pi * f * t + p)
                               for c, a, f, p in joint_motion))
        samples.append((stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000, q, qd))
    return samples


def send(publisher, samples, period_s):
    """Publish ``samples`` on an absolute schedule; return (publish times [ns], late ticks)."""
    msg = JointState(name=JOINTS)
    stamp = msg.header.stamp
    published = np.zeros(len(samples), dtype=np.int64)
    late = 0
    start = time.monotonic()
    for k, (sec, nanosec, q, qd) in enumerate(samples):
        delay = start + k * period_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            late += 1
        stamp.sec = sec
        stamp.nanosec = nanosec
        msg.position = q
        msg.velocity = qd
        published[k] = time.time_ns()
        publisher.publish(msg)          # serializes at once, so the message can be refilled
    return published, late


def target_command(target, executor):
    """Return (module, ros args) of a target node."""
    spin = ['-p', f'executor:={executor}']
    if target in ('relay', 'naive_relay'):
        return 'bench.relay_node', [*spin, '-p', f'drain:={str(target == "relay").lower()}']
    return 'twolink_dynamics.nodes.dynamics_node', [
        '-p', f'robot_description_file:={URDF_PATH}',
        '-p', f'joint_names:=[{", ".join(JOINTS)}]', *spin]


def match(stamps, received, published, start_ns, period_ns):
    """Return (latencies [us] of our samples, distinct ones, duplicates, foreign stamps)."""
    offset = stamps - start_ns
    k = offset // period_ns
    ours = (offset % period_ns == 0) & (k >= 0) & (k < len(published))
    k, arrived = k[ours], received[ours]
    distinct = len(np.unique(k))
    return ((arrived - published[k]) / 1e3, distinct, int(len(k) - distinct),
            int(np.count_nonzero(~ours)))


def run_one(target, samples, start_ns, args, domain_id, work_dir, log, attempt=1):
    """Run one target for one stream of ``samples``; return its figures and latencies."""
    count = len(samples)
    period_ns = int(round(1e9 / args.rate))
    run_dir = os.path.join(work_dir, f'{domain_id}-{target}-{attempt}')
    os.makedirs(run_dir, exist_ok=True)
    ready_file = os.path.join(run_dir, 'ready')
    receiver_out = os.path.join(run_dir, 'receiver.npz')
    row = {'target': target, 'domain_id': domain_id, 'sent': 0, 'received': 0,
           'loadavg_start': os.getloadavg()[0], 'complete': False}
    latency_us = np.zeros(0)
    with probe_on_domain(domain_id, Probe) as (probe, executor):
        with ProcessGroup(isolated_env(domain_id), run_dir) as group:
            module, ros_args = target_command(target, args.executor)
            node = group.start(module, ros_args, name=target)
            receiver = group.start('bench.latency_peers', [
                '-p', 'role:=receiver', '-p', f'count:={count}',
                '-p', f'ready_file:={ready_file}', '-p', f'out_file:={receiver_out}',
                '-p', f'timeout:={args.duration + 120.0}'], name='receiver')
            if not (wait_file(ready_file, 60.0)
                    and wait_to_start([probe.publisher], 1, '', 30.0)):
                raise RuntimeError(f'{target} did not come up on domain {domain_id}:\n'
                                   + node.output()[-2000:])
            wait_until(lambda: False, 1.0, executor.spin_once)   # let discovery settle
            setpoint_publishers = len(probe.get_publishers_info_by_topic('/joint_setpoints'))
            if setpoint_publishers != 1 or probe.publisher.get_subscription_count() != 1:
                raise RuntimeError(f'domain {domain_id} is in use by another graph')
            published, row['late_ticks'] = send(probe.publisher, samples, 1.0 / args.rate)
            row['sent'] = count
            row['all_acked'] = bool(probe.publisher.wait_for_all_acked(
                rclpy.duration.Duration(seconds=10.0)))
            wait_until(lambda: receiver.poll() is not None, 30.0, executor.spin_once)
            if target == 'dynamics_node':
                last, changed = None, time.monotonic()

                def accounted():
                    nonlocal last, changed
                    now = probe.counts and tuple(probe.counts.get(key) for key in COUNTERS)
                    if now != last:
                        last, changed = now, time.monotonic()
                    counts = probe.counts or {}
                    return (sum(counts.get(key, 0) for key in ('accepted', 'rejected',
                                                               'missed')) >= count
                            or time.monotonic() - changed > 5.0)
                wait_until(accounted, 60.0, executor.spin_once)
                row.update(probe.counts or {})
                row['rejected_reasons'] = dict(probe.rejected)
            row['exit_codes'] = group.stop_all()
        data = np.load(receiver_out)
        latency_us, row['received'], row['duplicates'], row['foreign'] = match(
            data['stamps'], data['received'], published, start_ns, period_ns)
        row['complete'] = True
        row['loadavg_end'] = os.getloadavg()[0]
    row['lost'] = row['sent'] - row['received'] if row['complete'] else count
    row.update(percentiles(latency_us))
    row['part_p50s_us'] = part_p50s(latency_us)
    log(f'  {target} on domain {domain_id}: {row}')
    return row, latency_us


#: The packages whose versions the report names.
PACKAGES = ('rclpy', 'pin', 'numba', 'numpy')


def failures_of(row):
    """Return what went wrong in one run (empty if nothing was lost, duplicated, rejected)."""
    out = []
    if not row['complete']:
        out.append('did not run to the end')
    if row['lost']:
        out.append(f'{row["lost"]} lost')
    if row.get('duplicates'):
        out.append(f'{row["duplicates"]} duplicated')
    for key in ('rejected', 'missed', 'missed.middleware_reported'):
        if row.get(key):
            out.append(f'{key} {row[key]}')
    if row['target'] == 'dynamics_node' and row['complete'] and \
            row.get('accepted') != row['sent']:
        out.append(f'accepted {row.get("accepted")} of {row["sent"]}')
    return out


def sequence_problems(rows, pooled):
    """Return why the relay runs of one attempt cannot be the baseline (empty: plausible)."""
    out = [f'run {i} ({row["target"]}): {problem}' for i, row in enumerate(rows, 1)
           if row['target'] == 'relay' for problem in run_problems(row)]
    return out + ratio_problems(pooled['relay'].get('p50_us'),
                                pooled['dynamics_node'].get('p50_us'))


def markdown(rows, pooled, args, command, started, load, problems=(), earlier=()):
    """
    Return the section of one invocation: context, table, verdict.

    ``problems`` says why the baseline of these rows is implausible; ``earlier`` lists
    (pooled figures, problems) of each earlier attempt, measured again because of them.
    """
    relay_p50 = pooled['relay'].get('p50_us')
    lines = [f'## Run of {started:%Y-%m-%d %H:%M:%S %Z}', '',
             f'Command: `{command}`', '',
             f'Machine: {machine_note(PACKAGES)}. Load average (1 min) {load[0]:.2f} at the '
             f'start, {load[1]:.2f} at the end.', '',
             f'{args.duration:g} s at {args.rate:g} Hz per run ({len(rows)} runs in this '
             f'order), nodes spun by the {args.executor} executor; dynamics_node on '
             f'`{os.path.relpath(URDF_PATH, ROOT)}` with joints {", ".join(JOINTS)} '
             "(fingers locked at 0). The relay has dynamics_node's receive path (QoS, "
             'executor, draining); naive_relay, if run, is a reference without a verdict. '
             'Ratio: p50 over the p50 of all relay samples of this attempt. The relay is a '
             'plausible baseline if each of its runs lost nothing and did not fall behind (no '
             f"quarter's p50 above {DRIFT_FACTOR:g} x the first quarter's + "
             f'{DRIFT_SLACK_US / 1e3:g} ms) and the ratio is at least {RATIO_FLOOR:g}; '
             f'otherwise the sequence is measured again, at most {RETRIES} times '
             '(bench/baseline.py).', '',
             '| # | node | domain | sent | received | lost | dynamics_node accepted / '
             'rejected / missed | p50 [ms] | p90 [ms] | p99 [ms] | max [ms] | '
             'p50 of quarters 1-4 [ms] | p50 / relay p50 | load 1 min |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']

    def ms(row, key):
        return f'{row[key] / 1e3:.3f}' if key in row else '-'

    def ratio(row):
        return f'{row["p50_us"] / relay_p50:.2f}' if relay_p50 and 'p50_us' in row else '-'

    def parts(row):
        return ' / '.join(f'{p / 1e3:.3f}' for p in row.get('part_p50s_us') or []) or '-'
    for i, row in enumerate(rows, 1):
        diagnostics = (f'{row.get("accepted", "-")} / {row.get("rejected", "-")} / '
                       f'{row.get("missed", "-")}' if row['target'] == 'dynamics_node'
                       else '-')
        lines.append(f'| {i} | {row["target"]} | {row["domain_id"]} | {row["sent"]} | '
                     f'{row["received"]} | {row["lost"]} | {diagnostics} | {ms(row, "p50_us")} '
                     f'| {ms(row, "p90_us")} | {ms(row, "p99_us")} | {ms(row, "max_us")} | '
                     f'{parts(row)} | {ratio(row)} | '
                     f'{row["loadavg_start"]:.2f}-{row["loadavg_end"]:.2f} |')
    for target in TARGETS:
        figures = pooled[target]
        if figures:
            lines.append(f'| all | {target} (all its runs) | | | | | | {ms(figures, "p50_us")} '
                         f'| {ms(figures, "p90_us")} | {ms(figures, "p99_us")} | '
                         f'{ms(figures, "max_us")} | | {ratio(figures)} | |')
    failures = [f'run {i} ({row["target"]}): {", ".join(failures_of(row))}'
                for i, row in enumerate(rows, 1) if failures_of(row)]
    node = pooled['dynamics_node']
    lines.append('')
    for i, (figures, earlier_problems) in enumerate(earlier, 1):
        p50s = ', '.join(f'{target} {ms(figures[target], "p50_us")} ms' for target in TARGETS
                         if 'p50_us' in figures[target])
        lines.append(f'Attempt {i} (p50 of all runs: {p50s}) was measured again, its baseline '
                     f'was implausible: {"; ".join(earlier_problems)}.')
    if node and relay_p50:
        value = node['p50_us'] / relay_p50
        met = not failures and value <= GOAL_RATIO
        lines.append(f"Goal (nothing lost, p50 at most {GOAL_RATIO} times the relay's), "
                     f'attempt {len(earlier) + 1}: {verdict(problems, met, mark="")}; p50 '
                     f'ratio {value:.2f}, '
                     f'{"nothing lost" if not failures else "; ".join(failures)}.')
    else:
        lines.append('Goal: not measured (a run did not complete). '
                     + '; '.join(failures))
    late = ', '.join(str(row.get('late_ticks', '-')) for row in rows)
    lines.append(f'Sender ticks published late (behind the 1 ms schedule), per run: {late}. '
                 'Stamps stay exact whatever the lateness; latency counts from the actual '
                 'publish.')
    return '\n'.join(lines) + '\n'


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0, help='per run [s]')
    parser.add_argument('--rate', type=float, default=1000.0, help='setpoint rate [Hz]')
    parser.add_argument('--sequence', nargs='+', choices=TARGETS,
                        default=['relay', 'dynamics_node', 'relay'],
                        help='the runs, in order; each on the next ROS_DOMAIN_ID')
    parser.add_argument('--executor', choices=EXECUTORS, default='single_threaded',
                        help='executor the target nodes spin with')
    parser.add_argument('--domain-base', type=int, default=170,
                        help='ROS_DOMAIN_ID of the first run; the next ones count up')
    parser.add_argument('--output', default=os.path.join(HERE, 'URDF_LATENCY.md'))
    parser.add_argument('--append', action='store_true',
                        help='add this run as a section instead of rewriting the file')
    parser.add_argument('--keep', action='store_true', help='keep the node logs')
    args = parser.parse_args(argv)
    if 'relay' not in args.sequence or 'dynamics_node' not in args.sequence:
        parser.error('--sequence needs at least one relay and one dynamics_node run')
    return args


def main(argv=None):
    """Run the sequence, write and print the report; see the module docstring."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # this process too
    python = os.path.relpath(sys.executable) if sys.executable.startswith(os.getcwd()) \
        else sys.executable
    command = ' '.join(shlex.quote(a) for a in [python, os.path.relpath(__file__),
                                                *sys.argv[1:]])
    started = datetime.datetime.now().astimezone()
    load_start = os.getloadavg()[0]
    model = UrdfChainModel.from_urdf_file(URDF_PATH, JOINTS)
    joint_motion = motion(model)
    count = int(round(args.duration * args.rate))
    period_ns = int(round(1e9 / args.rate))
    work_dir = tempfile.mkdtemp(prefix='urdf-latency-')

    def measure(attempt):
        rows, latencies = [], {target: [] for target in TARGETS}
        for i, target in enumerate(args.sequence):
            print(f'attempt {attempt}, run {i + 1}/{len(args.sequence)}: {target}, '
                  f'{args.duration:g} s at {args.rate:g} Hz', flush=True)
            start_ns = (time.time_ns() // 1_000_000_000 + 1) * 1_000_000_000
            samples = setpoints(joint_motion, count, period_ns, start_ns)
            try:
                row, latency_us = run_one(target, samples, start_ns, args,
                                          args.domain_base + i, work_dir,
                                          lambda s: print(s, flush=True), attempt)
            except (RuntimeError, OSError, ValueError) as exc:
                print(f'  {target}: {exc}', flush=True)
                row = {'target': target, 'domain_id': args.domain_base + i,
                       'sent': 0, 'received': 0, 'lost': count, 'complete': False,
                       'loadavg_start': load_start, 'loadavg_end': os.getloadavg()[0]}
                latency_us = np.zeros(0)
            rows.append(row)
            latencies[target].append(latency_us)
        pooled = {target: percentiles(np.concatenate(latencies[target]))
                  if latencies[target] else {} for target in TARGETS}
        return rows, pooled
    try:
        with stop_on_signals():
            attempts = measure_until_plausible(
                measure, lambda measured: sequence_problems(*measured),
                log=lambda s: print(s, flush=True))
    except Interrupted as stop:
        print(f'stopped by {stop.name}; every process it started was stopped',
              file=sys.stderr)
        return stop.exit_code
    finally:
        if args.keep:
            print(f'logs kept in {work_dir}')
        else:
            shutil.rmtree(work_dir, ignore_errors=True)
    (rows, pooled), problems = attempts[-1]
    section = markdown(rows, pooled, args, command, started,
                       (load_start, os.getloadavg()[0]), problems,
                       [(figures, earlier) for (_, figures), earlier in attempts[:-1]])
    print(section)
    exists = os.path.exists(args.output)
    with open(args.output, 'a' if args.append and exists else 'w') as out:
        if not (args.append and exists):
            out.write('# dynamics_node latency on a 7-joint URDF arm (Panda) against the '
                      'relay\n\nWritten by `bench/urdf_latency.py` (issue 11); see its '
                      'docstring for the method.\n\n')
        else:
            out.write('\n')
        out.write(section)
    return 1 if problems or any(failures_of(row) for row in rows) else 0


if __name__ == '__main__':
    raise SystemExit(main())
