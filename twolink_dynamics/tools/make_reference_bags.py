"""
Regenerate the reference recordings in bags/: every paper case at 100 Hz, paper robot.

Runs the real pipeline (run_case with bag_recorder) for each case into ``bags/<case>`` and
rewrites ``bags/README.md`` and ``bags/REPORT.md`` with its figures in
``bags/report_figures/`` (the report of :mod:`twolink_dynamics.tools.report`).
Usage: ``python -m twolink_dynamics.tools.make_reference_bags``.
"""

import argparse
import os
import sys

from .report import write_report
from .run_case import format_peak_table, progress_bar, run_case
from ..bag.reader import BagReader
from ..config_paths import robot_file
from ..model.paper_cases import PAPER_CASES
from ..model.robot_params import load_robot_params

README = """# Reference recordings of the paper's runs

One rosbag2 bag per run of JAERI-M 89-219 (`fig05` ... `fig36`). Each was made by the real
pipeline: `trajectory_node`, `dynamics_node` and `bag_recorder` ran as separate processes
on an isolated ROS 2 graph, at 100 Hz, with `config/paper_robot.yaml` (m1 = m2 = 1 kg,
d1 = a2 = 1 m, g = 9.80665 m/s^2, link-1 axial inertia m1 d1^2/3; the paper gives no
numbers, so these values are an assumption) and `config/cases/<case>.yaml`.

Regenerate all of them (and this file) with

    python -m twolink_dynamics.tools.make_reference_bags      # in the venv of scripts/main.sh

Format: Jazzy rosbag2, metadata version 9, MCAP storage, CDR messages serialized by rclpy
(Fast CDR), message definitions and offered QoS recorded as `ros2 bag record` does; the
bag timestamp is the recorder's receive time, the header stamps are the setpoint times.
`metadata.yaml` `custom_data` holds the run's parameters (`twolink_dynamics.parameters`:
robot, case, rate, input).

Topics (all JointState but the trajectory and diagnostics):
- `/joint_setpoints`: name, position [rad], velocity [rad/s] of every sample t_k = k / 100 s.
- `/joint_setpoint_trajectory` (trajectory_msgs/msg/JointTrajectory): the same samples as
  one point with accelerations [rad/s^2].
- `/feedforward_effort`: effort = TOTAL torque [N m], with the setpoint's stamp.
- `/feedforward_effort/acc`, `/cent`, `/cor`, `/grv`: the inertial, centripetal, Coriolis
  and gravity parts [N m].
- `/diagnostics` (diagnostic_msgs/msg/DiagnosticArray): dynamics_node's accepted and
  rejected counts and input rate, about once a second.

The dynamics node ran on `joint_setpoints`, so accelerations are the backward difference of
the sampled velocity (0 on the first sample). Messages per topic:

{counts}
"""


def main(argv=None):
    parser = argparse.ArgumentParser(prog='make_reference_bags', description=__doc__)
    parser.add_argument('--output', default=None, help='folder (default: bags/ of the repo)')
    parser.add_argument('cases', nargs='*', default=list(PAPER_CASES))
    args = parser.parse_args(argv)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    output = args.output or os.path.join(root, 'bags')
    os.makedirs(output, exist_ok=True)
    robot_path = robot_file()
    print(f'robot: {load_robot_params(robot_path)}')
    for i, case in enumerate(args.cases, 1):
        label = f'[{i}/{len(args.cases)}] {case}'
        run = run_case(case, robot_path, 100.0, bag=os.path.join(output, case),
                       overwrite=True, progress=progress_bar(label))
        print(f'\n{format_peak_table(run)}', flush=True)
    rows = ['| case | ' + ' | '.join(['setpoints', 'feedforward (each part)', 'diagnostics'])
            + ' |', '|---|---|---|---|']
    for case in PAPER_CASES:
        path = os.path.join(output, case)
        if not os.path.isdir(path):
            continue
        with BagReader(path) as reader:
            n = {name.lstrip('/'): t.message_count for name, t in reader.topics.items()}
        rows.append(f'| {case} | {n.get("joint_setpoints")} | {n.get("feedforward_effort")} '
                    f'| {n.get("diagnostics")} |')
    with open(os.path.join(output, 'README.md'), 'w', encoding='utf-8') as stream:
        stream.write(README.format(counts='\n'.join(rows)))
    write_reference_report(output)
    return 0


def write_reference_report(output):
    """Write ``REPORT.md`` and ``report_figures/`` of the bags in ``output``."""
    return write_report(output, os.path.join(output, 'REPORT.md'),
                        os.path.join(output, 'report_figures'),
                        command='python -m twolink_dynamics.tools.make_reference_bags')


if __name__ == '__main__':
    sys.exit(main())
