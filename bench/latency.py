"""
Node latency: setpoint -> feedforward_effort across processes, against a relay.

The baseline is ``relay``: bench/relay_node.py with dynamics_node's receive path (QoS,
executor, draining), republishing only. ``naive_relay`` (one message per executor callback)
is a reference row, run with the SingleThreadedExecutor only: with the EventsExecutor it is
the same node as the baseline. Each executor's baseline and node are measured again (at
most bench.baseline.RETRIES times) while the baseline is implausible (bench/baseline.py).
"""

import os
import tempfile
import time

from bench.baseline import baseline_problems, measure_until_plausible, part_p50s
from bench.peers import finish, read_result
import numpy as np

from twolink_dynamics.config_paths import config_dir
from twolink_dynamics.ros.graph import NodeGraph

#: The node under test: its module, whether it gets the paper arm's params file, and its
#: extra parameters.
TARGETS = {
    'relay': ('bench.relay_node', False, {'drain': True}),
    'naive_relay': ('bench.relay_node', False, {'drain': False}),
    'dynamics_node': ('twolink_dynamics.nodes.dynamics_node', True, {}),
}
#: The runs measured again together while the baseline (the first) is implausible.
MEASURED = ('relay', 'dynamics_node')


def wait_file(path, timeout):
    """Wait up to ``timeout`` s for ``path`` to exist; return whether it does."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if os.path.exists(path):
            return True
        time.sleep(0.02)
    return False


def percentiles(latency_us):
    """Return p50, p90, p99 and max of ``latency_us`` as ``*_us`` keys; {} if it is empty."""
    if not len(latency_us):
        return {}
    p50, p90, p99 = np.percentile(latency_us, (50, 90, 99))
    return {'p50_us': float(p50), 'p90_us': float(p90), 'p99_us': float(p99),
            'max_us': float(np.max(latency_us))}


def run_one(target, executor, duration, rate, domain_id, work_dir):
    """One run: sender -> target node -> receiver; returns counts and latency statistics."""
    count = int(round(duration * rate))
    tag = f'{target}-{executor}'
    os.makedirs(work_dir, exist_ok=True)
    run_dir = tempfile.mkdtemp(prefix=f'{tag}-', dir=work_dir)    # a new one per attempt
    ready_file = os.path.join(run_dir, 'ready')
    go_file = os.path.join(run_dir, 'go')
    sender_out = os.path.join(run_dir, 'sender.json')
    receiver_out = os.path.join(run_dir, 'receiver.npz')
    module, with_robot, params = TARGETS[target]
    robot = [os.path.join(config_dir(), 'paper_robot.yaml')] if with_robot else []
    result = {'target': target, 'executor': executor, 'expected': count}
    with NodeGraph(domain_id, run_dir) as group:
        group.start(target, {'executor': executor, **params}, robot, module=module)
        receiver = group.start('receiver', {
            'role': 'receiver', 'count': count, 'ready_file': ready_file,
            'out_file': receiver_out, 'timeout': duration + 90.0}, module='bench.latency_peers')
        sender = group.start('sender', {
            'role': 'sender', 'count': count, 'rate': float(rate), 'go_file': go_file,
            'out_file': sender_out, 'timeout': 60.0}, module='bench.latency_peers')
        result['ready'] = wait_file(ready_file, 30.0)
        time.sleep(1.0)                         # let discovery of every endpoint settle
        with open(go_file, 'w') as stream:
            stream.write('go\n')
        finish(sender, duration + 60.0, then=receiver)
        group.stop_all()
    read_result(sender_out, result)
    try:
        data = np.load(receiver_out)
        stamps, received = data['stamps'], data['received']
    except (OSError, ValueError, KeyError):
        stamps = received = np.zeros(0, dtype=np.int64)
    result['received'] = int(len(np.unique(stamps)))
    result['duplicates'] = int(len(stamps) - len(np.unique(stamps)))
    latency_us = (received - stamps) / 1e3
    result.update(percentiles(latency_us))
    result['part_p50s_us'] = part_p50s(latency_us)
    result['lost'] = int(result.get('sent', 0) - result['received'])
    return result


def run(duration, work_dir, domain_base=200, rate=1000.0, log=print):
    """
    Measure every target with each executor; return the rows, each with its ``attempt``.

    Per executor, the baseline and dynamics_node are measured again while the baseline is
    implausible; every attempt stays in the rows (the report judges the last one).
    """
    results = []
    domain = domain_base
    for executor in ('single_threaded', 'events'):
        domains = {target: domain + i for i, target in enumerate(MEASURED)}
        domain += len(MEASURED)

        def measure(attempt, executor=executor, domains=domains):
            rows = {}
            for target in MEASURED:
                log(f'  latency: {target} with {executor}, {duration:.0f} s at {rate:.0f} Hz'
                    f' (attempt {attempt})')
                rows[target] = run_one(target, executor, duration, rate, domains[target],
                                       work_dir)
                rows[target]['attempt'] = attempt
                log(f'    {rows[target]}')
            return rows
        attempts = measure_until_plausible(
            measure, lambda rows: baseline_problems(rows['relay'], rows['dynamics_node']),
            log=log)
        for rows, problems in attempts:
            rows['relay']['baseline_problems'] = problems
            results.extend(rows.values())
        if executor == 'single_threaded':
            log(f'  latency: naive_relay with {executor} (reference)')
            results.append(run_one('naive_relay', executor, duration, rate, domain, work_dir))
            log(f'    {results[-1]}')
            domain += 1
    return results


if __name__ == '__main__':
    print(run(3.0, tempfile.mkdtemp(prefix='bench-latency-')))
