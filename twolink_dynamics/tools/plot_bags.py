"""
Draw the paper's figures from bags (no ROS needed).

``plot_bags BAG_OR_FOLDER --output DIR [--dpi N]`` draws, for each bag, every torque part
against time and against the moving joint's angle, and each joint's angle, velocity and
acceleration against time, as PNG files.  One bag: the files go into DIR; a folder of bags:
into DIR/<bag name>/.  Files of a figure the paper has carry its number
(``fig22_tau1_vs_theta1.png``).  Exit status: 0 done, 2 usage or bag error (one line).
"""

import os
import sys

from .cli import OneLineErrorParser
from ..bag.typestore import BagError
from ..plots.figures import DPI, find_bags, load_run, save_figures

PROG = 'plot_bags'


def plot_bags(path, output, dpi=DPI, out=None):
    """Draw the figures of the bag or folder ``path`` into ``output``; return the PNG paths."""
    out = out or sys.stdout
    bags = find_bags(path)
    if not bags:
        raise FileNotFoundError(f'{path} holds no bag')
    single = len(bags) == 1 and os.path.normpath(bags[0]) == os.path.normpath(str(path))
    written = []
    for i, bag in enumerate(bags, 1):
        run = load_run(bag)
        folder = output if single else os.path.join(output, run.name)
        label = f'[{i}/{len(bags)}] {run.name}'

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
    parser.add_argument('--dpi', type=int, default=DPI, help=f'resolution (default {DPI})')
    args = parser.parse_args(argv)
    if args.dpi <= 0:
        parser.error('--dpi must be > 0')
    try:
        plot_bags(args.path, args.output, dpi=args.dpi)
    except (BagError, OSError) as exc:
        sys.stderr.write(f'{PROG}: {exc}\n')
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
