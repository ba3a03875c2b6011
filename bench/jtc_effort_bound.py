"""
How far JTC's linear effort is from the exact feedforward, for the paper's ten runs.

    .venv-test/bin/python bench/jtc_effort_bound.py [--output bench/JTC_EFFORT_BOUND.md]

Each run is the trajectory trajectory_node publishes on ``whole_trajectory_topic`` (points
k / 100 s with the exact q, qd, qdd of the bang-bang profile), annotated as
trajectory_annotator does (model/trajectory_annotation.py) at each resample period.  Along
JTC's path of the annotated trajectory (model/jtc_interpolation.py's ``sample_jtc``, every
1 ms, independent of the annotator's own 20 samples per segment) the effort JTC commands
(linear between the points) is compared with the exact TOTAL of the paper arm at JTC's
q, qd, qdd: the worst over the whole motion, the worst outside the segments that touch a
bang-bang switch (t = 0, T/2, T, with one input spacing, 10 ms, either side) and the
integral of the error over the motion.
"""

import argparse
import datetime
import os
import platform
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from twolink_dynamics.model.bang_bang_profile import bang_bang_profile  # noqa: E402
from twolink_dynamics.model.dynamics_model import PaperArmModel  # noqa: E402
from twolink_dynamics.model.jtc_interpolation import sample_jtc  # noqa: E402
from twolink_dynamics.model.paper_cases import PAPER_CASES  # noqa: E402
from twolink_dynamics.model.robot_params import RobotParams  # noqa: E402
from twolink_dynamics.model.trajectory_annotation import (  # noqa: E402
    annotate, trajectory_arrays)

PERIODS = (0.1, 0.05, 0.02, 0.01)
INPUT_RATE = 100
DENSE_STEP_NS = 1_000_000
MODEL = PaperArmModel(RobotParams())


def whole_trajectory(case):
    """Return the arrays of trajectory_node's whole_trajectory_topic message for ``case``."""
    count = int(round(case.duration * INPUT_RATE)) + 1
    times_ns = np.arange(count, dtype=np.int64) * (1_000_000_000 // INPUT_RATE)
    motion = bang_bang_profile(times_ns * 1e-9, case.start_positions, case.goal_positions,
                               case.duration)
    return trajectory_arrays(MODEL.joint_names, times_ns, motion.q, motion.qd, motion.qdd,
                             MODEL.joint_names)


def measure(case, period):
    """Return (whole max, between-switch max, integral, annotator bound, ACC step) [N m]."""
    result = annotate(whole_trajectory(case), MODEL, period)
    times = result.times_ns * 1e-9
    dense_ns = np.arange(result.times_ns[0], result.times_ns[-1], DENSE_STEP_NS)
    dense = dense_ns * 1e-9
    path = sample_jtc(times, result.positions, result.velocities, result.accelerations,
                      result.parts['total'], t=dense)
    exact = np.asarray(MODEL.split(path.q, path.qd, path.qdd).total)
    error = np.abs(path.effort - exact)
    segment = np.searchsorted(times, dense, side='right') - 1
    margin = 1.0 / INPUT_RATE
    near = np.zeros(times.size - 1, dtype=bool)
    for switch in (0.0, 0.5 * case.duration, case.duration):
        near |= (times[:-1] <= switch + margin) & (times[1:] >= switch - margin)
    between = error[~near[segment]]
    half = bang_bang_profile([0.5 * case.duration], case.start_positions,
                             case.goal_positions, case.duration)
    step = 2.0 * np.abs(np.asarray(MODEL.split(half.q, half.qd, half.qdd).acc))[0]
    return (error.max(), between.max() if between.size else 0.0,
            (error.sum(axis=0) * DENSE_STEP_NS * 1e-9).max(), result.effort_error.max(),
            step.max())


def table(header, rows):
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(row) + ' |' for row in rows]
    return '\n'.join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--output', default=os.path.join(os.path.dirname(__file__),
                                                         'JTC_EFFORT_BOUND.md'))
    args = parser.parse_args(argv)
    results = {(name, p): measure(case, p) for name, case in PAPER_CASES.items()
               for p in PERIODS}
    names = list(PAPER_CASES)
    periods = [f'{p:g} s' for p in PERIODS]
    between = table(['run', 'T [s]'] + periods + [f'ratio {PERIODS[0]:g} / {PERIODS[-1]:g}'], [
        [n, f'{PAPER_CASES[n].duration:g}']
        + [f'{results[n, p][1]:.2e}' for p in PERIODS]
        + [(f'{results[n, PERIODS[0]][1] / results[n, PERIODS[-1]][1]:.0f}x'
            if results[n, PERIODS[0]][1] > 1e-8 else 'round-off')] for n in names])
    whole = table(['run'] + periods + ['ACC step at T/2'], [
        [n] + [f'{results[n, p][0]:.3g}' for p in PERIODS] + [f'{results[n, PERIODS[0]][4]:.3g}']
        for n in names])
    integral = table(['run'] + periods, [
        [n] + [f'{results[n, p][2]:.2e}' for p in PERIODS] for n in names])
    ratios = [results[k][3] / results[k][0] for k in results if results[k][0] > 1e-9]
    command = 'python bench/jtc_effort_bound.py' + (
        '' if argv is None and len(sys.argv) == 1 else ' ' + ' '.join(sys.argv[1:]))
    text = f"""# JTC's linear effort against the exact feedforward: the paper's ten runs

Written by `{command}` on {datetime.datetime.now().isoformat(timespec='seconds')} \
({platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}).

Input: the trajectory `trajectory_node` publishes on `whole_trajectory_topic` (one point
every {1000 // INPUT_RATE} ms, exact q, qd, qdd of the bang-bang profile), annotated as
`trajectory_annotator` does with `resample_period` = each column (0.01 s is the input's own
points).  Along JTC's path of the annotated trajectory, every {DENSE_STEP_NS // 1_000_000} ms,
the effort JTC commands (linear between the points) is compared with the exact TOTAL of the
paper arm (config/paper_robot.yaml) at JTC's interpolated q, qd, qdd.  Largest value over
both joints, N m.

## Between the switches: second order in the period

Worst |linear effort - exact TOTAL| outside the segments that touch a bang-bang switch
(t = 0, T/2, T; 10 ms either side).  In fig10 and fig16 joint 2 rests at -90 or 0 deg,
where sin q2 cos q2 = 0: joint 1's TOTAL is a constant M11 times a constant acceleration and
joint 2's is a constant gravity torque, so linear effort is exact up to round-off.

{between}

## The whole motion: the step at T/2 does not shrink

Worst |linear effort - exact TOTAL| over the whole motion, and the jump of ACC at T/2
(2 |M(q) qdd|, the exact torque's step when the acceleration flips sign):

{whole}

A torque step cannot be followed by an effort that is linear between points, whatever the
grid: every period above already has T/2 as a point (the grid starts at t = 0 and T/2 is a
multiple of each period), and JTC still needs one segment to turn the acceleration from +a
to -a, because its quintic gives every point one acceleration shared by both of its
segments.  Within that segment JTC's own path swings (its q, qd, qdd are the quintic's, not
the bang-bang's), and the exact torque of that path is what the linear effort misses.  What
the period changes is how long the miss lasts: the integral of the error over the motion
[N m s] shrinks with the period:

{integral}

The same holds at the end: the annotator gives the last point (at rest) acceleration 0 and
the holding torque, so the last segment turns -a into 0.

## The annotator's own number

`trajectory_annotator` logs, and puts on /diagnostics, the worst deviation it finds with
20 samples per segment.  Over all runs and periods it is {min(ratios):.4f} to
{max(ratios):.4f} times the worst error of the 1 ms check of the whole motion above.
"""
    with open(args.output, 'w', encoding='utf-8') as stream:
        stream.write(text)
    print(f'wrote {args.output}')


if __name__ == '__main__':
    main()
