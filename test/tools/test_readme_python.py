"""
Every ``python`` block of README.md runs as it is written.

Each block runs in a fresh folder that holds what the README's examples take as given: a
rosbag2 bag ``session_bag/`` (MCAP, written here with ``rosbags``) with the shoulder
joint on ``/joint_states`` and an excitation for each muscle of the default preset.
"""

import math
import os
import re
import subprocess
import sys

import pytest
from support import BagWriter, JOINT, ROOT


def python_blocks(text: str) -> list:
    """Return the text of every fenced block opened by a python info string."""
    return re.findall(r'^```python[ \t]*\n(.*?)^```[ \t]*$', text, flags=re.M | re.S)


def write_session_bag(path: str, n: int = 200, rate: float = 100.0) -> None:
    """Write an abduction over 2 s at 100 Hz with an excitation, as a recorder would."""
    with BagWriter(path) as bag:
        for k in range(n):
            ns = 10**9 + int(round(k * 1e9 / rate))
            for m in ('middle_deltoid', 'supraspinatus'):  # the default preset's muscles
                bag.float64(f'/{m}/excitation', ns - 1000, 0.3)
            bag.joint_state(ns, [JOINT], [0.7 - 0.6 * math.cos(2 * math.pi * 0.5 * k / rate)])


def readme_blocks() -> list:
    with open(os.path.join(ROOT, 'README.md'), encoding='utf-8') as fh:
        return python_blocks(fh.read())


def test_the_readme_has_python_examples():
    blocks = readme_blocks()
    assert blocks and all('import' in b for b in blocks)


def test_block_finder_reads_fences():
    text = 'a\n```python\nx = 1\n```\n```bash\nls\n```\n```python\ny = 2\n```\n'
    assert python_blocks(text) == ['x = 1\n', 'y = 2\n']


@pytest.mark.parametrize('k', range(len(readme_blocks())))
def test_readme_python_block_runs(tmp_path, k):
    block = readme_blocks()[k]
    write_session_bag(str(tmp_path / 'session_bag'))
    (tmp_path / 'example.py').write_text(block, encoding='utf-8')
    env = dict(os.environ)
    env['PYTHONPATH'] = ROOT + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH') else '')
    r = subprocess.run([sys.executable, 'example.py'], cwd=tmp_path, capture_output=True,
                       text=True, timeout=600, env=env)
    assert r.returncode == 0, f'README python block {k + 1}:\n{block}\n{r.stderr[-3000:]}'
    assert r.stdout.strip(), f'README python block {k + 1} printed nothing'
