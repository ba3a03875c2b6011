"""Write bench/RESULTS.md from the figures of run_benchmarks.py."""

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
if os.path.dirname(HERE) not in sys.path:
    sys.path.insert(0, os.path.dirname(HERE))

from bench.baseline import (  # noqa: E402
    baseline_problems, DRIFT_FACTOR, DRIFT_SLACK_US, RATIO_FLOOR, RETRIES, run_problems,
    verdict)

NOTES_FILE = os.path.join(HERE, 'NOTES.md')


def _us(seconds):
    return f'{seconds * 1e6:.3f}'


def _met(ok):
    return '**met**' if ok else '**missed**'


def _compute(results, out):
    c = results['compute']
    single = c['single']
    ours = single['torque_split_one']
    out.append('## Compute, one sample\n')
    out.append('The full ACC/CENT/COR/GRV/TOTAL split of one state. Ours is '
               '`torque_split_one(params, q, qd, qdd)` with tuples of floats, as '
               '`dynamics_node` calls it. Pinocchio computes the same split from Python with '
               'five calls per state (`computeGeneralizedGravity`, `rnea(q, 0, qdd)`, '
               '`rnea(q, qd, 0)` and `rnea(q, qd_j e_j, 0)` for j = 1, 2) on numpy arrays '
               'built beforehand. Robotics Toolbox does the same with `DHRobot.rne` (five '
               'calls). Times are per state, over 64 random states, min and median of '
               'repeated runs; the ratio is peer time / our time (min over min).\n')
    out.append('| implementation | min [us] | median [us] | ratio to ours (min) | '
               'ratio (median) |')
    out.append('|---|---|---|---|---|')
    for name, (lo, med) in single.items():
        out.append(f'| {name} | {_us(lo)} | {_us(med)} | {lo / ours[0]:.2f} | '
                   f'{med / ours[1]:.2f} |')
    ratio = single['pinocchio'][0] / ours[0]
    out.append('')
    out.append(f"Goal: at least 3 times faster than Pinocchio's Python path: {ratio:.1f} "
               f'times, {_met(ratio >= 3.0)}.\n')
    agreement = ', '.join(f'{k} {v:.1e} N m' for k, v in c['agreement'].items())
    out.append(f"Largest difference of the peers' split from ours: {agreement}. "
               f'Robotics Toolbox: {c["rtb_note"]}.\n')
    batch = c['batch']
    ours_b = batch['torque_split (vectorised)']
    out.append('## Compute, batch\n')
    out.append(f'The split over {c["batch_n"]:,} states with the vectorised `torque_split` '
               '(numpy, arrays of shape (N, 2)), against the peers looped from Python over a '
               'subset (N in the table; time per state is what is compared; the full 10^6 '
               'loop would only take longer to say the same). Min and median of repeated '
               'runs.\n')
    out.append('| implementation | states timed | min per state [us] | median per state [us] '
               '| total for 10^6 (min) [s] | peer / ours (min) | peer / ours (median) |')
    out.append('|---|---|---|---|---|---|---|')
    for name, (lo, med, n) in batch.items():
        out.append(f'| {name} | {n:,} | {_us(lo)} | {_us(med)} | {lo * 1e6:.3f} | '
                   f'{lo / ours_b[0]:.1f} | {med / ours_b[1]:.1f} |')
    ratio = batch['pinocchio looped'][0] / ours_b[0]
    ratio_med = batch['pinocchio looped'][1] / ours_b[1]
    out.append('')
    out.append(f'Goal: at least 50 times faster than Pinocchio looped from Python: '
               f'{ratio:.0f} times on min, {ratio_med:.0f} times on median, '
               f'{_met(ratio >= 50.0)}.\n')


def _latency(results, out):
    runs = results['latency']
    out.append('## Node latency\n')
    out.append(f'A sender process publishes `joint_setpoints` at 1 kHz for '
               f'{results["duration_s"]:.0f} s with the header stamp set to '
               '`time.time_ns()` just before `publish`. The node under test runs in a second '
               'process and a receiver in a third takes `time.time_ns()` at the start of its '
               '`feedforward_effort` callback; latency = receive time - stamp. The baseline, '
               '`relay`, is `bench/relay_node.py`: it subscribes to `joint_setpoints` and '
               'republishes each JointState on `feedforward_effort`, nothing else, with '
               "dynamics_node's receive path: the same QoS (reliable, volatile, keep-last "
               '2000), the same executor and, with the SingleThreadedExecutor, the same '
               'draining (each callback also takes up to 100 already-queued messages). '
               '`naive_relay` (one message per executor callback) is a reference row without '
               'a verdict. Sender and receiver always use the SingleThreadedExecutor; only '
               'the node under test changes executor. Every run has a timeout.\n')
    out.append(f'The baseline is plausible only if it lost nothing, did not fall behind (the '
               f'p50 of each quarter of its run stays within {DRIFT_FACTOR:g} x its first '
               f"quarter's p50 + {DRIFT_SLACK_US / 1e3:g} ms) and the node's p50 is at least "
               f"{RATIO_FLOOR:g} times the baseline's; otherwise both are measured again, at "
               f'most {RETRIES} times, and the verdict is **invalid** '
               '(`bench/baseline.py`).\n')
    out.append('| executor | node | attempt | sent | received | lost | p50 [ms] | p99 [ms] | '
               'max [ms] | p50 of quarters 1-4 [ms] | p50 / relay p50 |')
    out.append('|---|---|---|---|---|---|---|---|---|---|---|')
    by_key = {(r['executor'], r['target'], r.get('attempt', 1)): r for r in runs}
    verdicts = []
    for executor in ('single_threaded', 'events'):
        attempts = sorted({a for (e, t, a) in by_key if e == executor and t == 'relay'})
        last = attempts[-1] if attempts else 1
        for attempt in attempts or [1]:
            relay = by_key.get((executor, 'relay', attempt), {})
            for target, label in (('relay', 'relay (baseline)'),
                                  ('dynamics_node', 'dynamics_node'),
                                  ('naive_relay', 'naive_relay (reference)')):
                r = by_key.get((executor, target, 1 if target == 'naive_relay' else attempt))
                if r is None or (target == 'naive_relay' and attempt != last):
                    continue
                out.append(_latency_row(executor, label,
                                        '-' if target == 'naive_relay' else attempt, r, relay))
        relay = by_key.get((executor, 'relay', last), {})
        node = by_key.get((executor, 'dynamics_node', last), {})
        if 'p50_us' in node:
            problems = baseline_problems(relay, node) if relay else ['not measured']
            ratio = node['p50_us'] / relay['p50_us'] if 'p50_us' in relay else float('nan')
            ok = node['lost'] == 0 and ratio <= 1.25
            tried = f' after {len(attempts)} attempts' if len(attempts) > 1 else ''
            verdicts.append(f'{executor}: lost {node["lost"]}, p50 ratio {ratio:.2f}{tried}: '
                            f'{verdict(problems, ok)}')
        else:
            verdicts.append(f'{executor}: nothing received (lost {node.get("lost", "?")} of '
                            f'{node.get("sent", "?")}; the relay received '
                            f'{relay.get("received", "?")}): {verdict([], False)}')
    out.append('')
    out.append("Goal: zero loss and p50 at most 1.25 times the relay's. "
               + '; '.join(verdicts) + '.\n')


def _latency_row(executor, label, attempt, r, relay):
    """Return one table row of the latency section; the ratio is against ``relay``."""
    def ms(value):
        return f'{value / 1e3:.2f}'

    def field(key):
        return ms(r[key]) if key in r else 'n/a'
    ratio = 'n/a'
    if 'p50_us' in r and 'p50_us' in relay:
        ratio = f'{r["p50_us"] / relay["p50_us"]:.2f}'
    parts = ' / '.join(ms(p) for p in r.get('part_p50s_us') or []) or 'n/a'
    return (f'| {executor} | {label} | {attempt} | {r.get("sent", 0)} | {r["received"]} | '
            f'{r["lost"]} | {field("p50_us")} | {field("p99_us")} | {field("max_us")} | '
            f'{parts} | {ratio} |')


def _recorder(results, out):
    rec = results['recorder']
    out.append('## Recorder\n')
    out.append('`bag_recorder` (MCAP, default flush) records four JointState topics that '
               'one publisher process fills round robin at a total rate R; after the '
               'publisher has sent everything and every message was acknowledged, the '
               'recorder is stopped with SIGINT (it drains, then closes the bag) and the bag '
               'is read back. Loss = sent - in the bag. Short probes at increasing rates '
               'find the limit, then the best zero-loss rate is held for the full duration '
               '(stepping down if it loses).\n')
    out.append('| run | target rate [msg/s] | achieved [msg/s] | duration [s] | sent | '
               'in bag | lost |')
    out.append('|---|---|---|---|---|---|---|')
    for kind, rows in (('probe', rec['probes']), ('hold', rec['holds'])):
        for r in rows:
            out.append(f'| {kind} | {r["rate"]} | {r["achieved_rate"]:.0f} | '
                       f'{r["duration_s"]:.0f} | {r.get("sent", 0)} | {r["recorded"]} | '
                       f'{r["lost"]} |')
    held = [r for r in rec['holds'] if r['lost'] == 0 and r.get('sent', 0) > 0]
    out.append('')
    if held:
        best = held[0]
        out.append(f'Highest total rate recorded for {best["duration_s"]:.0f} s with zero '
                   f'loss: **{best["rate"]} msg/s** (achieved {best["achieved_rate"]:.0f}). '
                   f'That is {best["rate"] / 7000.0:.2f} times the load of a 1 kHz run '
                   f'(7 stream topics at 1 kHz = 7000 msg/s). {_probe_limit(rec["probes"])} '
                   'No numeric goal was set.\n')
    else:
        out.append('No rate was held with zero loss.\n')


def _probe_limit(probes):
    """Say what ended the probing: a loss, a publisher too slow, or the last rate probed."""
    last = probes[-1] if probes else None
    if last is None:
        return 'No probe ran.'
    if last['lost'] != 0:
        return (f'The first probe that lost messages, {last["rate"]} msg/s, shows where the '
                'limit lies.')
    if last['achieved_rate'] < 0.9 * last['rate']:
        return (f'At {last["rate"]} msg/s the publisher process itself reached only '
                f'{last["achieved_rate"]:.0f} msg/s without the recorder losing anything, so '
                "the recorder's limit lies above what one Python publisher can send.")
    return (f'No probe lost messages up to the highest rate probed ({last["rate"]} msg/s), '
            'so the limit lies above it.')


def _player(results, out):
    player = results['player']
    out.append('## Player\n')
    out.append(f'A bag of {results["duration_s"]:.0f} s of JointState messages, 1 kHz on '
               'average with intervals drawn uniformly from [0.5, 1.5] ms, is replayed by '
               '`bag_player` into a receiver that takes `time.time_ns()` at each callback. '
               'Error = |replayed interval - recorded interval| per consecutive pair. '
               'Baseline in the same run: a minimal Python loop (`bench/latency_peers.py` '
               'sender) that sleeps to the same schedule and publishes, received the same '
               'way.\n')
    out.append('| source | expected | received | p50 error [us] | p99 error [us] | '
               'max error [us] |')
    out.append('|---|---|---|---|---|---|')
    for kind, r in player.items():
        if kind not in ('baseline', 'bag_player'):
            continue

        def f(key, r=r):
            return f'{r[key]:.1f}' if key in r else 'n/a'
        out.append(f'| {kind} | {r["expected"]} | {r["received"]} | {f("p50_us")} | '
                   f'{f("p99_us")} | {f("max_us")} |')
    base, play = player.get('baseline', {}), player.get('bag_player', {})
    out.append('')
    problems = run_problems(base)
    tried = base.get('attempt', 1)
    if tried > 1 or problems:
        out.append(f'The baseline was measured {tried} time(s) (with the player each time): '
                   + ('; '.join(f'attempt {i}: {", ".join(r["problems"])}' for i, r in
                                enumerate(base.get('earlier_attempts', []), 1)) or '-')
                   + '.\n')
    if problems:
        out.append(f'No ratio is reported: the baseline is **invalid** ({"; ".join(problems)}; '
                   'a plausible baseline loses nothing and its lag behind the schedule stays '
                   f"within {DRIFT_FACTOR:g} x its first quarter's p50 + "
                   f'{DRIFT_SLACK_US / 1e3:g} ms).\n')
    elif 'p50_us' in base and 'p50_us' in play:
        out.append(f'Ratio bag_player / baseline: p50 {play["p50_us"] / base["p50_us"]:.2f}, '
                   f'p99 {play["p99_us"] / base["p99_us"]:.2f}. Relative to the recorded '
                   f'median interval ({play["recorded_p50_interval_us"]:.0f} us) the '
                   f"player's p50 error is "
                   f'{play["p50_us"] / play["recorded_p50_interval_us"]:.2f}. '
                   'No numeric goal was set.\n')


def write_report(results, path):
    m = results['machine']
    out = ['# Benchmarks (issue 7)\n']
    out.append('Command: `python bench/run_benchmarks.py` (`--quick` for a ~5 s smoke run). '
               'Every figure is a ratio against a baseline measured in the same run; '
               'absolute times are shown but not relied on (this machine is shared and '
               'noisy).\n')
    if results.get('quick'):
        out.append('**This is a --quick run (5 s instead of 60 s, smaller batches).**\n')
    out.append('## Machine and software\n')
    out.append('| item | value |')
    out.append('|---|---|')
    out.append(f'| CPU | {m["cpu"]} |')
    out.append(f'| cores (nproc) | {m["nproc"]} |')
    out.append(f'| platform | {m["platform"]} |')
    out.append(f'| Python | {m["python"]} |')
    for name, version in m['versions'].items():
        out.append(f'| {name} | {version} |')
    load = m.get('loadavg_start')
    if load:
        out.append(f'| load average at start / end | {load[0]:.1f} / '
                   f'{m.get("loadavg_end", [float("nan")])[0]:.1f} |')
    if 'wall_time_s' in results:
        out.append(f'| wall time of the run | {results["wall_time_s"]:.0f} s |')
    out.append('')
    _compute(results, out)
    _latency(results, out)
    _recorder(results, out)
    _player(results, out)
    if os.path.exists(NOTES_FILE):
        with open(NOTES_FILE) as stream:
            out.append(stream.read())
    with open(path, 'w') as stream:
        stream.write('\n'.join(out).rstrip() + '\n')


if __name__ == '__main__':
    with open(os.path.join(HERE, 'results.json')) as stream:
        write_report(json.load(stream), os.path.join(HERE, 'RESULTS.md'))
