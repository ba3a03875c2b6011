"""
Audit inertial parameters for physical consistency (no ROS needed).

``check_model ROBOT_YAML`` checks the links a robot parameter file (a ROS 2 params file like
config/paper_robot.yaml) implies and shows that the generic Lagrangian of those bodies gives
the torques of (2.39)/(2.40).  ``check_model --pseudo-inertia FILE`` checks explicit 4x4
pseudo-inertia matrices (e.g. config/paper_pseudo_inertia.yaml, the paper's printed J1 and
J2).  ``check_model ROBOT.urdf`` checks every link of a URDF (positive mass, positive
definite pseudo-inertia); links without mass are frames, not errors.  Exit status: 0 every
link is a valid body, 1 some link is not, 2 usage or file error (one line on stderr).
"""

import os
import sys

import numpy as np

from .cli import OneLineErrorParser
from ..model.inertia_audit import (
    audit_matrices, audit_robot, load_pseudo_inertia_file, paper_j1, robot_bodies,
    torque_equivalence,
)
from ..model.robot_params import (PARAMETER_DOCS, read_robot_values, RobotParams,
                                  RobotParamsError)
from ..model.urdf_audit import audit_urdf

PROG = 'check_model'


def _matrix_text(matrix, indent='    '):
    return '\n'.join(indent + '[' + ', '.join(f'{v + 0.0:10.6g}' for v in row) + ']'
                     for row in np.asarray(matrix))


def _print_audit(result, notes_heading=None) -> bool:
    """Print the notes, each link's pseudo-inertia and the findings; return result.ok."""
    if notes_heading:
        print(notes_heading)
    for note in result.notes:
        print(f'  {note}')
    for link in result.links:
        print(f'{link.name}: pseudo-inertia matrix')
        print(_matrix_text(link.matrix))
        print(f'  -> {"valid body" if link.ok else "NOT a valid body"}')
    if not result.ok:
        print('findings:')
        for finding in result.findings:
            print(f'  - {finding}')
        print('result: INVALID')
    return result.ok


def _check_urdf(path):
    """Audit every link of a URDF; frames (no mass) are not errors."""
    if not os.path.isfile(path):
        raise ValueError(f'cannot read URDF file {path!r}: no such file')
    print(f'URDF: {path}')
    if not _print_audit(audit_urdf(path)):
        return 1
    print('result: VALID')
    return 0


def _check_robot(path):
    if path.lower().endswith('.urdf'):
        return _check_urdf(path)
    values = read_robot_values(path)
    print(f'robot parameter file: {path}')
    for name in PARAMETER_DOCS:
        if name in values:
            print(f'  {name} = {values[name]!r}  ({PARAMETER_DOCS[name]})')
    if not _print_audit(audit_robot(values), 'bodies assumed:'):
        return 1
    params = RobotParams(**values)
    j1, _ = robot_bodies(params)
    worst = torque_equivalence(params)
    print(f'generic Lagrangian (Uicker/Paul, (2.30)-(2.38)) of these bodies vs the closed '
          f'form (2.39)/(2.40): largest |tau difference| over 200 random states = '
          f'{worst:.3g} N m')
    printed = torque_equivalence(params, j1=paper_j1(params.m1, params.d1))
    if abs(params.i1 - params.m1 * params.d1 ** 2 / 3.0) <= 1e-12 * max(1.0, params.i1):
        print(f"the paper's printed J1 (2.28), not a valid body, gives the same torques "
              f'(largest difference {printed:.3g} N m): (2.39) only sees the moment of '
              f'inertia about the joint-1 axis, {params.i1:.6g} kg m^2, which the cylinder '
              f'has too')
    print('result: VALID' if worst < 1e-9 * max(1.0, params.m2 * params.a2 * params.g)
          else 'result: VALID bodies, but the torques differ from (2.39)/(2.40)')
    return 0


def _check_matrices(path):
    named = load_pseudo_inertia_file(path)
    result = audit_matrices(named)
    print(f'pseudo-inertia file: {path}')
    for link in result.links:
        print(f'{link.name}:')
        print(_matrix_text(link.matrix))
        if link.eigenvalues is not None:
            print('  eigenvalues: ' + ', '.join(f'{v + 0.0:.6g}' for v in link.eigenvalues))
        if link.ok:
            print('  -> valid body: positive mass, positive semidefinite')
        else:
            print('  -> NOT a valid body:')
            for finding in link.findings:
                print(f'     - {finding}')
    print('result: VALID' if result.ok else 'result: INVALID')
    return 0 if result.ok else 1


def main(argv=None):
    """Run the command line; return the exit status."""
    parser = OneLineErrorParser(prog=PROG, description=__doc__.split('\n\n')[0])
    parser.add_argument('robot', nargs='?', metavar='ROBOT',
                        help='robot parameter file (ROS 2 params file) or URDF (*.urdf)')
    parser.add_argument('--pseudo-inertia', metavar='FILE',
                        help='YAML file of 4x4 pseudo-inertia matrices (links: NAME: matrix:)')
    args = parser.parse_args(argv)
    if (args.robot is None) == (args.pseudo_inertia is None):
        parser.error('give either ROBOT or --pseudo-inertia FILE (exactly one)')
    try:
        if args.pseudo_inertia is not None:
            return _check_matrices(args.pseudo_inertia)
        return _check_robot(args.robot)
    except (RobotParamsError, ValueError) as exc:
        sys.stderr.write(f'{PROG}: {exc}\n')
        return 2


if __name__ == '__main__':
    sys.exit(main())
