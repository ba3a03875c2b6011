"""
The sanity rule every ratio against a baseline in bench/ passes before it is reported.

A baseline stands for the floor of what is measured: a ratio against it means something only
if the baseline ran cleanly. A baseline run is implausible when

- it lost a message (it did not receive everything that was sent), or
- it fell behind: the p50 of some quarter of its series (in arrival order) is above
  ``DRIFT_FACTOR`` times the p50 of its first quarter plus ``DRIFT_SLACK_US``; a relay that
  does not keep up with its input builds a queue, and its latency grows over the run, or
- (latency only) the node under test, which does more work than the baseline, has a p50
  below ``RATIO_FLOOR`` times the baseline's: the baseline was slower than what it bounds.

A broken baseline is measured again (with the node, so that both run under the same load)
at most ``RETRIES`` times; if it is still implausible the verdict is *invalid*, never met.
"""

import numpy as np

#: A node/baseline p50 ratio below this means the baseline is broken, not the node fast.
RATIO_FLOOR = 0.7
#: A quarter's p50 above DRIFT_FACTOR x the first quarter's p50 + DRIFT_SLACK_US: behind.
DRIFT_FACTOR = 2.0
#: Absolute slack of the drift rule [us]: one period at 1 kHz, so that noise on a p50 of a
#: few hundred microseconds is not taken for a backlog.
DRIFT_SLACK_US = 1000.0
#: How many times an implausible baseline is measured again before the verdict is invalid.
RETRIES = 2
#: The series is cut into this many parts, in arrival order, for the drift rule.
PARTS = 4


def part_p50s(series_us, parts=PARTS):
    """Return the p50 of each of ``parts`` consecutive parts of ``series_us`` ([] if short)."""
    series_us = np.asarray(series_us, dtype=float)
    if len(series_us) < parts:
        return []
    return [float(np.median(part)) for part in np.array_split(series_us, parts)]


def run_problems(run):
    """
    Return why one baseline run is implausible: loss, falling behind (empty if neither).

    ``run`` has ``lost`` (messages sent but not received), ``p50_us`` (missing if nothing
    arrived) and ``part_p50s_us`` (:func:`part_p50s` of its series).
    """
    out = []
    if 'p50_us' not in run:
        out.append('nothing received')
    if run.get('lost'):
        out.append(f'lost {run["lost"]}')
    parts = run.get('part_p50s_us') or []
    if parts:
        limit = DRIFT_FACTOR * parts[0] + DRIFT_SLACK_US
        worst = max(range(len(parts)), key=parts.__getitem__)
        if parts[worst] > limit:
            out.append(f'fell behind (p50 of part {worst + 1}/{len(parts)} '
                       f'{parts[worst] / 1e3:.2f} ms, above {DRIFT_FACTOR:g} x the first '
                       f"part's {parts[0] / 1e3:.2f} ms + {DRIFT_SLACK_US / 1e3:g} ms)")
    elif 'p50_us' in run:
        out.append('too few samples to tell whether it fell behind')
    return out


def ratio_problems(baseline_p50_us, node_p50_us):
    """Return why a node/baseline p50 ratio is implausible (below RATIO_FLOOR), else []."""
    if not baseline_p50_us or node_p50_us is None:
        return []
    ratio = node_p50_us / baseline_p50_us
    if ratio < RATIO_FLOOR:
        return [f'node p50 / baseline p50 = {ratio:.2f}, below {RATIO_FLOOR:g}: the baseline '
                'was slower than the node it bounds']
    return []


def baseline_problems(baseline_run, node_run):
    """Return every reason why ``baseline_run`` cannot bound ``node_run`` (empty: plausible)."""
    return run_problems(baseline_run) + ratio_problems(baseline_run.get('p50_us'),
                                                       node_run.get('p50_us'))


def verdict(problems, ok, mark='**'):
    """Return ``invalid (baseline: ...)`` if there are ``problems``, else met or missed."""
    if problems:
        return f'{mark}invalid{mark} (baseline: {"; ".join(problems)})'
    return f'{mark}{"met" if ok else "missed"}{mark}'


def measure_until_plausible(measure, problems_of, retries=RETRIES, log=print):
    """
    Call ``measure(attempt)`` until ``problems_of(its result)`` is empty, at most 1 + retries.

    Returns the list of ``(result, problems)`` of every attempt, the last one last.
    """
    attempts = []
    for attempt in range(1, retries + 2):
        result = measure(attempt)
        problems = problems_of(result)
        attempts.append((result, problems))
        if not problems:
            break
        log(f'    implausible baseline (attempt {attempt} of {retries + 1}): '
            + '; '.join(problems))
    return attempts
