"""A headless Chromium driven over the DevTools protocol, for the report and console tests.

It records what a user's browser would show an engineer reading a page: console errors,
uncaught exceptions, and every network request the page makes. The browser is Debian's
``chromium`` (``.ci/run`` installs it); without it the tests skip, unless
``MARMOTTE_REQUIRE_BROWSER=1`` (set by CI) turns the skip into a failure.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest

CHROMIUM_NAMES = ('chromium', 'chromium-browser', 'google-chrome')


def chromium_path() -> str:
    """The browser executable, or skip (fail under ``MARMOTTE_REQUIRE_BROWSER=1``)."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    if os.environ.get('MARMOTTE_REQUIRE_BROWSER') == '1':
        pytest.fail('MARMOTTE_REQUIRE_BROWSER=1 but no chromium on PATH')
    pytest.skip('no chromium on PATH (Debian: apt-get install chromium)')


class Browser:
    """One headless Chromium with one page, its console and its network log recorded."""

    def __init__(self, width: int = 1280, height: int = 900) -> None:
        from websockets.sync.client import connect

        self._profile = tempfile.mkdtemp(prefix='marmotte-chromium-')
        self._proc = subprocess.Popen(
            [
                chromium_path(),
                '--headless',
                '--no-sandbox',
                '--disable-gpu',
                '--no-first-run',
                '--disable-extensions',
                '--disable-sync',
                '--disable-default-apps',
                '--disable-component-update',
                '--disable-background-networking',
                '--allow-file-access-from-files',
                f'--window-size={width},{height}',
                f'--user-data-dir={self._profile}',
                '--remote-debugging-port=0',
                'about:blank',
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        url = self._devtools_url()
        self._stack = contextlib.ExitStack()
        self._ws = self._stack.enter_context(connect(url, max_size=None, open_timeout=30))
        self._id = 0
        self.events: list[dict[str, Any]] = []
        target = self.call('Target.createTarget', url='about:blank')['targetId']
        self._session = self.call('Target.attachToTarget', targetId=target, flatten=True)[
            'sessionId'
        ]
        for domain in ('Page', 'Runtime', 'Log', 'Network'):
            self.call(f'{domain}.enable', session=True)

    def _devtools_url(self) -> str:
        deadline = time.monotonic() + 30
        assert self._proc.stderr is not None
        seen = []
        while time.monotonic() < deadline:
            line = self._proc.stderr.readline()
            if not line:
                break
            seen.append(line)
            m = re.search(r'DevTools listening on (ws://\S+)', line)
            if m:
                return m.group(1)
        self.close()
        msg = 'chromium did not start: ' + ''.join(seen[-10:])
        raise RuntimeError(msg)

    def call(self, method: str, *, session: bool = False, **params: Any) -> dict[str, Any]:
        """Send one command and wait for its reply (events met meanwhile are kept)."""
        self._id += 1
        msg: dict[str, Any] = {'id': self._id, 'method': method, 'params': params}
        if session:
            msg['sessionId'] = self._session
        self._ws.send(json.dumps(msg))
        while True:
            reply = json.loads(self._ws.recv(timeout=60))
            if reply.get('id') == self._id:
                if 'error' in reply:
                    raise RuntimeError(f'{method}: {reply["error"]}')
                return reply.get('result', {})
            self.events.append(reply)

    def wait_for(self, method: str, timeout: float = 60.0) -> dict[str, Any]:
        """The first event ``method`` (already seen or to come)."""
        for ev in self.events:
            if ev.get('method') == method:
                return ev
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            ev = json.loads(self._ws.recv(timeout=max(deadline - time.monotonic(), 0.1)))
            self.events.append(ev)
            if ev.get('method') == method:
                return ev
        msg = f'no {method} within {timeout} s'
        raise TimeoutError(msg)

    def open(self, url: str) -> None:
        """Navigate and wait for the load event."""
        self.events.clear()
        self.call('Page.navigate', session=True, url=url)
        self.wait_for('Page.loadEventFired')

    def evaluate(self, expression: str) -> Any:
        """A JavaScript expression's value (JSON-serializable)."""
        out = self.call('Runtime.evaluate', session=True, expression=expression, returnByValue=True)
        if 'exceptionDetails' in out:
            raise RuntimeError(f'{expression}: {out["exceptionDetails"]}')
        return out['result'].get('value')

    def click(self, x: float, y: float) -> None:
        """A left click at viewport coordinates."""
        self.drag(x, y, x, y)

    def drag(self, x0: float, y0: float, x1: float, y1: float) -> None:
        """Press at (x0, y0), move, release at (x1, y1): viewport coordinates."""
        for kind, x, y in (
            ('mousePressed', x0, y0),
            ('mouseMoved', x1, y1),
            ('mouseReleased', x1, y1),
        ):
            self.call(
                'Input.dispatchMouseEvent', session=True, type=kind, x=x, y=y,
                button='left', buttons=1 if kind != 'mouseReleased' else 0, clickCount=1,
            )  # fmt: skip

    def screenshot(self, path: Path, *, full_page: bool = True) -> Path:
        """A PNG of the page (the whole page by default)."""
        params: dict[str, Any] = {'format': 'png', 'captureBeyondViewport': full_page}
        if full_page:
            w, h = self.evaluate(
                '[document.documentElement.scrollWidth, document.documentElement.scrollHeight]'
            )
            params['clip'] = {'x': 0, 'y': 0, 'width': w, 'height': h, 'scale': 1}
        data = self.call('Page.captureScreenshot', session=True, **params)['data']
        path.write_bytes(base64.b64decode(data))
        return path

    def console_errors(self) -> list[str]:
        """Uncaught exceptions, console.error calls and error log entries seen so far."""
        out = []
        for ev in self.events:
            m, p = ev.get('method'), ev.get('params', {})
            if m == 'Runtime.exceptionThrown':
                out.append(p['exceptionDetails'].get('exception', {}).get('description', str(p)))
            elif m == 'Runtime.consoleAPICalled' and p.get('type') in ('error', 'assert'):
                out.append(' '.join(str(a.get('value', a.get('description'))) for a in p['args']))
            elif m == 'Log.entryAdded' and p['entry'].get('level') == 'error':
                out.append(p['entry'].get('text', ''))
        return out

    def requests(self) -> list[str]:
        """URLs of every request the page made so far."""
        return [
            ev['params']['request']['url']
            for ev in self.events
            if ev.get('method') == 'Network.requestWillBeSent'
        ]

    def close(self) -> None:
        """Stop the browser and remove its profile."""
        stack = getattr(self, '_stack', None)
        if stack is not None:
            stack.close()
        self._proc.kill()
        self._proc.wait(timeout=30)
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
