"""
Draw the paper's figures from bags (no ROS needed).

``plot_bags BAG_OR_FOLDER --output DIR [--dpi N]`` draws, for each bag, every torque part
against time and against the moving joint's angle, and each joint's angle, velocity and
acceleration against time, as PNG files.  One bag: the files go into DIR; a folder of bags:
into DIR/<bag name>/.  Files of a figure the paper has carry its number
(``fig22_tau1_vs_theta1.png``).  A bag of n joints other than two (a URDF arm) gets five
figures, one per quantity, with one panel per joint.  A bag without the setpoints or one
of the five torque topics draws nothing: exit 2 and one line naming what is missing.  A bag
whose recording was cut short is drawn, with one line ``<bag>: bag is PARTIAL: <why>`` on
stderr.  Exit status: 0 done, 2 usage or bag error (one line).
"""

import os
import sys

from .cli import add_dpi_option, checked_dpi, exit_status, OneLineErrorParser
from ..bag.typestore import BagError
from ..plots.figures import DPI, load_figure_runs, save_figures

PROG = 'plot_bags'


def plot_bags(path, output, dpi=DPI, out=None, err=None):
    """
    Draw the figures of the bag or folder ``path`` into ``output``; return the PNG paths.

    Every bag is read and checked first: one without the data the figures need raises
    :class:`~twolink_dynamics.plots.figures.MissingDataError` before anything is drawn.
    """
    out = out or sys.stdout
    err = err or sys.stderr
    runs = load_figure_runs(path, PROG, err)
    single = len(runs) == 1 and os.path.normpath(runs[0].path) == os.path.normpath(str(path))
    written = []
    for i, run in enumerate(runs, 1):
        folder = output if single else os.path.join(output, run.name)
        label = f'[{i}/{len(runs)}] {run.name}'

        def progress(done, total, label=label):
            if out.isatty():
                print(f'\r{label}: {done}/{total} figures', end='', file=out, flush=True)
        paths = [p for _, p in save_figures(run, folder, dpi=dpi, progress=progress)]
        print(f'\r{label}: {len(paths)} figures in {folder}', file=out, flush=True)
        written.extend(paths)
    return written


def main(argv=None):
    """Run the command line; return the exit status."""
    parser = OneLineErrorParser(prog=PROG, description=__doc__.split('\n\n')[0])
    parser.add_argument('path', metavar='BAG_OR_FOLDER')
    parser.add_argument('--output', required=True, metavar='DIR', help='folder for the PNGs')
    add_dpi_option(parser, DPI)
    args = parser.parse_args(argv)
    dpi = checked_dpi(parser, args)
    return exit_status(PROG, lambda: plot_bags(args.path, args.output, dpi=dpi),
                       (BagError, OSError))


if __name__ == '__main__':
    sys.exit(main())
