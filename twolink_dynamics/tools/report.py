"""
Write a Markdown report of a folder of bags (no ROS needed).

``report BAG_FOLDER --output FILE.md [--figures DIR] [--dpi N]`` draws every figure of
every bag (into ``<FILE>_figures/<bag>/`` beside FILE.md unless ``--figures`` says
otherwise), and writes a page with the paper's section-3 observations checked on the data,
a table of peak |torque| per part and joint for each bag, and the figures.  The observations
are checked on the bags of the paper's cases (the paper arm, two joints); a folder without
one gets the figures and tables alone.  Bags of n joints other than two get a peak table per
set of joints (a row per bag and part, a column per joint).  A bag without the
setpoints or one of the five torque topics makes it write nothing: exit 2 and one line naming
what is missing.  A bag whose recording was cut short is reported, marked PARTIAL in the page
and with one line ``<bag>: bag is PARTIAL: <why>`` on stderr.  Exit status: 0 written
(whatever the checks say), 2 usage or bag error (one line on stderr).
"""

import os
import sys

import numpy as np

from .cli import add_dpi_option, checked_dpi, exit_status, OneLineErrorParser
from ..bag.typestore import BagError
from ..model.paper_cases import PAPER_CASES
from ..model.torque_split import PART_LABELS, PARTS
from ..plots.figures import DPI, load_figure_runs, PAPER_JOINTS, run_robot_text, save_figures
from ..plots.observations import check_observations, paper_runs

PROG = 'report'


def _cell(text):
    return str(text).replace('|', '\\|')


def _peak_cell(run, part, joint):
    values = run.torques.get(part)
    return (f'{float(np.max(np.abs(values[:, joint]))):.4g}'
            if values is not None and len(values) else '-')


def _table(header, rows):
    return (['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
            + ['| ' + ' | '.join(_cell(c) for c in row) + ' |' for row in rows])


def peak_table(runs) -> list:
    """
    Return the Markdown lines of the tables of peak |torque| per part and joint.

    Two-joint bags share one table, a row per bag (columns ACC τ1, ACC τ2, ...); the bags of
    each other set of n joints get a table with a row per bag and part and n joint columns.
    """
    two = [run for run in runs if len(run.joint_names) == PAPER_JOINTS]
    lines = []
    if two:
        header = ['bag', 'case'] + [f'{PART_LABELS[p]} τ{j}' for p in PARTS for j in (1, 2)]
        lines += _table(header, [[run.name, run.case or '-'] + [
            _peak_cell(run, part, joint) for part in PARTS for joint in range(2)]
            for run in two])
    groups = {}
    for run in runs:
        if len(run.joint_names) != PAPER_JOINTS:
            groups.setdefault(tuple(run.joint_names), []).append(run)
    for names, group in groups.items():
        lines += ([''] if lines else []) + [f'Bags of {len(names)} joints:', '']
        header = ['bag', 'case', 'part'] + [f'τ{j + 1} {n}' for j, n in enumerate(names)]
        lines += _table(header, [[run.name, run.case or '-', PART_LABELS[part]] + [
            _peak_cell(run, part, joint) for joint in range(len(names))]
            for run in group for part in PARTS])
    return lines


def write_report(bag_folder, output, figures_dir=None, dpi=DPI, out=None,
                 command=None, err=None):
    """
    Write the report of the bags in ``bag_folder`` to ``output`` (Markdown).

    Returns ``(observations, figure_paths)``.  ``command`` is the line shown as how to
    regenerate the page (default: the report command for these paths).
    """
    out = out or sys.stdout
    err = err or sys.stderr
    output = str(output)
    base = os.path.dirname(os.path.abspath(output))
    if figures_dir is None:
        figures_dir = os.path.splitext(output)[0] + '_figures'
    runs = load_figure_runs(bag_folder, PROG, err)
    print(f'report: reading {len(runs)} bag(s) in {bag_folder}', file=out, flush=True)
    by_case = paper_runs(runs)
    observations = check_observations(by_case) if by_case else []
    figures = {}
    for i, run in enumerate(runs, 1):
        label = f'[{i}/{len(runs)}] {run.name}'

        def progress(done, total, label=label):
            if out.isatty():
                print(f'\r{label}: {done}/{total} figures', end='', file=out, flush=True)
        figures[run.name] = save_figures(run, os.path.join(figures_dir, run.name), dpi=dpi,
                                         progress=progress)
        print(f'\r{label}: {len(figures[run.name])} figures', file=out, flush=True)
    command = command or (f'python -m twolink_dynamics.tools.report {bag_folder} '
                          f'--output {output}')
    counts = {r: sum(1 for o in observations if o.result == r) for r in ('PASS', 'FAIL', 'SKIP')}
    lines = [
        f'# Report of the bags in `{os.path.basename(os.path.normpath(str(bag_folder)))}/`',
        '',
        f'Generated from the bags by `{command}`; do not edit by hand. Every number below is '
        'computed from the recorded messages (setpoints and the feedforward torque topics), '
        'not from the model.',
        '',
        "## The paper's observations (section 3) checked on the data",
        '',
    ]
    if observations:
        lines += [
            f'{counts["PASS"]} PASS, {counts["FAIL"]} FAIL, {counts["SKIP"]} SKIP. "Near '
            'zero", "almost all" and "much larger" are read as the thresholds in the criterion '
            'column.',
            '',
            '| # | figure | the paper says | computed from the bags | criterion | result |',
            '|---|---|---|---|---|---|',
        ]
    else:
        lines.append("Not checked: no bag here is one of the paper's cases on the paper arm.")
    for k, obs in enumerate(observations, 1):
        lines.append(f'| {k} | {_cell(obs.figure)} | {_cell(obs.statement)} | '
                     f'{_cell(obs.quantity)} | {_cell(obs.criterion)} | **{obs.result}** |')
    partial = [run for run in runs if run.partial]
    if partial:
        lines += ['', '## Partial bags', '',
                  'These recordings were cut short; their numbers cover only what was recorded.',
                  '']
        lines += [f'- `{run.name}`: {_cell(run.partial)}' for run in partial]
    lines += ['', '## Peak |torque| per part and joint [N·m]', ''] + peak_table(runs)
    lines += ['', '## Robot parameters recorded in each bag', '']
    for run in runs:
        lines.append(f'- `{run.name}`: {run_robot_text(run)}')
    lines += ['', '## Figures', '',
              "Files named `figNN_...` correspond to the paper's Fig. NN; `run-<case>_...` "
              'are the other views of the same run.']
    if any(len(run.joint_names) != PAPER_JOINTS for run in runs):
        lines[-1] += (' A bag of other than two joints has one figure per quantity, with a '
                      'panel per joint.')
    for run in runs:
        title = run.name
        if run.case in PAPER_CASES:
            title += f' (case {run.case}, paper Figs. {PAPER_CASES[run.case].figures})'
        lines += ['', f'### {title}', '']
        for spec, path in figures[run.name]:
            rel = os.path.relpath(os.path.abspath(path), base).replace(os.sep, '/')
            lines.append(f'![{run.name}: {spec.filename}]({rel})')
    os.makedirs(base, exist_ok=True)
    with open(output, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    checked = (f'{counts["PASS"]} PASS, {counts["FAIL"]} FAIL, {counts["SKIP"]} SKIP'
               if observations else "none (no bag of the paper's cases)")
    print(f'report: {output} ({sum(len(v) for v in figures.values())} figures in '
          f'{figures_dir}); observations: {checked}', file=out)
    return observations, [p for v in figures.values() for _, p in v]


def main(argv=None):
    """Run the command line; return the exit status."""
    parser = OneLineErrorParser(prog=PROG, description=__doc__.split('\n\n')[0])
    parser.add_argument('folder', metavar='BAG_FOLDER')
    parser.add_argument('--output', required=True, metavar='FILE.md')
    parser.add_argument('--figures', metavar='DIR',
                        help='folder for the PNGs (default: FILE_figures beside FILE.md)')
    add_dpi_option(parser, DPI)
    args = parser.parse_args(argv)
    dpi = checked_dpi(parser, args)
    return exit_status(PROG, lambda: write_report(args.folder, args.output, args.figures,
                                                  dpi=dpi), (BagError, OSError))


if __name__ == '__main__':
    sys.exit(main())
