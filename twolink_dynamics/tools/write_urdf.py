"""
write_urdf: the URDF of a robot parameter file (the paper's arm, Fig. 1, with its payload).

    write_urdf config/paper_robot.yaml -o config/paper_arm.urdf

Frames are those of (2.1)/(2.2): frame 0 has z0 pointing down, so the fixed joint
``world_to_frame0`` turns the URDF's root frame (z up, gravity -z) by pi about x and gravity
is +z0.  Joint 1 turns about z0 at the origin; joint 2 about z1 at (0, 0, d1), frame 1 at
q1 = 0 being A01(0) (alpha1 = -90 deg: roll -pi/2).  Link 1: centre of mass on the axis at
d1/2, moment ``i1`` about the axis and ``i1/2 + m1 d1^2/12`` across it (a solid cylinder).
Link 2: a thin uniform rod along x2, centre of mass a2/2, moment ``m2 a2^2/12`` across and
exactly 0 about its own axis; that axial moment is not negligible here, since link 2 spins
about x2 at ``qd1 sin(q2)`` and (2.39) has no such term.  The payload is a point mass on a
fixed joint at ``(a2 + payload_offset_x, payload_offset_y, 0)`` of the joint-2 frame.
Gravity's magnitude is not in a URDF: Pinocchio's default is 9.81 m/s^2 while the paper
file says ``g``; pass ``gravity=(0, 0, -g)`` to the model for the file's value.
"""

import math
import os
import sys
from typing import Optional, Sequence

from .cli import OneLineErrorParser
from ..model.robot_params import load_robot_params, RobotParams, RobotParamsError


def _f(value: float) -> str:
    return repr(float(value) + 0.0)


def _inertia(mass, com, diagonal) -> str:
    ixx, iyy, izz = diagonal
    return (f'    <inertial>\n'
            f'      <origin xyz="{" ".join(_f(v) for v in com)}" rpy="0.0 0.0 0.0"/>\n'
            f'      <mass value="{_f(mass)}"/>\n'
            f'      <inertia ixx="{_f(ixx)}" ixy="0.0" ixz="0.0" iyy="{_f(iyy)}" iyz="0.0" '
            f'izz="{_f(izz)}"/>\n'
            f'    </inertial>\n')


def paper_arm_urdf(params: RobotParams, source: str = '') -> str:
    """Return the URDF text of the paper's arm with these parameters."""
    perpendicular1 = params.i1 / 2.0 + params.m1 * params.d1 ** 2 / 12.0
    rod = params.m2 * params.a2 ** 2 / 12.0
    lines = ['<?xml version="1.0"?>',
             '<!-- The two-link arm of JAERI-M 89-219 (Fig. 1), written by write_urdf'
             + (f' from {source}' if source else '') + '. -->',
             f'<!-- m1={_f(params.m1)} m2={_f(params.m2)} d1={_f(params.d1)} '
             f'a2={_f(params.a2)} g={_f(params.g)} (gravity magnitude: not in a URDF) -->',
             '<robot name="paper_arm">',
             '  <link name="world"/>',
             '  <joint name="world_to_frame0" type="fixed">',
             '    <!-- frame 0 of (2.1): z0 points down, along gravity -->',
             '    <parent link="world"/>',
             '    <child link="frame0"/>',
             f'    <origin xyz="0.0 0.0 0.0" rpy="{_f(math.pi)} 0.0 0.0"/>',
             '  </joint>',
             '  <link name="frame0"/>',
             '  <joint name="joint1" type="continuous">',
             '    <parent link="frame0"/>',
             '    <child link="link1"/>',
             '    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>',
             '    <axis xyz="0.0 0.0 1.0"/>',
             '  </joint>',
             '  <link name="link1">',
             _inertia(params.m1, (0.0, 0.0, params.d1 / 2.0),
                      (perpendicular1, perpendicular1, params.i1)).rstrip('\n'),
             '  </link>',
             '  <joint name="joint2" type="continuous">',
             '    <!-- frame 1 of (2.1) at q1 = 0: (0, 0, d1), alpha1 = -90 deg -->',
             '    <parent link="link1"/>',
             '    <child link="link2"/>',
             f'    <origin xyz="0.0 0.0 {_f(params.d1)}" rpy="{_f(-math.pi / 2.0)} 0.0 0.0"/>',
             '    <axis xyz="0.0 0.0 1.0"/>',
             '  </joint>',
             '  <link name="link2">',
             _inertia(params.m2, (params.a2 / 2.0, 0.0, 0.0), (0.0, rod, rod)).rstrip('\n'),
             '  </link>']
    if params.payload_mass > 0.0:
        lines += ['  <joint name="payload_joint" type="fixed">',
                  '    <parent link="link2"/>',
                  '    <child link="payload"/>',
                  f'    <origin xyz="{_f(params.a2 + params.payload_offset_x)} '
                  f'{_f(params.payload_offset_y)} 0.0" rpy="0.0 0.0 0.0"/>',
                  '  </joint>',
                  '  <link name="payload">',
                  _inertia(params.payload_mass, (0.0, 0.0, 0.0),
                           (0.0, 0.0, 0.0)).rstrip('\n'),
                  '  </link>']
    lines.append('</robot>')
    return '\n'.join(lines) + '\n'


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Write the URDF of a robot parameter file to a file or stdout; exit 2 on bad input."""
    parser = OneLineErrorParser(prog='write_urdf', description=__doc__.splitlines()[1])
    parser.add_argument('robot', help='robot parameter file (e.g. config/paper_robot.yaml)')
    parser.add_argument('-o', '--output', help='URDF file to write (default: stdout)')
    args = parser.parse_args(argv)
    try:
        params = load_robot_params(args.robot)
    except RobotParamsError as exc:
        sys.stderr.write(f'write_urdf: {exc}\n')
        return 2
    text = paper_arm_urdf(params, source=os.path.basename(args.robot))
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        with open(args.output, 'w', encoding='utf-8') as stream:
            stream.write(text)
    except OSError as exc:
        sys.stderr.write(f'write_urdf: cannot write {args.output!r}: {exc.strerror}\n')
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
