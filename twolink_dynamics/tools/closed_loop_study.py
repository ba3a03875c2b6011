"""
Open-loop and closed-loop studies of the feedforward on the simulated (MuJoCo) arm.

Offline, without ROS, with the controller code of the effort_controller node
(:mod:`twolink_dynamics.sim.closed_loop`):

- open loop: the feedforward alone (kp = kd = 0) on the exact model without friction;
- closed loop: PD with feedforward against PD alone, on an arm with viscous and Coulomb
  friction and an extra payload (20 % of m2 at the tip by default) the model does not know.

``--robot-description URDF`` runs the closed loop on any serial arm from its URDF instead: a
bang-bang motion of every joint, the feedforward of :class:`UrdfChainModel` of that URDF,
and the simulated arm (MuJoCo, from the same URDF) with friction and a payload the model does
not know; ``--write-table FILE`` writes the table with the command that made it.

``--ros CASE`` (or ``--ros motion`` with ``--robot-description``, the bang-bang motion or
with ``--excitation FILE`` an excitation of excitation_trajectory) runs through the real ROS
graph instead (trajectory_node, dynamics_node, effort_controller and sim_arm as processes
with use_sim_time, :mod:`twolink_dynamics.tools.closed_loop_ros`) and records /joint_states
and the other topics to a bag.
"""

import argparse
import os
import shlex
import sys
import time

from ..config_paths import example_robot_data_dir, robot_file
from ..model.fourier_trajectory import load_fourier_trajectory, PlayedExcitation
from ..model.paper_cases import PAPER_CASES
from ..model.robot_params import load_robot_params, RobotParamsError
from ..model.urdf_model import RobotDescriptionError, UrdfChainModel
from ..sim.closed_loop import (closed_loop_table, DEFAULT_BANDWIDTH, DEFAULT_COULOMB,
                               DEFAULT_DURATION, DEFAULT_KD, DEFAULT_KP,
                               DEFAULT_PAYLOAD_FRACTION, DEFAULT_URDF_PAYLOAD,
                               DEFAULT_VISCOUS, feedforward_table, open_loop_table, per_joint,
                               reduction_summary, study_options, urdf_conditions, urdf_study,
                               urdf_table)


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='closed_loop_study', description='Open-loop and closed-loop studies of the '
        'feedforward on the MuJoCo arm (offline), or one run through the ROS graph (--ros).')
    parser.add_argument('cases', nargs='*', metavar='CASE',
                        help=f'paper cases (default: all of {", ".join(PAPER_CASES)})')
    parser.add_argument('--robot', default=None,
                        help='robot parameter file (default: config/paper_robot.yaml)')
    parser.add_argument('--robot-description', metavar='URDF', default=None,
                        help='URDF of the arm: run its closed loop instead of the paper cases')
    parser.add_argument('--joints', nargs='+', default=None, metavar='NAME',
                        help="URDF: the joints to move (default: the URDF's movable joints)")
    parser.add_argument('--start', type=float, nargs='+', default=None, metavar='Q',
                        help='URDF: start position per joint [rad] (default 0)')
    parser.add_argument('--goal', type=float, nargs='+', default=None, metavar='Q',
                        help='URDF: goal position per joint [rad] (default start + 0.5)')
    parser.add_argument('--duration', type=float, default=DEFAULT_DURATION,
                        help=f'URDF: duration of the motion [s] (default {DEFAULT_DURATION:g})')
    parser.add_argument('--kp', type=float, nargs='+', default=None, metavar='KP',
                        help=f'one value or one per joint [N m/rad] (paper: {DEFAULT_KP}; '
                        'URDF: see --bandwidth)')
    parser.add_argument('--kd', type=float, nargs='+', default=None, metavar='KD',
                        help=f'one value or one per joint [N m s/rad] (paper: {DEFAULT_KD})')
    parser.add_argument('--bandwidth', type=float, default=DEFAULT_BANDWIDTH,
                        help='URDF without --kp/--kd: kp = M_ii w^2, kd = 2 M_ii w at the '
                        f'start [rad/s] (default {DEFAULT_BANDWIDTH:g})')
    parser.add_argument('--viscous', type=float, nargs='+', default=DEFAULT_VISCOUS[:1],
                        metavar='FV', help='viscous friction, one value or one per joint '
                        f'[N m s/rad] (default {DEFAULT_VISCOUS[0]:g})')
    parser.add_argument('--coulomb', type=float, nargs='+', default=DEFAULT_COULOMB[:1],
                        metavar='FC', help='Coulomb friction, one value or one per joint '
                        f'[N m] (default {DEFAULT_COULOMB[0]:g})')
    parser.add_argument('--payload-fraction', type=float, default=DEFAULT_PAYLOAD_FRACTION,
                        help='paper: unknown tip payload as a fraction of m2')
    parser.add_argument('--payload-mass', type=float, default=DEFAULT_URDF_PAYLOAD,
                        help=f'URDF: unknown payload [kg] (default {DEFAULT_URDF_PAYLOAD:g})')
    parser.add_argument('--payload-link', default='',
                        help='URDF: link carrying it (default: the child link of the last '
                        'joint)')
    parser.add_argument('--payload-offset', type=float, nargs=3, default=(),
                        metavar=('X', 'Y', 'Z'), help="URDF: its position in the link's "
                        'frame [m] (default 0)')
    parser.add_argument('--write-table', metavar='FILE', default=None,
                        help='also write the tables as Markdown, with this command on top')
    parser.add_argument('--ros', metavar='CASE', default=None,
                        help="run CASE (URDF: 'motion') through the ROS graph and record a bag "
                        'instead')
    parser.add_argument('--feedforward-description', metavar='URDF', default=None,
                        help='URDF, offline: also run PD + the feedforward of this URDF (e.g. '
                        'an identified one) on the same arm and compare it with the own')
    parser.add_argument('--excitation', metavar='FILE', default=None,
                        help='URDF with --ros motion: play this excitation (the YAML of '
                        'excitation_trajectory) instead of the bang-bang motion')
    parser.add_argument('--excitation-periods', type=int, default=1, metavar='N',
                        help='with --excitation: periods to play (default 1)')
    parser.add_argument('--pd-only', action='store_true',
                        help='with --ros: run the controller without feedforward')
    parser.add_argument('--output', default=None, help='with --ros: bag directory '
                        '(default: runs/<date-time>/sim_<case>)')
    parser.add_argument('--domain-id', type=int, default=None)
    args = parser.parse_args(argv)
    if args.robot_description:
        if args.cases or args.robot:
            parser.error('--robot-description runs one motion of the URDF arm: give no paper '
                         'case and no --robot')
        if args.ros not in (None, 'motion'):
            parser.error("with --robot-description, --ros takes 'motion'")
        if args.excitation and (args.ros != 'motion' or args.start or args.goal):
            parser.error('--excitation is played through the ROS graph (--ros motion) and '
                         'starts where the excitation does: give no --start or --goal')
        if args.excitation_periods < 1:
            parser.error(f'--excitation-periods must be >= 1, got {args.excitation_periods}')
        if args.feedforward_description and args.ros:
            parser.error('--feedforward-description compares offline: give no --ros')
    elif args.excitation or args.feedforward_description:
        parser.error('--excitation and --feedforward-description need --robot-description URDF')
    else:
        for case in args.cases + ([args.ros] if args.ros else []):
            if case not in PAPER_CASES:
                parser.error(f'unknown case {case!r}; known: {", ".join(PAPER_CASES)}')
    return args


def command_text(argv) -> str:
    """Return the command line of ``argv``, example-robot-data's folder as $ROBOTS."""
    robots = example_robot_data_dir()
    words, uses_robots = [], False
    for word in argv:
        if robots and os.path.abspath(word).startswith(robots + os.sep):
            words.append('"$ROBOTS/' + os.path.relpath(os.path.abspath(word), robots) + '"')
            uses_robots = True
        else:
            words.append(shlex.quote(word))
    lines = []
    if uses_robots:
        lines += ['pip install example-robot-data   # the URDFs, no Python code',
                  'ROBOTS=$(python -c "import importlib.metadata as m; print(m.distribution('
                  "'example-robot-data').locate_file('cmeel.prefix/share/example-robot-data/"
                  "robots'))\")"]
    lines.append(' '.join(['python -m twolink_dynamics.tools.closed_loop_study'] + words))
    return '\n'.join(lines)


def write_table(path, argv, sections):
    """Write ``sections`` (Markdown text) to ``path`` with the command that made them on top."""
    text = ('<!-- Written by closed_loop_study --write-table; do not edit, run again. -->\n'
            '# Closed loop on the simulated arm\n\nMade with:\n\n```bash\n'
            f'{command_text(argv)}\n```\n\n' + '\n\n'.join(sections) + '\n')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(text)


def _ros_main(args, arm):
    bag = args.output or os.path.join('runs', time.strftime('%Y%m%d-%H%M%S'),
                                      f'sim_{arm.name}')
    os.makedirs(os.path.dirname(bag) or '.', exist_ok=True)
    from ..ros.processes import Interrupted, stop_on_signals
    from .closed_loop_ros import ros_run
    with stop_on_signals():
        try:
            ros_run(arm, bag, args.domain_id, use_feedforward=not args.pd_only)
        except RuntimeError as exc:
            print(f'closed_loop_study: {exc}', file=sys.stderr)
            return 1
        except Interrupted as exc:
            print(f'closed_loop_study: interrupted by {exc.name}; every node was stopped '
                  f'(bag {bag} is cut short)', file=sys.stderr)
            return exc.exit_code
    print(f'{arm.name}: recorded the simulated run to {bag}')
    return 0


def urdf_main(args, argv):
    """Run the closed loop of the URDF arm (offline table or --ros)."""
    gains_note = ''
    excitation = None
    joints, start, goal = args.joints, args.start, args.goal
    try:
        if args.excitation:
            excitation = PlayedExcitation(load_fourier_trajectory(args.excitation),
                                          args.excitation_periods)
            moved = list(excitation.trajectory.joint_names)
            joints = joints or moved
            if moved != list(joints):
                raise ValueError(f'the excitation {args.excitation!r} moves {moved}, not '
                                 f'--joints {list(joints)}')
            start, goal = excitation.start, excitation.goal
        study = urdf_study(args.robot_description, joints, start, goal,
                           args.duration, args.kp, args.kd, args.viscous, args.coulomb,
                           args.payload_mass, args.payload_link, args.payload_offset,
                           bandwidth=args.bandwidth)
        if args.kp is None or args.kd is None:
            gains_note = (f' (kp = M_ii w^2, kd = 2 M_ii w at the start, w = '
                          f'{args.bandwidth:g} rad/s)')
    except (RobotDescriptionError, ValueError, OSError) as exc:
        print(f'closed_loop_study: {exc}', file=sys.stderr)
        return 2
    if args.ros:
        from .closed_loop_ros import urdf_graph_arm
        return _ros_main(args, urdf_graph_arm(study, args.excitation, excitation))
    conditions = urdf_conditions(study, gains_note)
    print(f'Closed loop, PD + feedforward against PD alone. {conditions}\n')
    lines, _ = urdf_table(study)
    print('\n'.join(lines))
    sections = [f'## {study.model.robot_name}: PD + feedforward against PD alone', conditions,
                '\n'.join(lines)]
    if args.feedforward_description:
        label = os.path.basename(args.feedforward_description)
        try:
            other = UrdfChainModel.from_urdf_file(args.feedforward_description,
                                                  list(study.model.joint_names))
            compared, _ = feedforward_table(study, other, label)
        except (RobotDescriptionError, ValueError, OSError) as exc:
            print(f'closed_loop_study: {exc}', file=sys.stderr)
            return 2
        title = f'The feedforward of {label} against that of {study.model.robot_name}'
        print(f'\n{title}, on the same arm, motion and gains\n')
        print('\n'.join(compared))
        sections += [f'## {title}', '\n'.join(compared)]
    if args.write_table:
        write_table(args.write_table, argv, sections)
    return 0


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse_args(argv)
    if args.robot_description:
        return urdf_main(args, argv)
    robot_path = args.robot or robot_file()
    try:
        params = load_robot_params(robot_path)
        kp = per_joint('kp', args.kp or DEFAULT_KP, 2, 0.0)
        kd = per_joint('kd', args.kd or DEFAULT_KD, 2, 0.0)
        viscous = per_joint('viscous', args.viscous, 2, 0.0)
        coulomb = per_joint('coulomb', args.coulomb, 2, 0.0)
    except (RobotParamsError, ValueError) as exc:
        print(f'closed_loop_study: {exc}', file=sys.stderr)
        return 2
    if args.ros:
        from .closed_loop_ros import paper_graph_arm
        return _ros_main(args, paper_graph_arm(args.ros, robot_path, params, kp, kd))
    cases = args.cases or list(PAPER_CASES)
    print(f'robot {robot_path}: {params}\n')
    open_title = 'Open loop: feedforward alone, exact model, no friction (MuJoCo RK4, 1 ms)'
    print(open_title + '\n')
    open_lines, _ = open_loop_table(params, cases)
    print('\n'.join(open_lines), flush=True)
    options = study_options(params, viscous, coulomb, args.payload_fraction)
    closed_title = (f'Closed loop: kp = {list(kp)} N m/rad, kd = {list(kd)} N m s/rad; arm '
                    f'with viscous friction {list(viscous)} N m s/rad, Coulomb friction '
                    f'{list(coulomb)} N m and an unknown tip payload of '
                    f'{options.extra_payload_mass:g} kg')
    print(f'\n{closed_title}\n')
    lines, results = closed_loop_table(params, cases, options, kp, kd)
    print('\n'.join(lines))
    summary = reduction_summary(results, cases)
    print('\n' + summary)
    if args.write_table:
        write_table(args.write_table, argv, [
            f'## {open_title}', '\n'.join(open_lines), f'## {closed_title}', '\n'.join(lines),
            summary])
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
