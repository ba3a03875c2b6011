"""
Issue 7 benchmarks, one command: ``python bench/run_benchmarks.py [--quick]``.

Writes bench/RESULTS.md (and bench/results.json with the raw figures). ``--quick`` shortens
the 60 s runs to about 5 s. ``--from-json FILE`` only rewrites RESULTS.md from saved figures.
"""

import argparse
import importlib.metadata
import json
import os
import platform
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from bench import compute, latency, player_timing, recorder_rate  # noqa: E402
from bench.report import write_report  # noqa: E402


def machine():
    cpu = 'unknown'
    try:
        with open('/proc/cpuinfo') as stream:
            for line in stream:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    versions = {}
    for name in ('numpy', 'pin', 'rclpy', 'roboticstoolbox-python', 'rosbags'):
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = 'not installed'
    return {'cpu': cpu, 'nproc': os.cpu_count(), 'python': platform.python_version(),
            'platform': platform.platform(), 'versions': versions,
            'loadavg_start': os.getloadavg()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='about 5 s instead of 60 s runs')
    parser.add_argument('--from-json', help='rewrite RESULTS.md from this results.json')
    parser.add_argument('--output', default=os.path.join(HERE, 'RESULTS.md'))
    args = parser.parse_args(argv)
    if args.from_json:
        with open(args.from_json) as stream:
            results = json.load(stream)
        write_report(results, args.output)
        return 0
    duration = 5.0 if args.quick else 60.0
    work_dir = tempfile.mkdtemp(prefix='twolink-bench-')
    started = time.monotonic()
    results = {'quick': args.quick, 'duration_s': duration, 'machine': machine(),
               'work_dir': work_dir}

    def save():
        with open(os.path.join(HERE, 'results.json'), 'w') as stream:
            json.dump(results, stream, indent=1)
    print('compute ...', flush=True)
    results['compute'] = compute.run(quick=args.quick)
    save()
    print('node latency ...', flush=True)
    results['latency'] = latency.run(duration, work_dir, log=lambda s: print(s, flush=True))
    save()
    print('recorder ...', flush=True)
    results['recorder'] = recorder_rate.run(duration, 3.0 if args.quick else 8.0, work_dir,
                                            log=lambda s: print(s, flush=True))
    save()
    print('player ...', flush=True)
    results['player'] = player_timing.run(duration, work_dir,
                                          log=lambda s: print(s, flush=True))
    results['machine']['loadavg_end'] = os.getloadavg()
    results['wall_time_s'] = time.monotonic() - started
    save()
    write_report(results, args.output)
    print(f'wrote {args.output} in {results["wall_time_s"]:.0f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
