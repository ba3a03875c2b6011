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
