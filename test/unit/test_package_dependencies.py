"""package.xml names every package the code imports, so rosdep installs what the nodes need."""

import ast
import pathlib
import sys
import xml.etree.ElementTree as ElementTree

ROOT = pathlib.Path(__file__).resolve().parents[2]

#: Top-level module -> its rosdep key (the ROS packages are their own keys).
ROSDEP_KEYS = {
    'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
    'scipy': 'python3-scipy', 'pinocchio': 'pinocchio', 'numba': 'python3-numba',
}
#: Modules rosdep has no key for: they come from pip (requirements.txt), as package.xml's
#: comments say; backports/compression (zstd) and lz4 come with rosbags.
FROM_PIP = {'mujoco', 'rosbags', 'mcap', 'backports', 'compression', 'lz4'}


def imported_top_level_modules(folder='twolink_dynamics'):
    """Return every non-standard top-level module imported under ``folder``."""
    modules = set()
    for path in (ROOT / folder).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                modules.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.split('.')[0])
    return modules - set(sys.stdlib_module_names) - {'twolink_dynamics'}


def exec_depends():
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    return {element.text.strip() for element in root.iter('exec_depend')}


def test_every_import_has_an_exec_depend_and_every_exec_depend_is_used():
    modules = imported_top_level_modules()
    needed = {ROSDEP_KEYS.get(module, module) for module in modules - FROM_PIP}
    declared = exec_depends()
    assert needed - declared == set(), f'imported but not in package.xml: {needed - declared}'
    assert declared - needed == set(), f'in package.xml but never imported: {declared - needed}'
    assert 'rosgraph_msgs' in declared and 'pinocchio' in declared


def test_pip_only_modules_are_in_requirements():
    requirements = (ROOT / 'requirements.txt').read_text(encoding='utf-8')
    for name in ('mujoco', 'rosbags', 'mcap', 'pin', 'numba'):
        assert f'\n{name}==' in requirements, name


def test_bench_imports_nothing_from_test():
    """bench/ runs on the package and installed libraries, never on test/'s helpers."""
    test_modules = {path.stem for path in (ROOT / 'test').rglob('*.py')}
    bench_modules = {path.stem for path in (ROOT / 'bench').glob('*.py')}
    assert (imported_top_level_modules('bench') - bench_modules) & test_modules == set()
