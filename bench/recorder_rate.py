"""Recorder: the highest total message rate bag_recorder keeps with zero loss."""

import os
import time

from bench.peers import finish, read_result
from twolink_dynamics.bag.reader import BagReader
from twolink_dynamics.ros.graph import NodeGraph

TOPICS = ['/bench/t0', '/bench/t1', '/bench/t2', '/bench/t3']


def run_one(rate, duration, domain_id, work_dir, tag):
    """Publish at ``rate`` msg/s in total on four topics, record, count what is in the bag."""
    run_dir = os.path.join(work_dir, tag)
    os.makedirs(run_dir, exist_ok=True)
    bag = os.path.join(run_dir, 'bag')
    out = os.path.join(run_dir, 'publisher.json')
    count = int(round(rate * duration))
    result = {'rate': rate, 'duration_s': duration, 'expected': count}
    with NodeGraph(domain_id, run_dir) as group:
        recorder = group.start('bag_recorder', {
            'output': bag, 'topics': TOPICS, 'overwrite': True}, name='recorder')
        publisher = group.start('publisher', {
            'role': 'publisher', 'topics': TOPICS, 'rate': float(rate), 'count': count,
            'out_file': out, 'timeout': 60.0}, module='bench.rate_peers')
        finish(publisher, duration * 3 + 90.0)
        time.sleep(0.5)
        result['recorder_exit'] = recorder.stop(timeout=30.0)
        group.stop_all()
    read_result(out, result)
    recorded = 0
    try:
        with BagReader(bag) as reader:
            for _ in reader.raw_messages(TOPICS):
                recorded += 1
    except Exception as exc:                     # noqa: B902 - reported
        result['bag_error'] = repr(exc)
    result['recorded'] = recorded
    result['lost'] = result.get('sent', 0) - recorded
    elapsed = result.get('elapsed_s') or duration
    result['achieved_rate'] = result.get('sent', 0) / elapsed
    return result


def run(duration, probe_duration, work_dir, domain_base=210, log=print,
        rates=(1000, 2000, 4000, 6000, 8000, 12000, 16000, 24000, 32000, 48000, 64000)):
    """Probe increasing rates briefly, then hold the best zero-loss rate for ``duration``."""
    probes = []
    best = None
    domain = domain_base
    for rate in rates:
        log(f'  recorder probe: {rate} msg/s for {probe_duration:.0f} s')
        r = run_one(rate, probe_duration, domain, work_dir, f'probe-{rate}')
        log(f'    {r}')
        probes.append(r)
        domain += 1
        reached = r['achieved_rate'] >= 0.9 * rate
        if r['lost'] != 0 or r['sent'] == 0 or not reached:
            break
        best = rate
    confirmed = []
    candidates = [best] if best else []
    if best:
        candidates += [c for c in (best * 0.7, best * 0.5) if c >= 500]
    for rate in candidates:
        rate = int(rate)
        log(f'  recorder hold: {rate} msg/s for {duration:.0f} s')
        r = run_one(rate, duration, domain, work_dir, f'hold-{rate}')
        log(f'    {r}')
        domain = domain_base + (domain + 1 - domain_base) % 8
        confirmed.append(r)
        if r['lost'] == 0 and r['sent'] > 0:
            break
    return {'probes': probes, 'holds': confirmed}


if __name__ == '__main__':
    import tempfile
    print(run(3.0, 2.0, tempfile.mkdtemp(prefix='bench-rec-')))
