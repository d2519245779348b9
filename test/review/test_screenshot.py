"""
``scripts/screenshot_rrd.py`` writes a PNG only of the recording's own views.

The decision from the captures (``Watch``) on made-up images; the script against a viewer
that serves no recording (a file Rerun cannot read: its welcome page stays), which must
exit 1 and write nothing; and against a small recording of the review logger, which must
exit 0 with the PNG. The last two start ``rerun --serve-web`` and headless Chromium with
software WebGL: about 70 s and, on a quiet machine, 40 to 60 s (the views took 25 to 40 s
to settle there; the limit is the script's default of 600 s).
"""

import importlib.util
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from support import ROOT


SCRIPT = os.path.join(ROOT, 'scripts', 'screenshot_rrd.py')
needs_chromium = pytest.mark.skipif(
    shutil.which('chromium') is None and shutil.which('chromium-browser') is None,
    reason='chromium is not installed (scripts/test.sh installs it with apt-get)',
)


def load_script():
    spec = importlib.util.spec_from_file_location('screenshot_rrd', SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def page(red_rows=0, grey=(248, 248, 248)):
    """Return a 200 x 300 capture: a light page, a blue bar and ``red_rows`` rows of red."""
    img = np.empty((200, 300, 3), dtype=np.int16)
    img[:] = grey
    img[10:20, 5:60] = (40, 110, 220)  # the welcome page's highlighted entry
    img[100:100 + red_rows, 20:280] = (220, 50, 50)
    return img


def test_watch_waits_for_the_muscle_colour_and_a_settled_layout():
    sr = load_script()
    from thickwrap_ros.review.colours import COLOURS

    # the welcome page: never, however often it is captured
    w = sr.Watch(COLOURS[0])
    assert not any(w.add(page()) for _ in range(10))
    assert not w.views_seen and 'welcome' in w.failure('x.rrd', 60, 10)
    # views drawn: only once SETTLED_CAPTURES captures in a row agree
    w = sr.Watch(COLOURS[0])
    views = page(red_rows=4)  # 1040 of 60000 pixels, above VIEW_FRACTION
    assert sr.colour_fraction(views, COLOURS[0]) > sr.VIEW_FRACTION
    results = [w.add(views.copy()) for _ in range(sr.SETTLED_CAPTURES)]
    assert results == [False] * (sr.SETTLED_CAPTURES - 1) + [True]
    # a layout that still changes (the axes rescale) starts the count again
    w = sr.Watch(COLOURS[0])
    assert not w.add(page(red_rows=4)) and not w.add(page(red_rows=4))
    assert not w.add(page(red_rows=8))  # 1040 more pixels differ: not alike
    assert not w.add(page(red_rows=8))
    assert w.add(page(red_rows=8))
    # too little of the colour (the red of an error icon) is not the views
    w = sr.Watch(COLOURS[0])
    icon = page()
    icon[50:53, 50:53] = COLOURS[0]
    assert not any(w.add(icon) for _ in range(5)) and not w.views_seen
    # views that never settle are told apart from views that never came
    w = sr.Watch(COLOURS[0])
    for k in range(6):
        assert not w.add(page(red_rows=4 + 4 * (k % 2)))
    assert w.views_seen and 'did not settle' in w.failure('x.rrd', 60, 6)


def run_script(*args, timeout):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


@needs_chromium
def test_a_file_the_viewer_cannot_read_gives_no_png(tmp_path):
    rrd = tmp_path / 'unreadable.rrd'
    rrd.write_bytes(np.random.default_rng(3).bytes(100_000))
    png = tmp_path / 'shot.png'
    r = run_script(str(rrd), str(png), '--wait', '60', timeout=600)
    assert r.returncode == 1, r.stdout + r.stderr
    assert 'showed no views' in r.stderr and 'no PNG written' in r.stderr
    assert 'wrote' not in r.stdout
    assert not png.exists() and not [p for p in os.listdir(tmp_path) if p.endswith('.png')]


@needs_chromium
def test_a_recording_gives_its_png(tmp_path):
    """The positive case: a recording of the review logger (--synthetic), default limit."""
    rrd = tmp_path / 'review.rrd'
    png = tmp_path / 'review.png'
    r = run_script('--synthetic', str(rrd), str(png), timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f'wrote {png}' in r.stdout
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    sr = load_script()
    from thickwrap_ros.review.colours import COLOURS

    assert sr.colour_fraction(sr.decode(png.read_bytes()), COLOURS[0]) > sr.VIEW_FRACTION
