"""Node latency: setpoint -> feedforward_effort across processes, against a bare relay."""

import os
import time

from bench.peers import finish, read_result
import numpy as np

from twolink_dynamics.config_paths import config_dir
from twolink_dynamics.ros.graph import NodeGraph

#: The node under test: its module, and whether it gets the paper arm's params file.
TARGETS = {
    'relay': ('bench.relay_node', False),
    'dynamics_node': ('twolink_dynamics.nodes.dynamics_node', True),
}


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
    run_dir = os.path.join(work_dir, tag)
    os.makedirs(run_dir, exist_ok=True)
    ready_file = os.path.join(run_dir, 'ready')
    go_file = os.path.join(run_dir, 'go')
    sender_out = os.path.join(run_dir, 'sender.json')
    receiver_out = os.path.join(run_dir, 'receiver.npz')
    module, with_robot = TARGETS[target]
    robot = [os.path.join(config_dir(), 'paper_robot.yaml')] if with_robot else []
    result = {'target': target, 'executor': executor, 'expected': count}
    with NodeGraph(domain_id, run_dir) as group:
        group.start(target, {'executor': executor}, robot, module=module)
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
    result.update(percentiles((received - stamps) / 1e3))
    result['lost'] = int(result.get('sent', 0) - result['received'])
    return result


def run(duration, work_dir, domain_base=200, rate=1000.0, log=print):
    results = []
    domain = domain_base
    for executor in ('single_threaded', 'events'):
        for target in ('relay', 'dynamics_node'):
            log(f'  latency: {target} with {executor}, {duration:.0f} s at {rate:.0f} Hz')
            results.append(run_one(target, executor, duration, rate, domain, work_dir))
            log(f'    {results[-1]}')
            domain += 1
    return results


if __name__ == '__main__':
    import tempfile
    print(run(3.0, tempfile.mkdtemp(prefix='bench-latency-')))
