"""
Command line tools for the package's rosbag2 bags (no ROS needed).

``bag_tools info BAG`` describes a bag (and says ``bag is PARTIAL: <why>`` for a recording that
was cut short), ``bag_tools repair BAG`` makes an interrupted
recording readable again, and ``bag_tools compare BAG_A BAG_B [--topics T ...]
[--tolerance X] [--align auto|stamp|relative] [--allow-unmatched] [--allow-different-robots]``
compares the joint data of two bags, of any number of joints (paired by joint name).

``compare`` first reads which robot each bag was computed for (``custom_data``, see
``twolink_dynamics/plots/robot_identity.py``: a URDF's sha256, or the paper arm's parameters
for a bag without one, as the reference bags) and refuses bags of two different robots with
one line naming both, unless ``--allow-different-robots``; a bag that names no robot is
compared with any.  Exit status: 0 success / within tolerance, 1 tolerance exceeded, 2 usage
or bag error, or different robots (one line on stderr, no traceback).
"""

import argparse
import sys

from twolink_dynamics.analysis.bag_comparison import (
    ALIGNMENTS, compare_bags, DEFAULT_TOLERANCE, exceeds, format_comparison,
)
from twolink_dynamics.bag import BagError, BagReader, repair_bag
from twolink_dynamics.bag.completeness import completeness, partial_line
from twolink_dynamics.plots.robot_identity import bag_robot, different_robots_line, same_robot

PROG = 'bag_tools'


def _format_info(bag):
    """Return the text of ``bag_tools info``: like ``ros2 bag info`` plus the custom data."""
    lines = [
        f'bag:          {bag.path}',
        f'storage:      {bag.storage} (metadata version {bag.version})',
        f'duration:     {bag.duration_ns * 1e-9:.6f} s',
        f'start:        {bag.start_ns} ns',
        f'end:          {bag.end_ns} ns',
        f'messages:     {bag.message_count}',
    ]
    complete, reason = completeness(bag.custom_data)
    if complete == 'false':
        lines.append(partial_line(bag.custom_data))
    elif complete == 'true':
        lines.append('complete:     yes (the recorder got every sample of the run)')
    elif complete is not None:
        lines.append(f'complete:     {complete}' + (f' ({reason})' if reason else ''))
    lines.append('topics:')
    width = max((len(name) for name in bag.topics), default=0)
    for topic in bag.topics.values():
        qos_text = ', '.join(
            f'{q.get("reliability", "?")}/{q.get("durability", "?")}/'
            f'{q.get("history", "?")}({q.get("depth", "?")})'
            for q in topic.offered_qos_profiles or [{}])
        lines.append(f'  {topic.name.ljust(width)}  {topic.message_count:>8}  '
                     f'{topic.msgtype}  [{qos_text}]')
    lines.append('custom_data:' + ('' if bag.custom_data else ' none'))
    for key, value in sorted(bag.custom_data.items()):
        lines.append(f'  {key}: {value}')
    return '\n'.join(lines)


def _parser():
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    info = sub.add_parser('info', help='describe a bag')
    info.add_argument('bag', metavar='BAG')
    repair = sub.add_parser('repair', help='rebuild index and metadata of an interrupted bag')
    repair.add_argument('bag', metavar='BAG')
    compare = sub.add_parser('compare', help='compare the joint data of two bags')
    compare.add_argument('bag_a', metavar='BAG_A')
    compare.add_argument('bag_b', metavar='BAG_B')
    compare.add_argument('--topics', nargs='+', metavar='TOPIC',
                         help='topics to compare (default: all comparable ones in both)')
    compare.add_argument('--tolerance', type=float, default=DEFAULT_TOLERANCE,
                         help=f'largest allowed absolute difference (default '
                              f'{DEFAULT_TOLERANCE:g})')
    compare.add_argument('--align', choices=ALIGNMENTS, default='auto',
                         help='pair messages on their header stamps as they are (stamp), '
                              'relative to the first stamp of each bag (relative), or as they are '
                              'if the bags share any stamp, else relative (auto, default)')
    compare.add_argument('--allow-unmatched', action='store_true',
                         help='do not fail on messages whose stamp is in only one bag')
    compare.add_argument('--allow-different-robots', action='store_true',
                         help='compare bags computed for different robots (URDF sha256 or '
                              'paper-arm parameters differ) instead of refusing')
    return parser


def robot_lines(path_a, path_b, allow_different=False) -> list:
    """
    Return the lines naming the robots of two bags; raise BagError if they differ.

    With ``allow_different`` bags of different robots are accepted (the lines say so).
    """
    robots = []
    for path in (path_a, path_b):
        with BagReader(path) as reader:
            robots.append(bag_robot(reader.custom_data))
    robot_a, robot_b = robots
    if same_robot(robot_a, robot_b):
        if robot_a.known and robot_b.known:
            return [f'robot: {robot_a.text}'] + (
                [] if robot_a.text == robot_b.text else [f'robot of B: {robot_b.text}'])
        return [f'robot of A: {robot_a.text}', f'robot of B: {robot_b.text}']
    if not allow_different:
        raise BagError(different_robots_line(path_a, robot_a, path_b, robot_b))
    return [f'robot of A: {robot_a.text}', f'robot of B: {robot_b.text}',
            'different robots: compared because of --allow-different-robots']


def main(argv=None):
    """Run the command line; return the exit status."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage error or --help: argparse already printed
        return exc.code if isinstance(exc.code, int) else 2
    try:
        if args.command == 'info':
            with BagReader(args.bag) as bag:
                print(_format_info(bag))
            return 0
        if args.command == 'repair':
            print(repair_bag(args.bag))
            return 0
        if not args.tolerance >= 0:
            raise BagError(f'invalid --tolerance {args.tolerance!r}: must be >= 0')
        robots = robot_lines(args.bag_a, args.bag_b, args.allow_different_robots)
        result = compare_bags(args.bag_a, args.bag_b, args.topics, args.tolerance, args.align)
        print('\n'.join(robots))
        print(format_comparison(result, allow_unmatched=args.allow_unmatched))
        return 1 if exceeds(result, allow_unmatched=args.allow_unmatched) else 0
    except BagError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
