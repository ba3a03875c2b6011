"""
Annotate a trajectory file with the feedforward, as trajectory_annotator does (no ROS needed).

``annotate_trajectory IN.yaml [--output OUT.yaml]`` reads one trajectory_msgs/JointTrajectory
in the YAML that ``ros2 topic echo --once`` prints (header, joint_names, points with
positions, velocities, accelerations, effort and time_from_start {sec, nanosec}) and writes
it back in the same form with effort = TOTAL at every point, accelerations filled in and,
with ``--resample-period``, on a new time grid; ``ros2 topic pub --once TOPIC
trajectory_msgs/msg/JointTrajectory "$(cat OUT.yaml)"`` sends it.  It prints how far JTC's
linear effort between the points is from the exact feedforward along JTC's path.  Exit
status: 0 written, 2 bad file or option (one line on stderr).
"""

import math
import sys

import yaml

from .cli import OneLineErrorParser
from ..config_paths import robot_file
from ..interface import ns_to_sec_nanosec
from ..model.dynamics_model import PaperArmModel
from ..model.robot_params import load_robot_params, RobotParamsError
from ..model.trajectory_annotation import annotate, trajectory_arrays, TrajectoryRejected
from ..model.urdf_model import RobotDescriptionError, UrdfChainModel

PROG = 'annotate_trajectory'
FIELDS = ('positions', 'velocities', 'accelerations', 'effort')


class TrajectoryFileError(ValueError):
    """A trajectory file cannot be read; the message says where and why."""


def _number_list(value, where):
    if value is None:
        return []
    if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise TrajectoryFileError(f'{where} must be a list of numbers, got {value!r}')
    return [float(v) for v in value]


def _integer(mapping, key, where, low, high):
    value = mapping.get(key, 0)
    if not isinstance(value, int) or isinstance(value, bool) or not low <= value < high:
        raise TrajectoryFileError(f'{where}.{key} must be an integer in [{low}, {high}), got '
                                  f'{value!r}')
    return value


def _duration(value, where):
    if not isinstance(value, dict):
        raise TrajectoryFileError(f'{where} must be a mapping {{sec, nanosec}}, got {value!r}')
    unknown = sorted(set(value) - {'sec', 'nanosec'})
    if unknown:
        raise TrajectoryFileError(f'{where} has unknown key(s) {unknown}')
    return (_integer(value, 'sec', where, -2 ** 31, 2 ** 31) * 1_000_000_000
            + _integer(value, 'nanosec', where, 0, 1_000_000_000))


def read_trajectory_text(text: str, source: str = 'trajectory') -> dict:
    """Parse one JointTrajectory from YAML text into plain values; TrajectoryFileError."""
    try:
        documents = [d for d in yaml.safe_load_all(text) if d is not None]
    except yaml.YAMLError as exc:
        raise TrajectoryFileError(f'{source}: not YAML: {" ".join(str(exc).split())}') from None
    if len(documents) != 1:
        raise TrajectoryFileError(f'{source}: expected one JointTrajectory, found '
                                  f'{len(documents)} YAML documents')
    msg = documents[0]
    if not isinstance(msg, dict) or 'points' not in msg or 'joint_names' not in msg:
        raise TrajectoryFileError(f'{source}: not a JointTrajectory (needs joint_names and '
                                  'points)')
    unknown = sorted(set(msg) - {'header', 'joint_names', 'points'})
    if unknown:
        raise TrajectoryFileError(f'{source}: unknown key(s) {unknown}')
    names = msg['joint_names'] or []
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise TrajectoryFileError(f'{source}: joint_names must be a list of names')
    header = msg.get('header') or {}
    stamp = header.get('stamp') or {} if isinstance(header, dict) else None
    if not isinstance(stamp, dict):
        raise TrajectoryFileError(f'{source}: header must be a mapping {{stamp, frame_id}}')
    stamp = {'sec': _integer(stamp, 'sec', f'{source}: header.stamp', -2 ** 31, 2 ** 31),
             'nanosec': _integer(stamp, 'nanosec', f'{source}: header.stamp', 0, 10 ** 9)}
    points = msg['points'] or []
    if isinstance(points, list) and '...' in points:
        raise TrajectoryFileError(f'{source}: the points end in "...": ros2 topic echo '
                                  'truncated them; echo with --full-length')
    if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
        raise TrajectoryFileError(f'{source}: points must be a list of mappings')
    parsed = []
    for i, point in enumerate(points):
        where = f'{source}: points[{i}]'
        unknown = sorted(set(point) - set(FIELDS) - {'time_from_start'})
        if unknown:
            raise TrajectoryFileError(f'{where} has unknown key(s) {unknown}')
        fields = {f: _number_list(point.get(f), f'{where}.{f}') for f in FIELDS}
        fields['time_ns'] = _duration(point.get('time_from_start', {}),
                                      f'{where}.time_from_start')
        parsed.append(fields)
    return {'header': {'stamp': stamp, 'frame_id': str(header.get('frame_id') or '')},
            'joint_names': names, 'points': parsed}


def trajectory_yaml(header: dict, annotation, effort) -> str:
    """Return the annotated trajectory as ``ros2 topic echo`` prints a JointTrajectory."""
    columns = {'positions': annotation.positions, 'velocities': annotation.velocities,
               'accelerations': annotation.accelerations, 'effort': effort}
    points = []
    for k, t in enumerate(annotation.times_ns.tolist()):
        point = {f: ([] if a is None else [float(v) for v in a[k]])
                 for f, a in columns.items()}
        sec, nanosec = ns_to_sec_nanosec(t)
        point['time_from_start'] = {'sec': sec, 'nanosec': nanosec}
        points.append(point)
    msg = {'header': header, 'joint_names': list(annotation.joint_names), 'points': points}
    return yaml.safe_dump(msg, sort_keys=False, default_flow_style=None, width=1000)


def load_model(args):
    """Return the model the options name: a URDF arm or the paper arm of --robot."""
    names = args.joint_names.split(',') if args.joint_names else None
    if args.robot_description:
        return UrdfChainModel.from_urdf_file(args.robot_description, names)
    params = load_robot_params(args.robot or robot_file(),
                               ('trajectory_annotator', 'dynamics_node'))
    try:
        return PaperArmModel(params, *(() if names is None else (names,)))
    except ValueError as exc:
        raise RobotDescriptionError(f'--joint-names: {exc}') from None


def annotate_text(text, model, resample_period=0.0, max_effort_error=math.inf,
                  source='trajectory'):
    """Annotate a YAML trajectory; return (annotation, output YAML)."""
    msg = read_trajectory_text(text, source)
    points = msg['points']
    arrays = trajectory_arrays(msg['joint_names'], [p['time_ns'] for p in points],
                               [p['positions'] for p in points],
                               [p['velocities'] for p in points],
                               [p['accelerations'] for p in points], model.joint_names)
    annotation = annotate(arrays, model, resample_period, max_effort_error)
    return annotation, trajectory_yaml(msg['header'], annotation, annotation.parts['total'])


def main(argv=None):
    """Run the command line; return the exit status."""
    parser = OneLineErrorParser(prog=PROG, description=__doc__.split('\n\n')[0])
    parser.add_argument('input', metavar='IN', help='JointTrajectory YAML (ros2 topic echo '
                        '--once); - reads stdin')
    parser.add_argument('--output', '-o', metavar='OUT',
                        help='where to write the annotated YAML (default: stdout)')
    parser.add_argument('--robot-description', metavar='URDF',
                        help='URDF file of the arm (default: the paper arm of --robot)')
    parser.add_argument('--robot', metavar='ROBOT_YAML',
                        help='robot parameter file of the paper arm (default: '
                        'config/paper_robot.yaml)')
    parser.add_argument('--joint-names', metavar='A,B,...',
                        help="the model's joints (default: joint1,joint2 for the paper arm, "
                        "the URDF's movable joints)")
    parser.add_argument('--resample-period', type=float, default=0.0, metavar='SECONDS',
                        help="sample JTC's path every SECONDS from the first point (and the "
                        'last point); 0 (default): keep the points')
    parser.add_argument('--max-effort-error', type=float, default=0.0, metavar='NM',
                        help='refuse (exit 1) if linear effort is further than this from the '
                        'exact feedforward; 0 (default): no limit')
    args = parser.parse_args(argv)
    if not (math.isfinite(args.resample_period) and args.resample_period >= 0.0):
        parser.error(f'--resample-period must be a finite number >= 0, got '
                     f'{args.resample_period}')
    if not (math.isfinite(args.max_effort_error) and args.max_effort_error >= 0.0):
        parser.error(f'--max-effort-error must be a finite number >= 0, got '
                     f'{args.max_effort_error}')
    try:
        if args.input == '-':
            text = sys.stdin.read()
        else:
            with open(args.input, 'r', encoding='utf-8') as stream:
                text = stream.read()
    except (OSError, UnicodeDecodeError) as exc:
        print(f'{PROG}: cannot read {args.input}: {getattr(exc, "strerror", None) or exc}',
              file=sys.stderr)
        return 2
    try:
        model = load_model(args)
        annotation, output = annotate_text(
            text, model, args.resample_period, args.max_effort_error or math.inf,
            source=args.input)
    except (TrajectoryFileError, RobotDescriptionError, RobotParamsError) as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 2
    except TrajectoryRejected as exc:
        print(f'{PROG}: {args.input}: [{exc.reason}] {exc}', file=sys.stderr)
        return 1 if exc.reason == 'effort_error_bound' else 2
    report = sys.stderr if args.output is None else sys.stdout
    if args.output is None:
        sys.stdout.write(output)
    else:
        try:
            with open(args.output, 'w', encoding='utf-8') as stream:
                stream.write(output)
        except OSError as exc:
            print(f'{PROG}: cannot write {args.output}: {exc.strerror or exc}',
                  file=sys.stderr)
            return 2
    print(f'{annotation.times_ns.size} points ({annotation.input_points} in), joints '
          f'{", ".join(annotation.joint_names)}, with {model.describe()}', file=report)
    bounds = ', '.join(f'{name} {value:.4g} N m'
                       for name, value in zip(annotation.joint_names, annotation.effort_error))
    print("linear effort between the points vs the exact feedforward on JTC's path: at most "
          + bounds, file=report)
    if annotation.rest_at_end:
        print('ends at rest: the last point has acceleration 0 and the holding torque as '
              'effort (JTC keeps commanding it after the end)', file=report)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
