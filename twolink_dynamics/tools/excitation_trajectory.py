"""
Write an excitation trajectory for identifying a URDF arm: a file and a playable bag.

    excitation_trajectory --robot-description ARM.urdf --output excitation.yaml
                          [--bag DIR] [--rate 1000] [--periods 1] [--joints NAME ...]
                          [--center Q ...] [--period 10] [--harmonics 5]
                          [--max-excursion 1.0] [--velocity-fraction 0.5]
                          [--evaluations 300] [--seed 0]

The motion is a finite Fourier series per joint (analysis/excitation.py) within the URDF's
position limits and a fraction of its velocity limits, starting and ending at rest, with
coefficients chosen to minimise the condition number of the base-parameter regressor.
``--output``: the coefficients (YAML).  ``--bag``: the motion sampled at ``--rate`` as
``joint_setpoints`` (JointState, position and velocity) and ``joint_setpoint_trajectory``
(one JointTrajectory point with accelerations), as trajectory_node publishes setpoints, for
``bag_player`` to play into dynamics_node / effort_controller.  Exit 2 on bad input.
"""

import argparse
import sys

import numpy as np
import yaml

from ..analysis.excitation import (check_within, motion_limits, optimise_excitation, sample)
from ..analysis.identification import IdentificationError
from ..analysis.urdf_identification import base_parameter_set
from ..bag.typestore import BagError, message_class
from ..bag.writer import BagWriter, qos_profiles_yaml
from ..interface import NS_PER_S, SETPOINT_TOPIC, SETPOINT_TRAJECTORY_TOPIC
from ..model.urdf_model import RobotDescriptionError, UrdfChainModel


def write_setpoint_bag(path, trajectory, rate, periods):
    """Write the trajectory's samples as joint_setpoints and joint_setpoint_trajectory."""
    t, q, qd, qdd = sample(trajectory, rate, periods)
    state_type, trajectory_type = 'sensor_msgs/msg/JointState', \
        'trajectory_msgs/msg/JointTrajectory'
    JointState, JointTrajectory = message_class(state_type), message_class(trajectory_type)
    Point = message_class('trajectory_msgs/msg/JointTrajectoryPoint')
    Header, Time = message_class('std_msgs/msg/Header'), message_class(
        'builtin_interfaces/msg/Time')
    Duration = message_class('builtin_interfaces/msg/Duration')
    names = list(trajectory.joint_names)
    with BagWriter(path) as writer:
        for topic, msgtype in ((SETPOINT_TOPIC, state_type),
                               (SETPOINT_TRAJECTORY_TOPIC, trajectory_type)):
            writer.add_topic(topic, msgtype, qos_profiles_yaml())
        for k in range(len(t)):
            stamp_ns = int(round(t[k] * NS_PER_S))
            header = Header(stamp=Time(sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S),
                            frame_id='')
            writer.write_message(SETPOINT_TOPIC, stamp_ns, JointState(
                header=header, name=names, position=q[k], velocity=qd[k],
                effort=np.zeros(0)))
            writer.write_message(SETPOINT_TRAJECTORY_TOPIC, stamp_ns, JointTrajectory(
                header=header, joint_names=names, points=[Point(
                    positions=q[k], velocities=qd[k], accelerations=qdd[k],
                    effort=np.zeros(0), time_from_start=Duration(sec=0, nanosec=0))]))
    return len(t)


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='excitation_trajectory', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--robot-description', metavar='URDF', required=True)
    parser.add_argument('--output', metavar='FILE.yaml', required=True)
    parser.add_argument('--bag', default=None, help='also write the setpoints as a bag')
    parser.add_argument('--rate', type=float, default=1000.0, help='bag sample rate [Hz]')
    parser.add_argument('--periods', type=float, default=1.0, help='periods in the bag')
    parser.add_argument('--joints', nargs='+', default=None, metavar='NAME')
    parser.add_argument('--center', type=float, nargs='+', default=None, metavar='Q',
                        help='centre of the motion per joint [rad] (default: middle of '
                        'the limits, 0 without limits)')
    parser.add_argument('--period', type=float, default=10.0, help='[s]')
    parser.add_argument('--harmonics', type=int, default=5)
    parser.add_argument('--max-excursion', type=float, default=1.0,
                        help='largest distance from the centre [rad]')
    parser.add_argument('--velocity-fraction', type=float, default=0.5,
                        help='fraction of the URDF velocity limits the motion may reach')
    parser.add_argument('--evaluations', type=int, default=300,
                        help='budget of the optimiser (condition number evaluations)')
    parser.add_argument('--seed', type=int, default=0)
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if not (args.period > 0.0 and args.rate > 0.0 and args.periods > 0.0
                and 0.0 < args.velocity_fraction <= 1.0 and args.max_excursion > 0.0):
            raise ValueError('--period, --rate, --periods and --max-excursion must be > 0 and '
                             '--velocity-fraction in (0, 1]')
        model = UrdfChainModel.from_urdf_file(args.robot_description, args.joints)
        limits = motion_limits(model, args.center, args.max_excursion, args.velocity_fraction)
        base = base_parameter_set(model)
        found = optimise_excitation(model, base, args.period, args.harmonics, limits,
                                    evaluations=args.evaluations, seed=args.seed)
        problems = check_within(found.trajectory, model)
        if problems:
            raise ValueError('; '.join(problems))
        with open(args.output, 'w', encoding='utf-8') as stream:
            stream.write(f'# Excitation of {args.robot_description}: finite Fourier series '
                         '(analysis/excitation.py);\n# condition number of the column-scaled '
                         f'regressor {found.condition_number:.4g}\n')
            yaml.safe_dump(found.trajectory.as_dict(), stream, sort_keys=False)
        count = write_setpoint_bag(args.bag, found.trajectory, args.rate, args.periods) \
            if args.bag else 0
    except (RobotDescriptionError, IdentificationError, BagError, ValueError,
            OSError) as exc:
        print(f'excitation_trajectory: {exc}', file=sys.stderr)
        return 2
    print(f'{len(base.names)} base parameters + {2 * model.n} friction terms; condition '
          f'number of the column-scaled regressor {found.initial_condition_number:.4g} (best '
          f'random start) -> {found.condition_number:.4g} (optimised)')
    print(f'wrote {args.output}')
    if args.bag:
        print(f'wrote {args.bag}: {count} setpoints at {args.rate:g} Hz on {SETPOINT_TOPIC} '
              f'and {SETPOINT_TRAJECTORY_TOPIC}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
