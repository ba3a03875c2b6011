"""The report of a folder of bags and the checks of the paper's observations."""

import os
import re
import shutil

import numpy as np
from twolink_dynamics.plots.figures import load_run
from twolink_dynamics.plots.observations import check_observations
from twolink_dynamics.tools.make_reference_bags import write_reference_report
from twolink_dynamics.tools.report import main

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
BAGS = os.path.join(REPO_ROOT, 'bags')


def _results(observations, figure):
    return [o.result for o in observations if o.figure == figure]


def test_observations_on_reference_bags():
    runs = {c: load_run(os.path.join(BAGS, c)) for c in ('fig05', 'fig10', 'fig22', 'fig26')}
    observations = check_observations(runs)
    assert _results(observations, 'Fig. 5-6') == ['PASS', 'PASS']
    assert _results(observations, 'Fig. 5') == ['PASS']
    assert _results(observations, 'Fig. 10-11') == ['PASS', 'PASS', 'PASS']
    assert _results(observations, 'Fig. 12') == ['PASS']
    assert _results(observations, 'Figs. 22 and 26') == ['PASS']
    skipped = [o for o in observations if o.result == 'SKIP']
    assert any('fig13' in o.quantity for o in skipped)
    assert all(o.result in ('PASS', 'FAIL', 'SKIP') for o in observations)


def test_observations_fail_on_data_that_contradicts_them():
    fig10 = load_run(os.path.join(BAGS, 'fig10'))
    torques = dict(fig10.torques)
    total = torques['total'].copy()
    total[:, 0] += 0.01 * np.sin(fig10.torque_t)     # tau1 no longer constant per half
    total[:, 1] += 0.5                               # tau2 no longer near zero
    torques['total'] = total
    observations = check_observations({'fig10': fig10._replace(torques=torques)})
    assert _results(observations, 'Fig. 10-11')[0] == 'FAIL'
    assert _results(observations, 'Fig. 12') == ['FAIL']
    fig22 = load_run(os.path.join(BAGS, 'fig22'))
    fig26 = load_run(os.path.join(BAGS, 'fig26'))
    torques = dict(fig26.torques)
    torques['total'] = torques['total'] * 1.01
    observations = check_observations({'fig22': fig22,
                                       'fig26': fig26._replace(torques=torques)})
    assert _results(observations, 'Figs. 22 and 26') == ['FAIL']
    assert all(o.result == 'SKIP' for o in check_observations({}))


def test_report_of_a_folder(tmp_path, capsys):
    folder = tmp_path / 'bags'
    for case in ('fig22', 'fig26'):
        shutil.copytree(os.path.join(BAGS, case), folder / case)
    output = tmp_path / 'site' / 'REPORT.md'
    assert main([str(folder), '--output', str(output)]) == 0
    assert 'report:' in capsys.readouterr().out
    text = output.read_text(encoding='utf-8')
    assert '| fig22 | fig22 |' in text and 'TOTAL τ1' in text
    assert re.search(r'tau1 of fig22 and fig26 agree completely .*\*\*PASS\*\*', text)
    assert 'SKIP' in text                        # fig05 etc. are missing from this folder
    images = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', text)
    assert len(images) == 20
    for image in images:
        assert os.path.isfile(output.parent / image), image
    assert any(i.endswith('fig22/fig22_tau1_vs_theta1.png') for i in images)
    assert main([str(tmp_path / 'none'), '--output', str(output)]) == 2
    assert capsys.readouterr().err.count('\n') == 1


def test_make_reference_bags_writes_the_report(tmp_path, capsys):
    shutil.copytree(os.path.join(BAGS, 'fig10'), tmp_path / 'fig10')
    observations, figures = write_reference_report(str(tmp_path))
    assert (tmp_path / 'REPORT.md').is_file() and len(figures) == 10
    assert all(p.startswith(str(tmp_path / 'report_figures')) for p in figures)
    assert 'make_reference_bags' in (tmp_path / 'REPORT.md').read_text(encoding='utf-8')


def test_committed_report_matches_its_figures():
    path = os.path.join(BAGS, 'REPORT.md')
    text = open(path, encoding='utf-8').read()
    images = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', text)
    assert len(images) == 100
    for image in images:
        assert os.path.isfile(os.path.join(BAGS, image)), image
    rows = [line for line in text.splitlines() if line.endswith('**FAIL** |')]
    assert len(rows) == 1 and 'tau2 (gravity-dominated)' in rows[0]
