"""
The paper's written observations about its runs (section 3), checked on recorded data.

Each check takes the runs found in a folder (case -> :class:`~.figures.RunData`) and
returns an :class:`Observation`: the figure it cites, the paper's statement in short, the
quantity computed from the bags, the criterion and ``PASS`` / ``FAIL`` (``SKIP`` when a bag
it needs is missing).  Thresholds are stated in each criterion; "near zero" and "almost all"
are read as 1 % and 5 % of the relevant peak, "much larger" as at least 10 times.

Only the paper's cases are checked (:func:`paper_runs`): a bag of a paper case, of two
joints, computed for the paper arm.  A URDF arm's bag (even the paper arm's URDF) or a bag of
another motion is not: the checks read the paper arm's parameters and the paper's motions.
"""

import math
from typing import NamedTuple

import numpy as np

from ..model.paper_cases import PAPER_AVERAGE_SPEED_DEG, PAPER_CASES, PAPER_PEAK_SPEED_DEG

__all__ = ['Observation', 'check_observations', 'paper_runs']

PASS, FAIL, SKIP = 'PASS', 'FAIL', 'SKIP'


class Observation(NamedTuple):
    """One statement of the paper and what the data says about it."""

    figure: str
    statement: str
    quantity: str
    criterion: str
    result: str


def paper_runs(runs) -> dict:
    """Return case -> run of the runs the paper's checks apply to (the first run of a case)."""
    by_case = {}
    for run in runs:
        robot = getattr(run, 'robot', None)
        if (run.case in PAPER_CASES and run.case not in by_case and len(run.joint_names) == 2
                and (robot is None or robot.model != 'urdf')):
            by_case[run.case] = run
    return by_case


def _peak(values):
    values = np.asarray(values, dtype=float)
    return float(np.max(np.abs(values))) if values.size else 0.0


def _tau(run, part, joint):
    return run.torques[part][:, joint]


def _g(x):
    return f'{x + 0.0:.4g}'


def _verdict(condition):
    return PASS if condition else FAIL


def _halves(run, margin_samples=1.5):
    """Masks of the torque samples inside each half of the motion, away from the switches."""
    duration = float(run.parameters.get('duration') or
                     (PAPER_CASES[run.case].duration if run.case in PAPER_CASES else
                      run.torque_t[-1]))
    step = float(np.median(np.diff(run.torque_t))) if len(run.torque_t) > 1 else 0.0
    margin = margin_samples * step
    t = run.torque_t
    first = (t > margin) & (t < duration / 2 - margin)
    second = (t > duration / 2 + margin) & (t < duration - margin)
    return first, second


def _paired(run_a, run_b, part, joint):
    """Return run_b's torque on run_a's time samples (interpolated if stamps differ)."""
    a = _tau(run_a, part, joint)
    if len(run_a.torque_t) == len(run_b.torque_t) and np.allclose(run_a.torque_t,
                                                                  run_b.torque_t, atol=1e-6):
        return a, _tau(run_b, part, joint)
    return a, np.interp(run_a.torque_t, run_b.torque_t, _tau(run_b, part, joint))


def _obs_fig05(runs):
    run = runs['fig05']
    tau1, tau2, grv2 = _tau(run, 'total', 0), _tau(run, 'total', 1), _tau(run, 'grv', 1)
    peak2 = _peak(tau2)
    k = int(np.argmax(np.abs(tau2)))
    theta2 = math.degrees(run.torque_angles(1)[k])
    t_peak = float(run.torque_t[k])
    share = _peak(tau2 - grv2) / peak2 if peak2 else math.inf
    return [
        Observation('Fig. 5-6', 'tau1 is zero', f'max |tau1| = {_g(_peak(tau1))} N·m',
                    'max |tau1| <= 1e-9 N·m', _verdict(_peak(tau1) <= 1e-9)),
        Observation('Fig. 5-6', 'tau2 is almost exactly the gravity term',
                    f'max |tau2 - GRV2| = {_g(_peak(tau2 - grv2))} N·m, '
                    f'{100 * share:.2g} % of max |tau2| = {_g(peak2)} N·m',
                    'max |tau2 - GRV2| <= 5 % of max |tau2|', _verdict(share <= 0.05)),
        Observation('Fig. 5', 'the torque is largest at theta2 = 0',
                    f'theta2 at max |tau2| = {theta2:.3g} deg',
                    '|theta2 at the peak| <= 2 deg', _verdict(abs(theta2) <= 2.0)),
        Observation('Fig. 6', 'the torque is largest at t = 5.5 s (read off the plot)',
                    f't at max |tau2| = {t_peak:.3g} s',
                    '|t - 5.5 s| <= 0.5 s', _verdict(abs(t_peak - 5.5) <= 0.5)),
    ]


def _obs_speed(runs):
    quantities, ok = [], True
    for case, run in sorted(runs.items()):
        j = run.moving_joint
        peak = math.degrees(_peak(run.qd[:, j]))
        duration = run.t[-1] - run.t[0] if len(run.t) > 1 else math.nan
        average = math.degrees(abs(run.q[-1, j] - run.q[0, j])) / duration
        quantities.append(f'{case} {peak:.3g}/{average:.3g}')
        ok = (ok and abs(peak - PAPER_PEAK_SPEED_DEG) <= 0.3
              and abs(average - PAPER_AVERAGE_SPEED_DEG) <= 0.15)
    return [Observation('Figs. 7-9 (all runs)',
                        'the moving joint peaks at 30 deg/s and averages 15 deg/s',
                        'peak/average deg/s: ' + ', '.join(quantities),
                        'each within 1 % of 30 and 15 deg/s', _verdict(ok))]


def _obs_fig10(runs):
    run = runs['fig10']
    tau1, tau2 = _tau(run, 'total', 0), _tau(run, 'total', 1)
    first, second = _halves(run)
    peak1 = _peak(tau1)
    spreads = [float(np.ptp(tau1[m])) if m.any() else math.inf for m in (first, second)]
    means = [float(np.mean(tau1[m])) if m.any() else math.nan for m in (first, second)]
    constant = max(spreads) <= 0.01 * peak1 and means[0] * means[1] < 0
    acc1 = run.qdd[:, 0]
    big = np.abs(acc1) > 0.5 * _peak(acc1)
    tau1_at = np.interp(run.t, run.torque_t, tau1)
    j11 = float(np.median(tau1_at[big] / acc1[big])) if big.any() else math.nan
    p = run.parameters
    i1 = p.get('link1_axial_inertia') or p.get('m1', math.nan) * p.get('d1', math.nan) ** 2 / 3
    return [
        Observation('Fig. 10-11', 'tau1 is constant in each half of the motion',
                    f'spread of tau1 in the halves {_g(spreads[0])}, {_g(spreads[1])} N·m; '
                    f'means {_g(means[0])}, {_g(means[1])} N·m',
                    'spread <= 1 % of max |tau1| in each half (first sample and the switch '
                    'excluded), opposite signs', _verdict(constant)),
        Observation('Fig. 10-11', 'because J11 = m1 d1^2/3 is constant (link 2 hangs down)',
                    f'median tau1 / qdd1 = {_g(j11)} kg m², I1 = {_g(i1)} kg m²',
                    '|tau1/qdd1 - I1| <= 1 % of I1', _verdict(abs(j11 - i1) <= 0.01 * i1)),
        Observation('Fig. 10-11', 'no gravity load on joint 1 (its axis is vertical)',
                    f'max |GRV1| = {_g(_peak(_tau(run, "grv", 0)))} N·m',
                    'max |GRV1| <= 1e-9 N·m', _verdict(_peak(_tau(run, 'grv', 0)) <= 1e-9)),
        Observation('Fig. 12', 'every term of tau2 is very small, practically zero',
                    f'max |tau2| = {_g(_peak(tau2))} N·m, max |tau1| = {_g(peak1)} N·m',
                    'max |tau2| <= 1 % of max |tau1|', _verdict(_peak(tau2) <= 0.01 * peak1)),
    ]


def _obs_fig13(runs):
    run = runs['fig13']
    tau1, tau2 = _tau(run, 'total', 0), _tau(run, 'total', 1)
    rest1 = _peak(tau1 - _tau(run, 'acc', 0))
    rest2 = _peak(tau2 - _tau(run, 'grv', 1))
    ratio = _peak(tau2) / _peak(tau1) if _peak(tau1) else math.inf
    return [
        Observation('Fig. 13-14', 'as in Figs. 10-11, the acceleration effect dominates tau1',
                    f'max |tau1 - ACC1| = {_g(rest1)} N·m of max |tau1| = {_g(_peak(tau1))}',
                    'max |tau1 - ACC1| <= 5 % of max |tau1|',
                    _verdict(rest1 <= 0.05 * _peak(tau1))),
        Observation('Fig. 15', 'tau2 is far larger than tau1, and only gravity contributes',
                    f'max |tau2| / max |tau1| = {ratio:.3g}; max |tau2 - GRV2| = {_g(rest2)} '
                    f'N·m', 'ratio >= 10 and max |tau2 - GRV2| <= 5 % of max |tau2|',
                    _verdict(ratio >= 10 and rest2 <= 0.05 * _peak(tau2))),
    ]


def _obs_theta2_sweep(runs):
    cases = ['fig10', 'fig13', 'fig16', 'fig19']
    peaks = {c: (_peak(_tau(runs[c], 'total', 0)), _peak(_tau(runs[c], 'total', 1)))
             for c in cases}
    text = '; '.join(f'{c}: {_g(p[0])}, {_g(p[1])}' for c, p in peaks.items())
    largest = all(peaks['fig16'][j] >= peaks[c][j] for c in cases for j in range(2))
    smaller = all(peaks['fig19'][j] < peaks['fig16'][j] for j in range(2))
    return [
        Observation('Figs. 10-18', 'with link 2 horizontal (theta2 = 0, fig16) both tau1 and '
                    'tau2 are the largest', f'max |tau1|, max |tau2| [N·m]: {text}',
                    'fig16 has the largest peak of both joints among fig10/13/16/19',
                    _verdict(largest)),
        Observation('Figs. 19-21', 'as theta2 turns positive (30 deg) tau1 and tau2 get smaller '
                    'again', f'fig19: {_g(peaks["fig19"][0])}, {_g(peaks["fig19"][1])} vs '
                    f'fig16: {_g(peaks["fig16"][0])}, {_g(peaks["fig16"][1])} N·m',
                    'both peaks of fig19 below those of fig16', _verdict(smaller)),
    ]


def _obs_fig22(runs):
    run = runs['fig22']
    peak1 = _peak(_tau(run, 'total', 0))
    acc, cor = _peak(_tau(run, 'acc', 0)), _peak(_tau(run, 'cor', 0))
    tau2 = _tau(run, 'total', 1)
    rest2 = _peak(tau2 - _tau(run, 'grv', 1))
    ratio = _peak(tau2) / peak1 if peak1 else math.inf
    return [
        Observation('Fig. 22-23', 'tau1 clearly shows the inertial and the Coriolis effects',
                    f'max |ACC1| = {_g(acc)}, max |COR1| = {_g(cor)}, max |tau1| = '
                    f'{_g(peak1)} N·m', 'max |ACC1| and max |COR1| each >= 10 % of max |tau1|',
                    _verdict(acc >= 0.1 * peak1 and cor >= 0.1 * peak1)),
        Observation('Fig. 24-25', 'tau2 is decided by gravity alone and is far larger than tau1',
                    f'max |tau2 - GRV2| = {_g(rest2)} N·m ({100 * rest2 / _peak(tau2):.2g} %); '
                    f'max |tau2| / max |tau1| = {ratio:.3g}',
                    'max |tau2 - GRV2| <= 5 % of max |tau2| and ratio >= 10',
                    _verdict(rest2 <= 0.05 * _peak(tau2) and ratio >= 10)),
    ]


def _obs_fig26(runs):
    a, b = _paired(runs['fig22'], runs['fig26'], 'total', 0)
    diff1 = _peak(a - b)
    a2, b2 = _paired(runs['fig22'], runs['fig26'], 'total', 1)
    acc_a, acc_b = _paired(runs['fig22'], runs['fig26'], 'acc', 1)
    diff2 = _peak(a2 - b2)
    opposite = _peak(acc_a + acc_b) <= 1e-6 * max(_peak(acc_a), 1e-12) and _peak(acc_a) > 0
    return [
        Observation('Figs. 22 and 26', 'tau1 of fig22 and fig26 agree completely',
                    f'max |tau1(fig22) - tau1(fig26)| = {_g(diff1)} N·m of max |tau1| = '
                    f'{_g(_peak(a))}', 'difference <= 1e-6 of max |tau1| at equal t',
                    _verdict(diff1 <= 1e-6 * _peak(a))),
        Observation('Figs. 25 and 27', 'tau2 almost agree: ACC2 acts with the opposite sign but '
                    'is small, gravity dominates',
                    f'max |tau2(fig22) - tau2(fig26)| = {_g(diff2)} N·m '
                    f'({100 * diff2 / _peak(a2):.2g} % of max |tau2|); max |ACC2(22) + '
                    f'ACC2(26)| = {_g(_peak(acc_a + acc_b))} N·m',
                    'ACC2 of fig26 = -ACC2 of fig22 and tau2 differ by <= 5 % of max |tau2|',
                    _verdict(opposite and diff2 <= 0.05 * _peak(a2))),
    ]


def _obs_fig28(runs):
    run = runs['fig28']
    cor = _tau(run, 'cor', 0)
    k = int(np.argmax(np.abs(cor)))
    t_peak, t = float(run.torque_t[k]), run.torque_t
    tail = float(np.abs(cor[-1])) / _peak(cor) if _peak(cor) else math.inf
    decreasing = bool(np.all(np.diff(np.abs(cor[k:])) <= 1e-12))
    tau2, acc2 = _tau(run, 'total', 1), _tau(run, 'acc', 1)
    acc_reverses = acc2.max() > 0 > acc2.min()
    no_reversal = tau2.min() > 0 or tau2.max() < 0
    return [
        Observation('Fig. 28', 'a Coriolis part appears in tau1, largest (in the negative '
                    'direction) at 1 s, then decreasing with time',
                    f'min COR1 = {_g(cor.min())} N·m at t = {t_peak:.3g} s, max COR1 = '
                    f'{_g(cor.max())}; |COR1| at the end {100 * tail:.2g} % of its peak',
                    'COR1 <= 0 throughout, peak within 0.1 s of t = 1 s (T/2), |COR1| '
                    'non-increasing after it', _verdict(
                        cor.max() <= 1e-12 and abs(t_peak - 1.0) <= 0.1 and decreasing
                        and t[-1] > t_peak)),
        Observation('Fig. 30', 'tau2 does not reverse: gravity outweighs the reversing '
                    'acceleration part', f'ACC2 from {_g(acc2.min())} to {_g(acc2.max())} N·m; '
                    f'tau2 from {_g(tau2.min())} to {_g(tau2.max())} N·m',
                    'ACC2 changes sign, tau2 keeps one sign', _verdict(acc_reverses and
                                                                       no_reversal)),
    ]


def _obs_fig32(runs):
    r28, r32 = runs['fig28'], runs['fig32']
    cor32, cor28 = _tau(r32, 'cor', 0), _tau(r28, 'cor', 0)
    top32, top28 = float(_tau(r32, 'total', 0).max()), float(_tau(r28, 'total', 0).max())
    g32, g28 = _tau(r32, 'total', 1), _tau(r28, 'total', 1)
    rise32, rise28 = float(g32[-1] - g32[0]), float(g28[-1] - g28[0])
    return [
        Observation('Fig. 32 vs 28', 'the Coriolis part acts in the plus direction, so tau1 '
                    'comes out larger by that much',
                    f'COR1 of fig32 in [{_g(cor32.min())}, {_g(cor32.max())}] N·m (fig28: '
                    f'[{_g(cor28.min())}, {_g(cor28.max())}]); largest tau1: fig32 '
                    f'{_g(top32)} N·m, fig28 {_g(top28)} N·m',
                    'COR1 of fig32 >= 0 throughout and its largest (positive) tau1 above '
                    "fig28's",
                    _verdict(cor32.min() >= -1e-12 and cor32.max() > 0 and top32 > top28)),
        Observation('Figs. 34-35 vs 30', 'tau2 shows a rising curve compared with Fig. 30',
                    f'tau2 end - start: fig32 {_g(rise32)} N·m, fig28 {_g(rise28)} N·m',
                    'rises in fig32 (> 0) while it falls in fig28 (< 0)',
                    _verdict(rise32 > 0 > rise28)),
    ]


def _obs_fig36(runs):
    r36 = runs['fig36']
    others = [runs['fig28'], runs['fig32']]
    p36 = [_peak(_tau(r36, 'total', j)) for j in range(2)]
    acc36 = [_peak(_tau(r36, 'acc', j)) for j in range(2)]
    p_o = [max(_peak(_tau(r, 'total', j)) for r in others) for j in range(2)]
    acc_o = [max(_peak(_tau(r, 'acc', j)) for r in others) for j in range(2)]
    return [
        Observation('Figs. 36-38', 'similar behaviour, but the values come out larger (the '
                    'motion takes 1 s instead of 2 s): tau1 and the inertial parts',
                    f'max |tau1| {_g(p36[0])} vs {_g(p_o[0])} N·m (largest of fig28/32); max '
                    f'|ACC1| {_g(acc36[0])} vs {_g(acc_o[0])}; max |ACC2| {_g(acc36[1])} vs '
                    f'{_g(acc_o[1])}', 'fig36 above both fig28 and fig32 in each',
                    _verdict(p36[0] > p_o[0] and acc36[0] > acc_o[0] and acc36[1] > acc_o[1])),
        Observation('Figs. 36-38', 'the values come out larger: tau2 (gravity-dominated)',
                    f'max |tau2| {_g(p36[1])} vs {_g(p_o[1])} N·m (largest of fig28/32)',
                    'fig36 above both fig28 and fig32', _verdict(p36[1] > p_o[1])),
    ]


#: (cases needed, check) in the order of the paper's text.
CHECKS = (
    (('fig05',), _obs_fig05),
    ((), _obs_speed),
    (('fig10',), _obs_fig10),
    (('fig13',), _obs_fig13),
    (('fig10', 'fig13', 'fig16', 'fig19'), _obs_theta2_sweep),
    (('fig22',), _obs_fig22),
    (('fig22', 'fig26'), _obs_fig26),
    (('fig28',), _obs_fig28),
    (('fig28', 'fig32'), _obs_fig32),
    (('fig28', 'fig32', 'fig36'), _obs_fig36),
)

_TORQUE_PARTS = ('acc', 'cent', 'cor', 'grv', 'total')


def check_observations(runs: dict) -> list:
    """
    Check every observation on ``runs`` (case name -> RunData); return the Observations.

    A check whose bags are missing, or lack a torque part, is reported as SKIP with the
    reason.
    """
    results = []
    for needed, check in CHECKS:
        missing = [c for c in needed if c not in runs]
        incomplete = [c for c in needed if c in runs
                      and not all(p in runs[c].torques for p in _TORQUE_PARTS)]
        if missing or incomplete or (not needed and not runs):
            reason = (f'missing bag(s): {", ".join(missing)}' if missing else
                      f'bag(s) without all torque parts: {", ".join(incomplete)}'
                      if incomplete else 'no bags')
            name = check.__name__.replace('_obs_', '')
            results.append(Observation(name, f'(checks of {name})', reason, '-', SKIP))
            continue
        results.extend(check(runs))
    return results
