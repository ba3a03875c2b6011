"""
Player: replayed inter-message intervals against the recorded ones.

The baseline (a Python loop publishing to the same schedule) must be plausible for the ratio
to be reported (bench/baseline.py on its lag behind the schedule); it is measured again, with
the player, at most bench.baseline.RETRIES times.
"""

import os
import time

from bench.baseline import measure_until_plausible, part_p50s, run_problems
from bench.peers import finish
import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from twolink_dynamics.bag.writer import BagWriter
from twolink_dynamics.ros.graph import NodeGraph

TOPIC = '/feedforward_effort'


def make_bag(path, duration, seed=4):
    """Write a JointState bag at 1 kHz on average, intervals uniform in [0.5, 1.5] ms."""
    rng = np.random.default_rng(seed)
    n = int(round(duration * 1000))
    intervals = rng.integers(500_000, 1_500_001, n - 1)
    offsets = np.concatenate([[0], np.cumsum(intervals)]).astype(np.int64)
    start_ns = 1_700_000_000 * 1_000_000_000
    msg = JointState()
    msg.name = ['joint1', 'joint2']
    with BagWriter(path, overwrite=True) as writer:
        writer.add_topic(TOPIC, 'sensor_msgs/msg/JointState')
        for k, offset in enumerate(offsets):
            msg.header.stamp.sec = int(k // 1_000_000_000)
            msg.header.stamp.nanosec = int(k % 1_000_000_000)
            msg.effort = [float(k), 0.0]
            writer.write(TOPIC, int(start_ns + offset), serialize_message(msg))
    return offsets


def _receive(group, run_dir, count, timeout):
    ready = os.path.join(run_dir, 'ready')
    out = os.path.join(run_dir, 'receiver.npz')
    receiver = group.start('receiver', {
        'role': 'receiver', 'count': count, 'ready_file': ready, 'out_file': out,
        'timeout': float(timeout)}, module='bench.latency_peers')
    return receiver, ready, out


def _errors(offsets, out):
    try:
        received = np.load(out)['received']
    except (OSError, ValueError, KeyError):
        received = np.zeros(0, dtype=np.int64)
    result = {'expected': int(len(offsets)), 'received': int(len(received)),
              'lost': int(len(offsets) - len(received))}
    if len(received) == len(offsets) and len(offsets) > 1:
        error_us = np.abs(np.diff(received) - np.diff(offsets)) / 1e3
        # lag behind the schedule, over the smallest lag: grows if the source falls behind
        lag_ns = received - offsets
        result['part_p50s_us'] = part_p50s((lag_ns - lag_ns.min()) / 1e3)
        result.update(p50_us=float(np.percentile(error_us, 50)),
                      p99_us=float(np.percentile(error_us, 99)),
                      max_us=float(error_us.max()),
                      recorded_p50_interval_us=float(np.median(np.diff(offsets)) / 1e3))
    return result


def run(duration, work_dir, domain_base=220, log=print):
    bag = os.path.join(work_dir, 'player-bag')
    offsets = make_bag(bag, duration)
    schedule = os.path.join(work_dir, 'schedule.npy')
    np.save(schedule, offsets)
    attempts = measure_until_plausible(
        lambda attempt: _measure(bag, offsets, schedule, duration, work_dir, domain_base,
                                 attempt, log),
        lambda results: run_problems(results['baseline']), log=log)
    results, problems = attempts[-1]
    results['baseline'].update(attempt=len(attempts), problems=problems,
                               earlier_attempts=[dict(r, problems=p) for r, p in attempts[:-1]])
    return results


def _measure(bag, offsets, schedule, duration, work_dir, domain_base, attempt, log):
    """Replay once with the baseline and once with bag_player; return their figures."""
    results = {}
    for domain, kind in ((domain_base, 'baseline'), (domain_base + 1, 'bag_player')):
        log(f'  player timing: {kind}, {duration:.0f} s (attempt {attempt})')
        run_dir = os.path.join(work_dir, f'player-{kind}-{attempt}')
        os.makedirs(run_dir, exist_ok=True)
        with NodeGraph(domain, run_dir) as group:
            receiver, ready, out = _receive(group, run_dir, len(offsets), duration + 90.0)
            deadline = time.monotonic() + 30.0
            while not os.path.exists(ready) and time.monotonic() < deadline:
                time.sleep(0.02)
            # receiver readiness first, so the player's wait_for_subscribers sees it
            if kind == 'bag_player':
                source = group.start('bag_player', {'bag': bag, 'wait_for_subscribers': 1},
                                     name='player')
            else:
                go = os.path.join(run_dir, 'go')
                source = group.start('sender', {
                    'role': 'sender', 'count': len(offsets), 'schedule_file': schedule,
                    'go_file': go, 'timeout': 60.0}, remaps={'joint_setpoints': TOPIC},
                    module='bench.latency_peers')
                open(go, 'w').close()
            finish(source, duration + 60.0, then=receiver)
            group.stop_all()
        results[kind] = _errors(offsets, out)
        log(f'    {results[kind]}')
    return results


if __name__ == '__main__':
    import tempfile
    print(run(3.0, tempfile.mkdtemp(prefix='bench-player-')))
