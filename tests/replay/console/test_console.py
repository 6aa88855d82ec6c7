"""The web console of ``marmotte serve`` in headless Chromium: offline, plots drawn, events jump.

The page is served by the console's own HTTP server with the WebSocket player beside it; the
test clicks an event and checks that the timeline moved there, and keeps a screenshot.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from replay.console.console_page import ConsoleServer
from replay.console.pass_server import Player, load_recording, serve_paths
from tests.headless_browser import Browser, chromium_path

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def console(planted):
    chromium_path()
    replay_dir = Path(planted[2]['summary']).parent
    player = Player(load_recording(serve_paths(replay_dir)), port=0)
    server = ConsoleServer(replay_dir, '127.0.0.1', 0, player.port)
    yield f'http://127.0.0.1:{server.port}/', player
    server.close()
    player.close()


def _ready(browser: Browser, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if browser.evaluate('document.body.dataset.ready') == '1':
            return
        time.sleep(0.2)
    raise TimeoutError(browser.evaluate("document.getElementById('summary').textContent"))


def test_console_loads_offline_draws_and_jumps_to_an_event(console, planted, tmp_path):
    url, _ = console
    res = planted[0]
    with Browser(1400, 1000) as b:
        b.open(url)
        _ready(b)
        time.sleep(0.5)  # the player's time messages
        assert b.console_errors() == []
        assert all(u.startswith('http://127.0.0.1:') for u in b.requests()), b.requests()
        plots = b.evaluate(
            "[...document.querySelectorAll('svg.plot')].map(s => s.querySelectorAll('polyline').length)"
        )
        assert len(plots) >= 5 and min(plots) >= 1
        rows = b.evaluate("[...document.querySelectorAll('tr.event')].map(r => +r.dataset.t)")
        assert len(rows) == len(res.events)
        # click the bias step's row: the cursor goes there and the view narrows about it
        target = next(i for i, e in enumerate(res.events) if e.kind == 'bias_step')
        b.evaluate(f"document.querySelectorAll('tr.event')[{target}].click()")
        t_event = (res.events[target].start_ns - res.fi.t_ns[0]) * 1e-9
        assert abs(float(b.evaluate("document.getElementById('cursor').value")) - t_event) < 0.2
        view = b.evaluate('view')
        assert view[0] <= t_event <= view[1] and view[1] - view[0] <= 121
        assert b.evaluate("document.getElementById('playback').textContent").endswith(' s')
        shot = b.screenshot(tmp_path / 'console.png')
        print(f'\nconsole screenshot: {shot}')
        assert b.console_errors() == []


def test_console_serves_nothing_else(console):
    import urllib.error
    import urllib.request

    url, _ = console
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(url + '../../etc/passwd')
    assert err.value.code == 404
