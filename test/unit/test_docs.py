"""The README and docs/: short README, and every relative link points at a file that exists."""

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md')), ROOT / 'bags' / 'README.md']
LINK = re.compile(r'\]\(([^)#\s]+)(?:#[^)]*)?\)')


def test_the_readme_is_a_first_five_minutes():
    assert len((ROOT / 'README.md').read_text(encoding='utf-8').splitlines()) <= 220


@pytest.mark.parametrize('page', PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_points_at_a_file(page):
    text = page.read_text(encoding='utf-8')
    targets = [t for t in LINK.findall(text) if '://' not in t and not t.startswith('mailto:')]
    missing = [t for t in targets if not (page.parent / t).exists()]
    assert not missing, f'{page.relative_to(ROOT)} links to missing {missing}'


def test_the_readmes_closed_loop_table_is_the_one_the_command_wrote():
    """The UR5 table in README is docs/closed_loop_ur5.md's, which closed_loop_study wrote."""
    def table(path):
        return [line for line in path.read_text(encoding='utf-8').splitlines()
                if line.startswith('| ') and 'joint' in line]
    written = table(ROOT / 'docs' / 'closed_loop_ur5.md')
    readme = table(ROOT / 'README.md')
    assert len(written) == 7 and all(line in readme for line in written)
