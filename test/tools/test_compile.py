"""
``python -m thickwrap_ros compile``: every kernel compiled ahead, and the node's first start.

Each run gets an empty numba cache of its own (``NUMBA_CACHE_DIR``), as on a fresh install.
"""

import os
import subprocess
import sys

import pytest

from support import LIB, ROOT
from thickwrap_ros.solver import jit


pytestmark = pytest.mark.skipif(not jit.JIT, reason='numba is not installed')


def compile_in(cache, cwd=ROOT):
    return subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', 'compile'],
        env=dict(os.environ, NUMBA_CACHE_DIR=str(cache)), cwd=cwd,
        capture_output=True, text=True, timeout=1800,
    )


def test_compile_fills_an_empty_cache_with_every_kernel_then_does_nothing(tmp_path):
    first = compile_in(tmp_path)
    assert first.returncode == 0, first.stderr
    # every kernel of the package was compiled by the warm-up, and written to the cache
    assert 'solver kernels: compiled ' in first.stderr
    compiled, total = first.stderr.split('compiled ')[1].split(' in ')[0].split(' of ')
    assert compiled == total and int(total) >= 20, first.stderr
    assert any(f.endswith('.nbi') for _, _, files in os.walk(tmp_path) for f in files)
    again = compile_in(tmp_path)
    assert again.returncode == 0 and f'all {total} up to date' in again.stderr, again.stderr


def test_the_warm_up_reaches_every_kernel(tmp_path):
    # the list of kernels is the package's own: a kernel the warm-up misses would be
    # compiled on a user's first sample
    code = (
        'from thickwrap_ros.model import presets as config\n'
        'from thickwrap_ros.tools import compile as c\n'
        'from thickwrap_ros.solver import jit, kernels\n'
        'import os\n'
        'kernels.load()\n'
        'n = len(jit.KERNELS)\n'
        'assert len(jit.uncached()) == n >= 20, n\n'
        'c.warm_up(os.path.dirname(config.default_config_path()))\n'
        'print(n, jit.uncached())\n'
    )
    r = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True,
                       env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path)), timeout=1800)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split(' ', 1)[1].strip() == '[]', r.stdout


@pytest.mark.dds
def test_the_node_says_when_it_must_compile(tmp_path):
    node = os.path.join(LIB, 'thickwrap_node')

    def first_lines(cache):
        proc = subprocess.Popen(
            [node, '--ros-args', '-p', "rrd_path:=''"],
            env=dict(os.environ, NUMBA_CACHE_DIR=str(cache)),
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )
        lines = []
        for line in proc.stdout:  # up to the node's ready line (or its exit)
            lines.append(line)
            if 'ready:' in line:
                break
        proc.send_signal(2)
        proc.communicate(timeout=60)
        return ''.join(lines)

    cold = first_lines(tmp_path / 'cold')
    assert 'ready:' in cold, cold
    said = [x for x in cold.splitlines() if 'compiling solver kernels' in x]
    assert len(said) == 1 and '[INFO]' in said[0] and 'first start after an install' in said[0]
    assert cold.index('compiling solver kernels') < cold.index('ready:')
    # once compiled (here by that start), nothing is said
    warm = first_lines(tmp_path / 'cold')
    assert 'ready:' in warm and 'compiling solver kernels' not in warm, warm


def test_setup_compiled_for_the_installed_tree():
    # the executables import the installed package, not the sources: scripts/setup.sh
    # compiled that one, in its own cache beside the installed modules
    env = {k: v for k, v in os.environ.items() if k != 'NUMBA_CACHE_DIR'}
    r = subprocess.run([sys.executable, '-m', 'thickwrap_ros', 'compile'], env=env,
                       cwd=os.path.join(ROOT, 'install'), capture_output=True, text=True,
                       timeout=1800)
    assert r.returncode == 0, r.stderr
    installed = os.path.join(ROOT, 'install', 'thickwrap_ros', 'lib')
    assert 'up to date' in r.stderr and installed in r.stderr, r.stderr


def test_a_change_to_any_solver_module_recompiles_every_kernel(tmp_path):
    # numba checks a kernel against its own file only, but a kernel bakes in the kernels
    # and constants of other modules: each cache entry carries the whole package's digest
    import shutil

    from thickwrap_ros.solver import kernels

    kernels.load()
    assert len(jit.KERNELS) >= 20
    folder = tmp_path / 'solver'
    shutil.copytree(os.path.dirname(jit.__file__), folder,
                    ignore=shutil.ignore_patterns('__pycache__'))
    before = jit.sources_stamp(str(folder))
    assert before == jit.SOURCES_STAMP
    with open(folder / 'outer.py', 'a', encoding='utf-8') as fh:  # a module without kernels
        fh.write('# changed\n')
    assert jit.sources_stamp(str(folder)) != before
    for kernel in jit.KERNELS:
        assert kernel._cache._cache_file._source_stamp[1] == jit.SOURCES_STAMP, jit.name(kernel)
