"""
The manifest against the code.

Every module the package imports has a depend entry in package.xml, found through an
explicit module -> rosdep key mapping; the modules that have no rosdep key are listed in
an explicit allow-list. The license agrees across package.xml, setup.py and LICENSE.
"""

import ast
import os
import sys
import xml.etree.ElementTree as ElementTree

import pytest
from support import ROOT


PACKAGE = 'thickwrap_ros'
#: Where the code that runs on a user's machine lives, and where the tests live.
RUNTIME_DIRS = ('thickwrap_ros', 'launch')
TEST_DIRS = ('test',)

#: Top-level module -> rosdep key: a ROS package of the Jazzy distribution, or a key of
#: rosdep's python.yaml (checked there: each of these has a Debian and an Ubuntu entry).
ROSDEP_KEYS = {
    'ament_flake8': 'ament_flake8',
    'ament_index_python': 'ament_index_python',
    'ament_pep257': 'ament_pep257',
    'diagnostic_msgs': 'diagnostic_msgs',
    'geometry_msgs': 'geometry_msgs',
    'hypothesis': 'python3-hypothesis',
    'launch': 'launch',
    'launch_ros': 'launch_ros',
    'matplotlib': 'python3-matplotlib',
    'numba': 'python3-numba',
    'numpy': 'python3-numpy',
    'pytest': 'python3-pytest',
    'rosgraph_msgs': 'rosgraph_msgs',
    'rcl_interfaces': 'rcl_interfaces',
    'rclpy': 'rclpy',
    'rosbags': 'python3-rosbags-pip',  # rosdep installs it with pip
    'scipy': 'python3-scipy',
    'sensor_msgs': 'sensor_msgs',
    'std_msgs': 'std_msgs',
    'tqdm': 'python3-tqdm',
    'thickwrap_msgs': 'thickwrap_msgs',
    'visualization_msgs': 'visualization_msgs',
    'yaml': 'python3-yaml',
}

#: Modules with no rosdep key, installed with pip: module -> pip distribution. Each is
#: named in the README's "Dependencies" section and in a requirements file. (opensim has
#: no rosdep key either; it goes here when the code imports it.)
PIP_ONLY = {
    'lz4': 'lz4',
    'mcap': 'mcap',
    'mujoco': 'mujoco',
    'opensim': 'opensim',
    'pyarrow': 'pyarrow',
    'rerun': 'rerun-sdk',
    'zstandard': 'zstandard',
}
#: Optional pip-only modules, each in a requirements file of its own (mujoco: a test
#: dependency that ``bench`` also times beside the 3-D solver when it is installed).
OPTIONAL_REQUIREMENTS = {'opensim': 'requirements-opensim.txt', 'mujoco': 'requirements-dev.txt'}

#: package.xml tags that make a key available when the code runs, and when the tests run.
EXEC_TAGS = ('depend', 'exec_depend')
TEST_TAGS = EXEC_TAGS + ('test_depend',)


def imported_modules(source, filename='<source>'):
    """
    Return the top-level names of the non-stdlib modules ``source`` imports.

    Counts ``import a.b``, ``from a.b import c`` and ``__import__('a')`` /
    ``importlib.import_module('a')`` with a literal name, at any depth (imports inside
    functions and ``try`` blocks count too). Relative imports and the package itself are
    left out.
    """
    names = set()
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and (
                (isinstance(node.func, ast.Name) and node.func.id == '__import__')
                or (isinstance(node.func, ast.Attribute) and node.func.attr == 'import_module')
            )
        ):
            names.add(node.args[0].value)
    top = {n.split('.')[0] for n in names}
    return {n for n in top if n not in sys.stdlib_module_names and n != PACKAGE}


def imports_under(dirs):
    """Return {module: files importing it} for the Python files under ``dirs`` of ROOT."""
    found = {}
    for d in dirs:
        # a helper beside the file or at the top of the tree (test/support.py) is no dependency
        top = {f[:-3] for f in os.listdir(os.path.join(ROOT, d)) if f.endswith('.py')}
        for base, subdirs, files in os.walk(os.path.join(ROOT, d)):
            subdirs[:] = [s for s in subdirs if s != '__pycache__']
            own = top | {f[:-3] for f in files if f.endswith('.py')}
            for f in files:
                if not f.endswith('.py'):
                    continue
                path = os.path.join(base, f)
                with open(path, encoding='utf-8') as fh:
                    mods = imported_modules(fh.read(), path) - own
                for m in mods:
                    found.setdefault(m, set()).add(os.path.relpath(path, ROOT))
    return found


def declared_keys(manifest, tags):
    """Return the keys of package.xml (given as text) under ``tags``."""
    root = ElementTree.fromstring(manifest)
    return {el.text.strip() for tag in tags for el in root.findall(tag)}


def missing_depends(imports, declared, tag):
    """
    Return one message per imported module without a usable depend entry.

    ``imports`` maps a module to the files importing it; ``declared`` is the set of keys
    the manifest makes available; ``tag`` is the tag to suggest.
    """
    problems = []
    for mod in sorted(imports):
        where = ', '.join(sorted(imports[mod]))
        if mod in PIP_ONLY:
            continue
        key = ROSDEP_KEYS.get(mod)
        if key is None:
            problems.append(
                f'{mod} (imported by {where}) is neither in ROSDEP_KEYS nor in PIP_ONLY of '
                'test/test_packaging.py: find its rosdep key, or document it as pip-only'
            )
        elif key not in declared:
            problems.append(
                f'{mod} (imported by {where}) needs <{tag}>{key}</{tag}> in package.xml'
            )
    return problems


def _read(*parts):
    with open(os.path.join(ROOT, *parts), encoding='utf-8') as fh:
        return fh.read()


@pytest.fixture(scope='module')
def manifest():
    return _read('package.xml')


# the checker itself, on synthetic sources


def test_checker_finds_every_kind_of_import():
    src = (
        'import os\n'
        'import numpy as np\n'
        'from scipy.optimize import newton\n'
        'from . import sibling\n'
        'from thickwrap_ros.solver import wrap\n'
        'import thickwrap_ros\n'
        'def f():\n'
        '    try:\n'
        '        import numba\n'
        '    except ImportError:\n'
        '        pass\n'
        '    return __import__("yaml"), importlib.import_module("rerun.chunk")\n'
    )
    assert imported_modules(src) == {'numpy', 'scipy', 'numba', 'yaml', 'rerun'}


def test_checker_reports_an_import_without_a_depend():
    imports = {'numpy': {'a.py'}, 'scipy': {'b.py'}}
    problems = missing_depends(imports, {'python3-numpy'}, 'exec_depend')
    assert problems == ['scipy (imported by b.py) needs <exec_depend>python3-scipy</exec_depend> '
                        'in package.xml']


def test_checker_reports_a_module_it_has_no_key_for():
    problems = missing_depends({'requests': {'a.py'}}, set(ROSDEP_KEYS.values()), 'exec_depend')
    assert len(problems) == 1 and problems[0].startswith('requests (imported by a.py) is neither')


def test_checker_lets_pip_only_modules_through():
    assert missing_depends({m: {'a.py'} for m in PIP_ONLY}, set(), 'exec_depend') == []


def test_checker_fails_on_a_new_runtime_import(manifest):
    # a module added to the real tree with an import that package.xml does not declare
    declared = declared_keys(manifest, EXEC_TAGS)
    imports = imports_under(RUNTIME_DIRS)
    imports.setdefault('networkx', set()).add('thickwrap_ros/new_module.py')
    problems = missing_depends(imports, declared, 'exec_depend')
    assert [p for p in problems if p.startswith('networkx')] and len(problems) == 1


# the real tree


def test_manifest_is_format_3_ament_python(manifest):
    root = ElementTree.fromstring(manifest)
    assert root.get('format') == '3'
    assert root.find('name').text == PACKAGE
    assert root.find('export/build_type').text == 'ament_python'


def test_every_runtime_import_has_an_exec_depend(manifest):
    problems = missing_depends(imports_under(RUNTIME_DIRS), declared_keys(manifest, EXEC_TAGS),
                               'exec_depend')
    assert not problems, '\n'.join(problems)


def test_every_test_import_has_a_depend(manifest):
    problems = missing_depends(imports_under(TEST_DIRS), declared_keys(manifest, TEST_TAGS),
                               'test_depend')
    assert not problems, '\n'.join(problems)


def test_every_depend_is_used(manifest):
    runtime = {ROSDEP_KEYS.get(m) for m in imports_under(RUNTIME_DIRS)}
    tests = {ROSDEP_KEYS.get(m) for m in imports_under(TEST_DIRS)}
    unused = sorted(declared_keys(manifest, EXEC_TAGS) - runtime)
    unused += sorted(declared_keys(manifest, ('test_depend',)) - tests)
    assert not unused, f'package.xml declares keys nothing imports: {unused}'


def test_pip_only_modules_are_documented_and_required():
    readme = _read('README.md')
    deps = readme.split('## Dependencies', 1)
    assert len(deps) == 2, 'README.md has no "## Dependencies" section'
    section = deps[1].split('\n## ', 1)[0]
    runtime_imports = imports_under(RUNTIME_DIRS)
    used = set(runtime_imports) | set(imports_under(TEST_DIRS))
    for mod, dist in PIP_ONLY.items():
        assert mod in used, f'{mod} is in PIP_ONLY but nothing imports it'
        assert f'`{dist}`' in section, f'README "Dependencies" does not name `{dist}`'
        reqs = OPTIONAL_REQUIREMENTS.get(mod) or (
            'requirements.txt' if mod in runtime_imports else 'requirements-dev.txt'
        )
        lines = [ln.split('#')[0].strip() for ln in _read(reqs).splitlines()]
        assert any(ln.startswith(dist) for ln in lines), f'{reqs} does not list {dist}'


def _setup_kwargs():
    tree = ast.parse(_read('setup.py'))
    consts = {
        t.id: n.value.value
        for n in tree.body
        if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant)
        for t in n.targets
        if isinstance(t, ast.Name)
    }
    call = next(
        n for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, 'id', None) == 'setup'
    )
    out = {}
    for kw in call.keywords:
        if isinstance(kw.value, ast.Constant):
            out[kw.arg] = kw.value.value
        elif isinstance(kw.value, ast.Name) and kw.value.id in consts:
            out[kw.arg] = consts[kw.value.id]
    return out


def test_setup_py_agrees_with_package_xml(manifest):
    root = ElementTree.fromstring(manifest)
    setup = _setup_kwargs()
    assert setup['name'] == root.find('name').text
    assert setup['version'] == root.find('version').text
    assert setup['license'] == root.find('license').text
    assert setup['maintainer'] == root.find('maintainer').text
    assert setup['maintainer_email'] == root.find('maintainer').get('email')


def test_license_file_is_the_apache_2_text(manifest):
    assert ElementTree.fromstring(manifest).find('license').text == 'Apache-2.0'
    msgs = ElementTree.fromstring(_read('msg_defs', 'thickwrap_msgs', 'package.xml'))
    assert msgs.find('license').text == 'Apache-2.0'
    text = _read('LICENSE')
    words = ' '.join(text.split())
    assert words.startswith('Apache License Version 2.0, January 2004')
    sections = [
        '1. Definitions.',
        '2. Grant of Copyright License.',
        '3. Grant of Patent License.',
        '4. Redistribution.',
        '5. Submission of Contributions.',
        '6. Trademarks.',
        '7. Disclaimer of Warranty.',
        '8. Limitation of Liability.',
        '9. Accepting Warranty or Additional Liability.',
        'END OF TERMS AND CONDITIONS',
    ]
    at = [words.find(s) for s in sections]
    assert -1 not in at and at == sorted(at), 'LICENSE lacks sections of the Apache-2.0 text'
