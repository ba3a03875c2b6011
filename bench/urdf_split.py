"""
Speed of the URDF model's split: plain Pinocchio (n + 3 passes per sample) vs our paths.

    .venv-test/bin/python bench/urdf_split.py [--samples 1000000] [--output bench/URDF_RESULTS.md]

Baseline: Pinocchio from Python per sample, computeGeneralizedGravity, rnea without gravity
for ACC, for the whole velocity and for each probe qd_j e_j, and rnea for TOTAL (issue 11).
It is timed on ``--baseline-samples`` states and compared per sample with the batch path
(``UrdfChainModel.split`` on ``--samples`` states) and the node's one-sample path
(``split_one`` on plain lists); every part must agree within 1e-9 N m.  All ratios come from
one run; the file says what the machine was.
"""

import argparse
import datetime
import importlib.metadata
import os
import platform
import sys
import time

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from twolink_dynamics.model.urdf_model import UrdfChainModel  # noqa: E402

CHUNK = 2000
ROBOTS_DIR = str(importlib.metadata.distribution('example-robot-data').locate_file(
    'cmeel.prefix/share/example-robot-data/robots'))
ROBOTS = {
    'UR5': ('ur_description/urdf/ur5_robot.urdf', None),
    'Panda (fingers locked)': ('panda_description/urdf/panda.urdf',
                               [f'panda_joint{i}' for i in range(1, 8)]),
}


def plain_pinocchio(path, joint_names):
    """Return Pinocchio's model of the URDF with the joints not in joint_names locked at 0."""
    model = pin.buildModelFromUrdf(path)
    if joint_names:
        lock = [k for k in range(1, model.njoints) if model.names[k] not in joint_names]
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
    return model


def baseline_split(model, q, qd, qdd):
    """Return the split by n + 3 Pinocchio calls per sample, looped in Python: (5, samples, n)."""
    data = model.createData()
    free = pin.Model(model)
    free.gravity.linear = np.zeros(3)
    free_data = free.createData()
    n = model.nv
    zero = np.zeros(n)
    probe = np.zeros(n)
    out = np.empty((5,) + q.shape)
    rnea, gravity = pin.rnea, pin.computeGeneralizedGravity
    for t in range(q.shape[0]):
        config, velocity = q[t], qd[t]
        out[3, t] = gravity(model, data, config)
        out[0, t] = rnea(free, free_data, config, zero, qdd[t])
        velocity_terms = rnea(free, free_data, config, velocity, zero)
        cent = np.zeros(n)
        for j in range(n):
            probe[:] = 0.0
            probe[j] = velocity[j]
            cent += rnea(free, free_data, config, probe, zero)
        out[1, t] = cent
        out[2, t] = velocity_terms - cent
        out[4, t] = rnea(model, data, config, velocity, qdd[t])
    return out


def measure(name, relative, joint_names, samples, baseline_samples):
    """Time the three paths on one robot; return a dict of results."""
    path = os.path.join(ROBOTS_DIR, relative)
    model = UrdfChainModel.from_urdf_file(path, joint_names=joint_names)
    reference = plain_pinocchio(path, joint_names)
    assert tuple(reference.names[1:]) == model.joint_names
    n = model.n
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (samples, n))
    qd = rng.uniform(-2.0, 2.0, (samples, n))
    qdd = rng.uniform(-3.0, 3.0, (samples, n))
    start = time.perf_counter()
    batch = model.split(q, qd, qdd)
    batch_s = time.perf_counter() - start
    m = baseline_samples
    rows = [(q[t].tolist(), qd[t].tolist(), qdd[t].tolist()) for t in range(m)]
    split_one = model.split_one
    base = np.empty((5, m, n))
    ones = []
    base_us = one_us = float('inf')
    # alternate chunks of the two loops and keep each one's fastest chunk: the machine's
    # load changes during a run, and both loops should see the same machine
    for lo in range(0, m, CHUNK):
        hi = min(lo + CHUNK, m)
        start = time.perf_counter()
        base[:, lo:hi] = baseline_split(reference, q[lo:hi], qd[lo:hi], qdd[lo:hi])
        base_us = min(base_us, (time.perf_counter() - start) / (hi - lo) * 1e6)
        start = time.perf_counter()
        ones.extend(split_one(*row) for row in rows[lo:hi])
        one_us = min(one_us, (time.perf_counter() - start) / (hi - lo) * 1e6)
    worst_batch = max(float(np.max(np.abs(batch[p][:m] - base[p]))) for p in range(5))
    worst_one = max(float(np.max(np.abs(np.array([o[p] for o in ones]) - base[p])))
                    for p in range(5))
    batch_us = batch_s / samples * 1e6
    return {'robot': name, 'n': n, 'samples': samples, 'baseline_samples': m,
            'baseline_us': base_us, 'batch_us': batch_us, 'one_us': one_us,
            'batch_ratio': base_us / batch_us, 'one_ratio': base_us / one_us,
            'worst_batch': worst_batch, 'worst_one': worst_one,
            'equal': worst_batch <= 1e-9 and worst_one <= 1e-9}


def report(results, command):
    """Return the Markdown of the results."""
    lines = ['# URDF split: speed against plain Pinocchio', '',
             f'Written by `{command}` on {datetime.datetime.now().isoformat(timespec="seconds")}'
             f' ({platform.machine()}, {os.cpu_count()} cores, Python '
             f'{platform.python_version()}, pin {pin.__version__}, numpy {np.__version__}, '
             f'numba {importlib.metadata.version("numba")}).', '',
             'Baseline: Pinocchio from Python, n + 3 calls per sample (gravity, ACC, velocity '
             'terms, one probe per joint, TOTAL by rnea). Batch: `UrdfChainModel.split` '
             '(O(n) recursion compiled by numba, one thread). One sample: `split_one` on plain '
             'lists, as dynamics_node calls it. Ratios are baseline time / path time per '
             'sample, all from this one run; baseline and one-sample path run in alternating '
             f'chunks of {CHUNK} states and each keeps its fastest chunk.', '',
             '| robot | n | batch samples | baseline µs/sample | batch µs/sample | batch ratio '
             '| one-sample µs | one-sample ratio | largest difference [N m] |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in results:
        lines.append(
            f'| {r["robot"]} | {r["n"]} | {r["samples"]:,} | {r["baseline_us"]:.2f} | '
            f'{r["batch_us"]:.3f} | {r["batch_ratio"]:.1f}x | {r["one_us"]:.2f} | '
            f'{r["one_ratio"]:.1f}x | {max(r["worst_batch"], r["worst_one"]):.1e} |')
    lines += ['', f'Baseline and one-sample path timed on {results[0]["baseline_samples"]:,} '
              'states each; both compared with the baseline on every part of those states '
              '(goal: within 1e-9 N m): '
              + ('all equal.' if all(r['equal'] for r in results) else 'NOT EQUAL.'), '']
    return '\n'.join(lines)


def main(argv=None):
    """Run the measurement and write the Markdown file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--samples', type=int, default=1_000_000)
    parser.add_argument('--baseline-samples', type=int, default=20_000)
    parser.add_argument('--output',
                        default=os.path.join(os.path.dirname(__file__), 'URDF_RESULTS.md'))
    args = parser.parse_args(argv)
    results = [measure(name, relative, joints, args.samples, args.baseline_samples)
               for name, (relative, joints) in ROBOTS.items()]
    command = 'python bench/urdf_split.py' + ''.join(f' {a}' for a in (argv or sys.argv[1:]))
    text = report(results, command)
    with open(args.output, 'w', encoding='utf-8') as stream:
        stream.write(text)
    print(text)
    return 0 if all(r['equal'] for r in results) else 1


if __name__ == '__main__':
    sys.exit(main())
