#!/usr/bin/env python3
"""
Screenshot of a recording in Rerun's web viewer, as a user sees it, in headless Chromium.

    python scripts/screenshot_rrd.py out/shoulder_demo.rrd docs/review.png [--wait 600]
    python scripts/screenshot_rrd.py --synthetic out/review_demo.rrd docs/review.png

Serves FILE.rrd with ``rerun --serve-web --web-viewer-port P --port G FILE.rrd``, opens
``http://127.0.0.1:P/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3AG%2Fproxy`` in headless Chromium
(software WebGL2/WebGPU through SwiftShader), and captures the page over the DevTools
protocol (``Page.captureScreenshot``) every ``--poll`` seconds. The viewer is a WebGL
canvas, so the page's DOM does not tell when it has drawn; the captures do:

- the recording's views are up when at least ``VIEW_FRACTION`` of the pixels have the
  first muscle's colour (``thickwrap_ros.review.logger.COLOURS[0]``, the outline and the
  series of the first muscle), which Rerun's welcome page and its loading screens lack;
- they have settled when ``SETTLED_CAPTURES`` consecutive captures with the views differ
  in at most ``CHANGED_FRACTION`` of their pixels (the axes rescale while data comes in).

Then the last capture is written to the PNG. If that does not happen within ``--wait``
seconds (a file the viewer cannot read leaves its welcome page up), the script exits 1
with the reason and the last lines Rerun logged, and writes no PNG. Loading took 20 to
60 s on a quiet 2-core machine with software rendering, and 150 s or more on a busy one.

``--synthetic`` first records FILE.rrd with the review logger from a solver run over
abduction cycles of the configured muscle (``thickwrap_ros.review.demo``): the first one
goes past the valid range, so that status changes show, and the recording ends with the arm
at 52 degrees on its way up.

Needs ``chromium`` (Debian: ``apt-get install -y chromium``), ``websocket-client`` and
``pillow`` (requirements-dev.txt). Run it in ``source scripts/env.sh``.
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHROMIUM_FLAGS = (
    '--headless=new',
    '--no-sandbox',
    '--use-angle=swiftshader',
    '--enable-unsafe-swiftshader',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-sync',
    '--no-first-run',
    '--hide-scrollbars',
)
#: Share of a capture's pixels in the first muscle's colour from which the recording's views
#: count as shown: one muscle's outline and series cover about 0.7 to 1.2 % of a
#: 1600 x 1000 capture, Rerun's welcome, loading and error pages none.
VIEW_FRACTION = 0.002
#: Largest difference in any channel [0..255] of a pixel that still counts as a colour.
COLOUR_TOLERANCE = 24
#: Consecutive captures with the views, each alike the one before, that count as settled.
SETTLED_CAPTURES = 3
#: Largest share of pixels that may differ between two captures that count as alike (the
#: axes rescaling while data comes in changes 0.5 to 5 %).
CHANGED_FRACTION = 0.001
ANSI = re.compile(r'\x1b\[[0-9;]*m')


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def wait_http(url: str, timeout: float) -> bytes:
    end = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2.0) as r:
                return r.read()
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.3)


def record_synthetic(path: str) -> None:
    sys.path.insert(0, ROOT)
    from thickwrap_ros.model.presets import load_muscles
    from thickwrap_ros.review.logger import RerunLogger
    from thickwrap_ros.review.demo import abduction_samples, feed

    cfg = load_muscles()[0]
    movement = abduction_samples(cfg, rate_hz=1000.0, cycles=2.3, top_deg=(103.0, 80.0),
                                 t0=1.7e9)
    if os.path.exists(path):
        os.remove(path)
    log = RerunLogger(path, [cfg])
    feed(log, cfg.name, movement)
    log.close()
    if log.path != path:
        raise SystemExit(f'recorded to {log.path}, not {path}')
    print(f'recorded {path}: {len(movement.samples)} samples, {len(movement.contours)} contours')


class DevTools:
    """A minimal DevTools-protocol client over one page's websocket."""

    def __init__(self, ws_url: str):
        import websocket  # websocket-client

        self.ws = websocket.create_connection(ws_url, timeout=120, suppress_origin=True)
        self.next_id = 0

    def call(self, method: str, **params):
        import websocket

        self.next_id += 1
        mid = self.next_id
        try:
            self.ws.send(json.dumps({'id': mid, 'method': method, 'params': params}))
            while True:
                msg = json.loads(self.ws.recv())
                if msg.get('id') == mid:
                    break
        except websocket.WebSocketException as exc:
            raise NoViews(f'chromium did not answer {method} ({type(exc).__name__}: {exc})')
        if 'error' in msg:
            raise NoViews(f'chromium refused {method}: {msg["error"]}')
        return msg.get('result', {})

    def close(self):
        self.ws.close()


class NoViews(RuntimeError):
    """The viewer did not show the recording's views, settled, within the limit."""


def decode(png: bytes) -> np.ndarray:
    """Return a PNG's pixels as an (h, w, 3) int16 array."""
    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert('RGB'), dtype=np.int16)


def colour_fraction(img: np.ndarray, colour) -> float:
    """Share of the pixels within COLOUR_TOLERANCE of ``colour`` in every channel."""
    near = np.abs(img - np.asarray(colour, dtype=np.int16)).max(axis=2) <= COLOUR_TOLERANCE
    return float(near.mean())


def changed_fraction(a: np.ndarray, b: np.ndarray) -> float:
    """Share of the pixels that differ by more than COLOUR_TOLERANCE in a channel."""
    if a.shape != b.shape:
        return 1.0
    return float((np.abs(a - b).max(axis=2) > COLOUR_TOLERANCE).mean())


class Watch:
    """
    Decide from successive captures when the recording's views are up and settled.

    ``add(img)`` is True once the last ``settled`` captures all have at least
    VIEW_FRACTION of their pixels in ``colour`` and each differs from the one before in
    at most CHANGED_FRACTION of its pixels.
    """

    def __init__(self, colour, settled: int = SETTLED_CAPTURES):
        self.colour = tuple(colour)
        self.settled = settled
        self.run: list = []  # the last consecutive captures with the views, alike
        self.fraction = 0.0  # colour share of the last capture
        self.most = 0.0  # largest colour share so far
        self.views_seen = False

    def add(self, img: np.ndarray) -> bool:
        self.fraction = colour_fraction(img, self.colour)
        self.most = max(self.most, self.fraction)
        if self.fraction < VIEW_FRACTION:
            self.run = []
            return False
        self.views_seen = True
        if self.run and changed_fraction(self.run[-1], img) > CHANGED_FRACTION:
            self.run = []
        self.run = (self.run + [img])[-self.settled:]
        return len(self.run) >= self.settled

    def failure(self, rrd: str, wait_s: float, captures: int) -> str:
        """Say why there is no screenshot after ``wait_s`` seconds."""
        share = (
            f"at most {100 * self.most:.2f} % of the pixels in the first muscle's colour "
            f'rgb{self.colour}, {100 * VIEW_FRACTION:.2f} % needed'
        )
        if not self.views_seen:
            return (
                f'the viewer showed no views of {rrd} within {wait_s:g} s ({captures} '
                f'captures, {share}): it still shows its welcome or loading page, so it '
                'has not read a recording from the file; no PNG written'
            )
        return (
            f'the views of {rrd} did not settle within {wait_s:g} s ({captures} captures; '
            f'{SETTLED_CAPTURES} alike in a row needed): the viewer was still drawing; '
            'raise --wait; no PNG written'
        )


def _rerun_said(log_path: str, lines: int = 3) -> str:
    """Return the last warnings and errors of the rerun server's log, one line."""
    try:
        with open(log_path, encoding='utf-8', errors='replace') as fh:
            text = ANSI.sub('', fh.read())
    except OSError:
        return ''
    said = [ln.strip() for ln in text.splitlines() if ' ERROR ' in ln or ' WARN ' in ln]
    return '; '.join(said[-lines:])


def _write_png(png: str, data: bytes) -> None:
    d = os.path.dirname(os.path.abspath(png))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix='.screenshot.', suffix='.png', dir=d)
    try:
        with os.fdopen(fd, 'wb') as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # as a plain open() would create it
        os.replace(tmp, png)
    except BaseException:
        os.unlink(tmp)
        raise


def screenshot(
    rrd: str, png: str, wait_s: float, width: int, height: int, poll_s: float = 5.0
) -> float:
    """
    Capture ``rrd`` in the web viewer once its views have settled and write ``png``.

    Return the seconds from opening the page to the capture written; raise NoViews, and
    write nothing, when the views have not settled within ``wait_s`` seconds.
    """
    sys.path.insert(0, ROOT)
    from thickwrap_ros.review.colours import COLOURS

    rerun = shutil.which('rerun') or os.path.join(os.path.dirname(sys.executable), 'rerun')
    chromium = shutil.which('chromium') or shutil.which('chromium-browser')
    if not chromium:
        raise NoViews('chromium not found: apt-get install -y chromium')
    web, grpc, debug = free_port(), free_port(), free_port()
    procs = []
    profile = tempfile.mkdtemp(prefix='thickwrap-chromium-')
    log_path = os.path.join(profile, 'rerun.log')
    try:
        with open(log_path, 'wb') as log:
            server = subprocess.Popen(
                [rerun, '--serve-web', '--web-viewer-port', str(web), '--port', str(grpc),
                 rrd],
                stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                env={**os.environ, 'NO_COLOR': '1'},
            )  # fmt: skip
        procs.append(server)
        try:
            wait_http(f'http://127.0.0.1:{web}/', 60.0)
        except OSError as exc:
            raise NoViews(
                f'rerun --serve-web did not serve the viewer on port {web} within 60 s ({exc}); '
                f'{_rerun_said(log_path)}'
            ) from None
        proxy = urllib.parse.quote(f'rerun+http://localhost:{grpc}/proxy', safe='')
        page_url = f'http://127.0.0.1:{web}/?url={proxy}'
        procs.append(subprocess.Popen(
            [chromium, *CHROMIUM_FLAGS, f'--user-data-dir={profile}',
             f'--remote-debugging-port={debug}', f'--window-size={width},{height}',
             'about:blank'],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        ))
        try:
            targets = json.loads(wait_http(f'http://127.0.0.1:{debug}/json/list', 60.0))
        except OSError as exc:
            raise NoViews(f'chromium did not open its DevTools port within 60 s ({exc})') from None
        page = next(t for t in targets if t.get('type') == 'page')
        dt = DevTools(page['webSocketDebuggerUrl'])
        dt.call('Emulation.setDeviceMetricsOverride', width=width, height=height,
                deviceScaleFactor=1, mobile=False)
        dt.call('Page.enable')
        t0 = time.monotonic()
        deadline = t0 + wait_s
        dt.call('Page.navigate', url=page_url)
        print(f'loading {page_url}; waiting up to {wait_s:g} s for the views of {rrd}, '
              f'a capture every {poll_s:g} s', flush=True)
        watch = Watch(COLOURS[0])
        captures = 0
        while True:
            time.sleep(max(0.0, min(poll_s, deadline - time.monotonic())))
            if server.poll() is not None:
                raise NoViews(
                    f'rerun --serve-web exited with code {server.returncode} '
                    f'({_rerun_said(log_path)}); no PNG written'
                )
            data = base64.b64decode(dt.call('Page.captureScreenshot', format='png')['data'])
            captures += 1
            seen = watch.views_seen
            if watch.add(decode(data)):
                dt.close()
                _write_png(png, data)
                return time.monotonic() - t0
            if watch.views_seen and not seen:
                print(f'views up after {time.monotonic() - t0:.0f} s; waiting for them to '
                      'settle', flush=True)
            if time.monotonic() >= deadline:
                said = _rerun_said(log_path)
                raise NoViews(watch.failure(rrd, wait_s, captures)
                              + (f'; rerun said: {said}' if said else ''))
    finally:
        for p in reversed(procs):
            # each runs in a session of its own: end the whole group, since the `rerun`
            # entry point leaves its viewer binary running as a child
            try:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(timeout=10)
            except ProcessLookupError:
                pass
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        shutil.rmtree(profile, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('rrd', help='recording to show')
    ap.add_argument('png', help='screenshot to write')
    ap.add_argument('--wait', type=float, default=600.0,
                    help='longest wait for the views to appear and settle [s]')
    ap.add_argument('--poll', type=float, default=5.0, help='time between captures [s]')
    ap.add_argument('--width', type=int, default=1600)
    ap.add_argument('--height', type=int, default=1000)
    ap.add_argument('--synthetic', action='store_true',
                    help='record RRD first from a solver run over abduction cycles')
    a = ap.parse_args(argv)
    if a.wait <= 0 or a.poll <= 0:
        ap.error('--wait and --poll must be positive')
    if a.synthetic:
        record_synthetic(a.rrd)
    elif not os.path.exists(a.rrd):
        print(f'error: {a.rrd}: no such file', file=sys.stderr)
        return 1
    try:
        took = screenshot(a.rrd, a.png, a.wait, a.width, a.height, a.poll)
    except (NoViews, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    print(f'wrote {a.png}: the views settled {took:.0f} s after the page was opened')
    return 0


if __name__ == '__main__':
    sys.exit(main())
