"""
Compare a measured recording with the model, and identify the model's parameters from it.

    compare_measured BAG [--robot ROBOT.yaml | --robot-description ARM.urdf]
                     [--topic /joint_states] [--joints NAME ...]
                     [--window 41] [--polyorder 3] [--differentiator savgol|backward]
                     [--plots DIR] [--identify OUT.yaml|OUT.urdf] [--no-friction]
                     [--report FILE.md]

The paper's arm (``--robot``) is fitted in its closed-form base parameters I1, A, B; a URDF
arm (``--robot-description``) in numerically chosen base parameters, and ``--identify``
writes a URDF with the identified inertials and friction.  Exit 0 on success, 2 for a bag
or file that cannot be used (one line, no traceback).
"""

import argparse
import os
import shlex
import sys

import numpy as np

from ..analysis.identification import (base_parameters, DESCRIPTIONS, fit,
                                       IdentificationError, identified_robot)
from ..analysis.measured import (accelerations, DIFFERENTIATORS, load_joint_states,
                                 model_residuals, sampling_note)
from ..analysis.urdf_identification import (base_parameter_set, fit_urdf, identified_urdf,
                                            predicted_torques)
from ..bag.typestore import BagError
from ..config_paths import robot_file
from ..model.robot_params import dump_robot_params, load_robot_params, RobotParamsError
from ..model.torque_split import PART_LABELS, PARTS
from ..model.urdf_audit import audit_urdf
from ..model.urdf_model import RobotDescriptionError, UrdfChainModel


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


def format_urdf_fit(result):
    """Return the URDF fit as Markdown: base parameters with their combinations, friction."""
    base = result.base
    lines = [f'Least squares over {result.samples} samples; {len(base.names)} base '
             f'parameters of {len(base.parameter_names)} standard ones (QR with column '
             'pivoting); condition number of the (column-scaled) regressor: '
             f'{result.condition_number:.3g}', '',
             '| parameter | estimate | std error | nominal | base parameter (combination) |',
             '|---|---|---|---|---|']
    for k, name in enumerate(base.names):
        combination = base.combination_text(k)
        if name in result.estimates:
            lines.append(f'| {name} | {result.estimates[name]:.6g} | '
                         f'{result.std_errors[name]:.2g} | {result.nominal[name]:.6g} | '
                         f'{combination} |')
        else:
            lines.append(f'| {name} | not excited | | {result.nominal[name]:.6g} | '
                         f'{combination}: the recording does not move it; nominal kept |')
    for name in result.names[len([n for n in base.names if n in result.estimates]):]:
        lines.append(f'| {name} | {result.estimates[name]:.6g} | '
                     f'{result.std_errors[name]:.2g} | | '
                     + ('viscous friction [N m s/rad]' if name.startswith('fv_')
                        else 'Coulomb friction [N m]') + ' |')
    for name in result.not_excited:
        if name not in base.names:
            lines.append(f'| {name} | not excited | | | the joint does not move; 0 kept |')
    lines.append('')
    if base.unidentifiable:
        lines.append('No effect on any torque (not identifiable, nominal kept): '
                     + ', '.join(base.unidentifiable))
        lines.append('')
    lines.append('RMS residual per joint before (nominal model, no friction) / after the fit '
                 '[N m]: ' + ', '.join(f'{j} {b:.4g} / {a:.4g}' for j, b, a in zip(
                     result.joint_names, result.rms_residual_before,
                     result.rms_residual_after)))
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
        top.set_ylabel(f'{name} [N m]')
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


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='compare_measured', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag')
    robot = parser.add_mutually_exclusive_group()
    robot.add_argument('--robot', default=None, help='robot file (default: paper robot)')
    robot.add_argument('--robot-description', metavar='URDF', default=None,
                       help='URDF of the arm (instead of the paper robot)')
    parser.add_argument('--topic', default='/joint_states')
    parser.add_argument('--joints', nargs='+', default=None, metavar='NAME',
                        help='joints to compute (default: joint1 joint2; URDF: its movable '
                        'joints); other joints in the messages are ignored')
    parser.add_argument('--differentiator', choices=DIFFERENTIATORS, default='savgol')
    parser.add_argument('--window', type=int, default=41,
                        help='Savitzky-Golay window [samples] (41: 40 ms at 1 kHz)')
    parser.add_argument('--polyorder', type=int, default=3)
    parser.add_argument('--plots', default=None, help='folder for the plots')
    parser.add_argument('--identify', default=None, metavar='OUT',
                        help='fit the base parameters and write a robot file (URDF: a URDF '
                        'with the identified inertials and friction)')
    parser.add_argument('--min-speed', type=float, default=0.05,
                        help='with friction, leave out samples of a joint slower than this '
                        '[rad/s] (velocity reversals)')
    parser.add_argument('--no-friction', action='store_true',
                        help='fit without viscous/Coulomb friction terms')
    parser.add_argument('--report', default=None, metavar='FILE.md',
                        help='also write what is printed as Markdown, the command on top')
    return parser.parse_args(argv)


def identify_urdf(args, model, text, data, qd, qdd):
    """Fit the URDF arm and write the identified URDF; return the printed lines."""
    base = base_parameter_set(model)
    result = fit_urdf(model, base, data.q, qd, qdd, data.effort,
                      friction=not args.no_friction, min_speed=args.min_speed)
    lines = ['', format_urdf_fit(result)]
    written = identified_urdf(text, model, result, comment=(
        f'Identified by compare_measured from {args.bag} ({result.samples} samples): '
        f'{len(result.names)} parameters, condition number {result.condition_number:.3g}'))
    check = UrdfChainModel.from_urdf_string(written, model.joint_names,
                                            dict(model.locked_joints) or None, model.gravity)
    difference = np.max(np.abs(check.split(data.q, qd, qdd).total - predicted_torques(
        model, result, data.q, qd, qdd, friction=False)))
    with open(args.identify, 'w', encoding='utf-8') as stream:
        stream.write(written)
    lines += ['', f'wrote {args.identify}: its rigid-body torques equal the identified '
              f"model's to {difference:.2g} N m on this recording; friction in the joints' "
              '<dynamics damping friction>']
    audit = audit_urdf(written)
    if not audit.ok:
        lines.append('the identified inertials are not physically consistent ('
                     + '; '.join(audit.findings) + '): dynamics_node needs '
                     'allow_nonphysical_inertia:=true for it')
    return lines


def identify_paper(args, robot, data, qd, qdd):
    """Fit the paper arm's I1, A, B (and friction) and write the robot file."""
    result = fit(data.q, qd, qdd, data.effort, friction=not args.no_friction,
                 prior=robot, min_speed=args.min_speed)
    identified = identified_robot(robot, result)
    friction = ', '.join(f'{n} = {result.estimates[n]:.6g}'
                         for n in ('fv1', 'fv2', 'fc1', 'fc2') if n in result.estimates)
    dump_robot_params(identified, args.identify, comment=(
        f'Identified from {args.bag} ({len(data.q)} samples) by compare_measured.\n'
        f'Base parameters: ' + ', '.join(f'{k} = {v:.6g}' for k, v in
                                         result.estimates.items()) + '\n'
        f'Friction (not part of the dynamics model): {friction or "not fitted"}\n'
        f'Not excited (left at nominal): {", ".join(result.not_excited) or "none"}'))
    return ['', format_fit(result, base_parameters(robot)), f'wrote {args.identify}']


def load_robot(args):
    """Return (model or RobotParams, URDF text or None, what it is, joint names)."""
    if args.robot_description:
        model = UrdfChainModel.from_urdf_file(args.robot_description, args.joints)
        with open(args.robot_description, 'r', encoding='utf-8') as stream:
            text = stream.read()
        return model, text, args.robot_description, list(model.joint_names)
    path = args.robot or robot_file()
    joints = args.joints or ['joint1', 'joint2']
    if len(joints) != 2:
        raise ValueError(f'the paper arm has 2 joints, --joints names {len(joints)}')
    return load_robot_params(path), None, path, joints


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse_args(argv)
    try:
        robot, text, robot_path, joints = load_robot(args)
        data = load_joint_states(args.bag, args.topic, joints)
        qd, qdd = accelerations(data, args.differentiator, args.window, args.polyorder)
    except (BagError, RobotParamsError, RobotDescriptionError, ValueError, OSError) as exc:
        print(f'compare_measured: {exc}', file=sys.stderr)
        return 2
    res = model_residuals(robot, data, qd, qdd)
    lines = [f'{args.bag} ({len(data.q)} samples of {args.topic}) against {robot_path}, '
             f'accelerations by {args.differentiator}'
             + (f' (window {args.window}, order {args.polyorder})'
                if args.differentiator == 'savgol' else ''),
             f'Sampling: {sampling_note(data.stamps_ns)}']
    lines += [f'Recording: {note}' for note in data.notes]
    lines += ['', format_residuals(joints, res)]
    if args.plots:
        lines += [f'wrote {path}' for path in plot_residuals(
            data, res, joints, os.path.basename(args.bag), args.plots)]
    if args.identify:
        try:
            lines += (identify_urdf(args, robot, text, data, qd, qdd) if text is not None
                      else identify_paper(args, robot, data, qd, qdd))
        except (IdentificationError, RobotDescriptionError, OSError) as exc:
            print('\n'.join(lines))
            print(f'compare_measured: {exc}', file=sys.stderr)
            return 2
    print('\n'.join(lines))
    if args.report:
        command = 'python -m twolink_dynamics.tools.compare_measured ' + shlex.join(argv)
        try:
            with open(args.report, 'w', encoding='utf-8') as stream:
                stream.write('# Identification results\n\nMade by\n\n```bash\n'
                             f'{command}\n```\n\n' + '\n'.join(lines) + '\n')
        except OSError as exc:
            print(f'compare_measured: cannot write {args.report}: {exc}', file=sys.stderr)
            return 2
        print(f'wrote {args.report}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
