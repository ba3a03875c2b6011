"""bench/baseline.py: a ratio against an implausible baseline is invalid, never met."""

import os

import pytest

#: bench/ is not installed; colcon test runs in a build folder without it.
BENCH = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'bench')
if not os.path.isdir(BENCH):
    pytest.skip('bench/ is not in this tree', allow_module_level=True)

from bench.baseline import (  # noqa: E402, I100 - after the skip above
    baseline_problems, measure_until_plausible, RATIO_FLOOR, RETRIES, verdict)
from bench.report import write_report  # noqa: E402

GOAL_RATIO = 1.25      # report.py's latency goal: node p50 at most 1.25 x the relay's


def relay_run(p50_us=500.0, parts=(500.0, 510.0, 490.0, 505.0), lost=0):
    return {'target': 'relay', 'sent': 1000, 'received': 1000 - lost, 'lost': lost,
            'duplicates': 0, 'p50_us': p50_us, 'p99_us': 2 * p50_us, 'max_us': 4 * p50_us,
            'part_p50s_us': list(parts)}


def node_run(p50_us):
    return {'target': 'dynamics_node', 'sent': 1000, 'received': 1000, 'lost': 0,
            'duplicates': 0, 'p50_us': p50_us, 'p99_us': 2 * p50_us, 'max_us': 4 * p50_us,
            'part_p50s_us': [p50_us] * 4}


def judged(relay, node):
    """Return report.py's verdict on ``node`` against ``relay``, as its rule has it."""
    ratio = node['p50_us'] / relay['p50_us']
    return verdict(baseline_problems(relay, node), node['lost'] == 0 and ratio <= GOAL_RATIO)


#: The relay of issue 20: it falls behind, its late p50 100 times its early one.
BEHIND = relay_run(p50_us=20_000.0, parts=(300.0, 3_000.0, 30_000.0, 30_000.0))


def test_ratio_003_against_a_relay_that_fell_behind_is_invalid():
    node = node_run(0.03 * BEHIND['p50_us'])
    problems = baseline_problems(BEHIND, node)
    assert any('fell behind' in p for p in problems)
    assert any(f'below {RATIO_FLOOR:g}' in p for p in problems)
    assert judged(BEHIND, node).startswith('**invalid** (baseline: ')
    assert 'met' not in judged(BEHIND, node)


def test_plausible_baseline_with_ratio_1_1_is_met():
    relay = relay_run()
    node = node_run(1.1 * relay['p50_us'])
    assert baseline_problems(relay, node) == []
    assert judged(relay, node) == '**met**'


def test_plausible_baseline_with_ratio_1_5_is_missed():
    relay = relay_run()
    assert judged(relay, node_run(1.5 * relay['p50_us'])) == '**missed**'


def test_ratio_0_5_with_an_otherwise_fine_relay_is_invalid():
    relay = relay_run()
    node = node_run(0.5 * relay['p50_us'])
    problems = baseline_problems(relay, node)
    assert len(problems) == 1 and '0.50' in problems[0]
    assert judged(relay, node).startswith('**invalid**')


def test_lossy_baseline_is_invalid():
    relay = relay_run(lost=3)
    node = node_run(relay['p50_us'])
    assert baseline_problems(relay, node) == ['lost 3']
    assert judged(relay, node) == '**invalid** (baseline: lost 3)'


def test_baseline_without_its_quarters_is_invalid():
    relay = relay_run()
    del relay['part_p50s_us']
    assert judged(relay, node_run(relay['p50_us'])).startswith('**invalid**')


def test_measure_until_plausible_is_bounded():
    calls = []

    def broken(attempt):
        calls.append(attempt)
        return attempt
    attempts = measure_until_plausible(broken, lambda result: ['broken'], log=lambda s: None)
    assert calls == list(range(1, RETRIES + 2))
    assert [problems for _, problems in attempts] == [['broken']] * (RETRIES + 1)
    calls.clear()
    attempts = measure_until_plausible(broken, lambda result: [] if result == 2 else ['x'],
                                       log=lambda s: None)
    assert calls == [1, 2] and attempts[-1] == (2, [])


def results_like_json(latency, player_baseline_parts=(20.0, 25.0, 22.0, 21.0)):
    """Return a results dict shaped like bench/results.json, with these latency rows."""
    base = {'expected': 1000, 'received': 1000, 'lost': 0, 'p50_us': 30.0, 'p99_us': 90.0,
            'max_us': 200.0, 'recorded_p50_interval_us': 1000.0,
            'part_p50s_us': list(player_baseline_parts), 'attempt': 1, 'problems': [],
            'earlier_attempts': []}
    return {
        'quick': True, 'duration_s': 5.0, 'wall_time_s': 100.0,
        'machine': {'cpu': 'test', 'nproc': 2, 'python': '3', 'platform': 'test',
                    'versions': {'numpy': 'x'}, 'loadavg_start': [0.5, 0, 0],
                    'loadavg_end': [0.6, 0, 0]},
        'compute': {'single': {'torque_split_one': [1e-6, 1.1e-6], 'pinocchio': [4e-6, 5e-6]},
                    'agreement': {'pinocchio': 1e-12}, 'rtb_note': 'n/a',
                    'batch_n': 1000,
                    'batch': {'torque_split (vectorised)': [1e-8, 1.1e-8, 1000],
                              'pinocchio looped': [4e-6, 5e-6, 100]}},
        'latency': latency,
        'recorder': {'probes': [{'rate': 7000, 'achieved_rate': 7000.0, 'duration_s': 3.0,
                                 'sent': 21000, 'recorded': 21000, 'lost': 0}],
                     'holds': [{'rate': 7000, 'achieved_rate': 7000.0, 'duration_s': 5.0,
                                'sent': 35000, 'recorded': 35000, 'lost': 0}]},
        'player': {'baseline': base, 'bag_player': dict(base, p50_us=40.0)},
    }


def latency_section(results, tmp_path):
    path = tmp_path / 'RESULTS.md'
    write_report(results, str(path))
    text = path.read_text()
    return text[text.index('## Node latency'):text.index('## Recorder')], text


def rows(executor, relay, node, attempt=1):
    return [dict(relay, executor=executor, attempt=attempt),
            dict(node, executor=executor, attempt=attempt)]


def test_write_report_never_says_met_on_an_implausible_relay(tmp_path):
    latency = (rows('single_threaded', BEHIND, node_run(0.03 * BEHIND['p50_us']))
               + rows('events', relay_run(lost=5), node_run(500.0)))
    section, _ = latency_section(results_like_json(latency), tmp_path)
    assert '**met**' not in section
    assert section.count('**invalid** (baseline: ') == 2


def test_write_report_judges_the_last_attempt(tmp_path):
    relay = relay_run()
    latency = (rows('single_threaded', BEHIND, node_run(500.0), attempt=1)
               + rows('single_threaded', relay, node_run(1.1 * relay['p50_us']), attempt=2)
               + [dict(relay_run(), target='naive_relay', executor='single_threaded')]
               + rows('events', relay, node_run(relay['p50_us'])))
    section, _ = latency_section(results_like_json(latency), tmp_path)
    assert 'single_threaded: lost 0, p50 ratio 1.10 after 2 attempts: **met**' in section
    assert 'events: lost 0, p50 ratio 1.00: **met**' in section
    assert 'naive_relay (reference)' in section


def test_write_report_gives_no_player_ratio_on_an_implausible_baseline(tmp_path):
    relay = relay_run()
    results = results_like_json(rows('events', relay, node_run(relay['p50_us'])),
                                player_baseline_parts=(20.0, 5_000.0, 9_000.0, 12_000.0))
    _, text = latency_section(results, tmp_path)
    player = text[text.index('## Player'):]
    assert 'Ratio bag_player / baseline' not in player
    assert 'the baseline is **invalid** (fell behind' in player
