"""
Compare a measured recording with the model, and identify the model's parameters from it.

    compare_measured BAG --robot ROBOT.yaml [--topic /joint_states] [--joints j1 j2]
                     [--window 21] [--polyorder 3] [--differentiator savgol|backward]
                     [--plots DIR] [--identify OUT.yaml] [--no-friction]

Exit 0 on success, 2 for a bag or file that cannot be used (one line, no traceback).
"""

import argparse
import os
import sys

from ..analysis.identification import (base_parameters, DESCRIPTIONS, fit,
                                       IdentificationError, identified_robot)
from ..analysis.measured import (accelerations, DIFFERENTIATORS, load_joint_states,
                                 model_residuals)
from ..bag.typestore import BagError
from ..config_paths import robot_file
from ..model.robot_params import dump_robot_params, load_robot_params, RobotParamsError
from ..model.torque_split import PART_LABELS, PARTS


def format_residuals(joints, res):
    lines = ['| joint | RMS residual [N m] | max abs residual [N m] | dominant part |',
             '|---|---|---|---|']
    for j, name in enumerate(joints):
        lines.append(f'| {name} | {res.rms[j]:.6g} | {res.max_abs[j]:.6g} | '
                     f'{PART_LABELS[res.dominant[j]]} |')
    return '\n'.join(lines)


def format_fit(result, nominal_base=None):
    lines = [f'Least squares over {result.samples} samples; condition number of the '
             f'(column-scaled) regressor: {result.condition_number:.3g}', '',
             '| parameter | estimate | std error | nominal | meaning |', '|---|---|---|---|---|']
    for name in result.names:
        nominal = '' if nominal_base is None or name not in nominal_base \
            else f'{nominal_base[name]:.6g}'
        lines.append(f'| {name} | {result.estimates[name]:.6g} | '
                     f'{result.std_errors[name]:.2g} | {nominal} | {DESCRIPTIONS[name]} |')
    for name in result.not_excited:
        lines.append(f'| {name} | not excited | | | {DESCRIPTIONS[name]}: the recording does '
                     'not move what this parameter acts on, so no value is reported |')
    lines.append('')
    lines.append('RMS residual per joint before (nominal model) / after the fit [N m]: '
                 + ', '.join(f'{b:.4g} / {a:.4g}' for b, a in
                             zip(result.rms_residual_before, result.rms_residual_after)))
    return '\n'.join(lines)


def plot_residuals(data, res, joints, title, folder):
    """Write measured vs model (TOTAL and parts) and the residual per joint as PNGs."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt
    os.makedirs(folder, exist_ok=True)
    t = (data.stamps_ns - data.stamps_ns[0]) * 1e-9
    paths = []
    for j, name in enumerate(joints):
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), dpi=80, sharex=True)
        top.plot(t, data.effort[:, j], 'k', lw=1.5, label='measured')
        for part in PARTS:
            top.plot(t, getattr(res.split, part)[:, j], lw=1, label=PART_LABELS[part])
        top.set_ylabel(f'tau{j + 1} [N m]')
        top.legend(loc='best', fontsize=8)
        top.set_title(f'{title}: {name}')
        bottom.plot(t, res.residual[:, j], 'r', lw=1, label='measured - TOTAL')
        bottom.set_ylabel('residual [N m]')
        bottom.set_xlabel('t [s]')
        bottom.legend(loc='best', fontsize=8)
        path = os.path.join(folder, f'measured_tau{j + 1}_vs_t.png')
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths


def main(argv=None):
    parser = argparse.ArgumentParser(prog='compare_measured', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag')
    parser.add_argument('--robot', default=None, help='robot file (default: paper robot)')
    parser.add_argument('--topic', default='/joint_states')
    parser.add_argument('--joints', nargs=2, default=['joint1', 'joint2'])
    parser.add_argument('--differentiator', choices=DIFFERENTIATORS, default='savgol')
    parser.add_argument('--window', type=int, default=41,
                        help='Savitzky-Golay window [samples] (41: 40 ms at 1 kHz)')
    parser.add_argument('--polyorder', type=int, default=3)
    parser.add_argument('--plots', default=None, help='folder for the plots')
    parser.add_argument('--identify', default=None, metavar='OUT.yaml',
                        help='fit the base parameters and write a robot file')
    parser.add_argument('--min-speed', type=float, default=0.05,
                        help='with friction, leave out samples of a joint slower than this '
                        '[rad/s] (velocity reversals)')
    parser.add_argument('--no-friction', action='store_true',
                        help='fit without viscous/Coulomb friction terms')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    robot_path = args.robot or robot_file()
    try:
        robot = load_robot_params(robot_path)
        data = load_joint_states(args.bag, args.topic, args.joints)
        qd, qdd = accelerations(data, args.differentiator, args.window, args.polyorder)
    except (BagError, RobotParamsError, ValueError) as exc:
        print(f'compare_measured: {exc}', file=sys.stderr)
        return 2
    res = model_residuals(robot, data, qd, qdd)
    print(f'{args.bag} ({len(data.q)} samples of {args.topic}) against {robot_path}, '
          f'accelerations by {args.differentiator}'
          + (f' (window {args.window}, order {args.polyorder})'
             if args.differentiator == 'savgol' else ''))
    print(format_residuals(args.joints, res))
    if args.plots:
        for path in plot_residuals(data, res, args.joints, os.path.basename(args.bag),
                                   args.plots):
            print(f'wrote {path}')
    if args.identify:
        try:
            result = fit(data.q, qd, qdd, data.effort, friction=not args.no_friction,
                         prior=robot, min_speed=args.min_speed)
        except IdentificationError as exc:
            print(f'compare_measured: {exc}', file=sys.stderr)
            return 2
        print()
        print(format_fit(result, base_parameters(robot)))
        identified = identified_robot(robot, result)
        friction = ', '.join(f'{n} = {result.estimates[n]:.6g}'
                             for n in ('fv1', 'fv2', 'fc1', 'fc2') if n in result.estimates)
        dump_robot_params(identified, args.identify, comment=(
            f'Identified from {args.bag} ({len(data.q)} samples) by compare_measured.\n'
            f'Base parameters: ' + ', '.join(f'{k} = {v:.6g}' for k, v in
                                             result.estimates.items()) + '\n'
            f'Friction (not part of the dynamics model): {friction or "not fitted"}\n'
            f'Not excited (left at nominal): {", ".join(result.not_excited) or "none"}'))
        print(f'wrote {args.identify}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
