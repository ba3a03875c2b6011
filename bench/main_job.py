"""
Wall time of the main job against its bound: 1.3 x motion time + 8 s.

Runs ``python -m twolink_dynamics.tools.run_case`` (every paper case, recorded to bags in a
temporary folder) as the main job runs it, ``--runs`` times, and writes bench/MAIN_JOB.md:
wall time, motion time (the sum of the cases' durations), their ratio, the bound and the
overhead per case, for every run.  The machine may be shared: run it more than once.

    .venv-test/bin/python bench/main_job.py --runs 3
"""

import argparse
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from twolink_dynamics.model.paper_cases import PAPER_CASES  # noqa: E402

RESULT = os.path.join(ROOT, 'bench', 'MAIN_JOB.md')


def bound(motion_s):
    """Return the allowed wall time [s] for ``motion_s`` of motion."""
    return 1.3 * motion_s + 8.0


def run_once(cases, domain_id, extra):
    """Run the main job once; return (wall time [s], exit code, stderr, per-case lines)."""
    with tempfile.TemporaryDirectory(prefix='main_job_') as folder:
        command = [sys.executable, '-m', 'twolink_dynamics.tools.run_case', *cases,
                   '--output', os.path.join(folder, 'runs'), '--domain-id', str(domain_id),
                   *extra]
        env = dict(os.environ, PYTHONPATH=ROOT)
        started = time.monotonic()
        result = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True,
                                stdin=subprocess.DEVNULL)
        wall = time.monotonic() - started
    lines = [line.strip() for line in result.stdout.splitlines() if 'recorded to' in line]
    return wall, result.returncode, result.stderr, lines


def load_average():
    """Return the 1, 5 and 15 min load averages as text."""
    try:
        return ' '.join(f'{v:.1f}' for v in os.getloadavg())
    except OSError:
        return 'n/a'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--domain-id', type=int, default=180 + os.getpid() % 40)
    parser.add_argument('cases', nargs='*', default=list(PAPER_CASES))
    args = parser.parse_args(argv)
    motion = sum(PAPER_CASES[c].duration for c in args.cases)
    command = ('python -m twolink_dynamics.tools.run_case '
               + ' '.join(shlex.quote(c) for c in args.cases if args.cases != list(PAPER_CASES))
               + ' --output <temp dir> --domain-id <id>').replace('  ', ' ')
    rows, details = [], []
    for i in range(1, args.runs + 1):
        before = load_average()
        wall, code, err, lines = run_once(args.cases, args.domain_id, [])
        verdict = 'within' if wall <= bound(motion) and code == 0 else 'OVER'
        if code != 0:
            verdict = f'FAILED (exit {code})'
        rows.append(f'| {i} | {wall:.1f} | {motion:.1f} | {wall / motion:.2f} | '
                    f'{bound(motion):.1f} | {(wall - motion) / len(args.cases):.2f} | '
                    f'{verdict} | {before} |')
        print(rows[-1], flush=True)
        details.append(f'run {i}: ' + ('; '.join(lines) if lines else err.strip()[-500:]))
    text = f"""# Main job: wall time against 1.3 x motion time + 8 s

Command (run {args.runs} times, bags to a temporary folder, a domain of its own):

    {command}

Wall time is the whole command: Python start, every node process started once (one graph
for all cases, docs/main_job.md), the motions, the checks, the bags, the shutdown.  Motion
time is the sum of the cases' durations T ({len(args.cases)} cases).  Overhead per case is
(wall - motion) / cases.  The machine is shared with other work, so the load average
(1, 5, 15 min, taken before each run) is shown; before this change the same job took about
160 s (11 s of overhead per case: three processes started and discovered per case, and a
1.2 s wait at the end of each).

| run | wall [s] | motion [s] | wall / motion | bound 1.3 x motion + 8 [s] \
| overhead per case [s] | verdict | load before |
|---|---|---|---|---|---|---|---|
""" + '\n'.join(rows) + """

Per case (time from the case's start to its checks done; a case's motion begins while the
bag of the one before is being checked):

""" + '\n'.join(f'- {d}' for d in details) + f"""

Machine: {platform.node()}, {os.cpu_count()} CPUs, Python {platform.python_version()}.
"""
    with open(RESULT, 'w', encoding='utf-8') as stream:
        stream.write(text)
    print(f'wrote {RESULT}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
