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


@pytest.mark.parametrize('width', [1280, 1920])
def test_console_loads_offline_draws_and_jumps_to_an_event(console, planted, tmp_path, width):
    url, _ = console
    res = planted[0]
    with Browser(width, 1000) as b:
        b.open(url)
        _ready(b)
        time.sleep(0.5)  # the player's time messages
        assert b.console_errors() == []
        assert all(u.startswith('http://127.0.0.1:') for u in b.requests()), b.requests()
        plots = b.evaluate(
            "[...document.querySelectorAll('div.plot')].map(p => [p.dataset.kind,"
            " p.querySelectorAll('.xtick text').length, p.querySelectorAll('.legendtext').length])"
        )
        assert len(plots) >= 5
        assert all(x >= 4 for _, x, _ in plots), plots
        assert all(n >= 2 for k, _, n in plots if k == 'series'), plots  # legends
        # nothing clipped: no horizontal scrollbar, the readout's values in view with units
        width_px, inner = b.evaluate('[document.documentElement.scrollWidth, window.innerWidth]')
        assert width_px <= inner
        cells = b.evaluate(
            "[...document.querySelectorAll('#readout td.n')].map(c => [c.textContent,"
            ' c.getBoundingClientRect().right <= window.innerWidth])'
        )
        assert len(cells) >= 10 and all(inside for _, inside in cells), cells
        assert any(text.endswith(' deg') for text, _ in cells), cells
        labels = b.evaluate("[...document.querySelectorAll('#readout tr')].map(r => r.textContent)")
        assert len(labels) == len(set(labels))  # no doubled label
        rows = b.evaluate("[...document.querySelectorAll('tr.event')].map(r => +r.dataset.t)")
        assert len(rows) == len(res.events)
        # click the bias step's row: the cursor goes there and every plot narrows about it
        target = next(i for i, e in enumerate(res.events) if e.kind == 'bias_step')
        b.evaluate(f"document.querySelectorAll('tr.event')[{target}].click()")
        time.sleep(0.5)
        t_event = (res.events[target].start_ns - res.fi.t_ns[0]) * 1e-9
        assert abs(float(b.evaluate("document.getElementById('cursor').value")) - t_event) < 0.2
        t_ms = res.events[target].start_ns * 1e-6
        for a, z in b.evaluate('MarmottePlots.plots.map(p => MarmottePlots.shown(p))'):
            assert a <= t_ms <= z and z - a <= 121e3
        assert b.evaluate("document.getElementById('playback').textContent").endswith(' s')
        assert 'Foxglove' in b.evaluate("document.getElementById('state').textContent")
        shot = b.screenshot(tmp_path / f'console-{width}.png')
        print(f'\nconsole screenshot: {shot}')
        assert b.console_errors() == []


def test_console_serves_nothing_else(console):
    import urllib.error
    import urllib.request

    url, _ = console
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(url + '../../etc/passwd')
    assert err.value.code == 404


def test_the_cursor_follows_a_playing_player(planted):
    chromium_path()
    replay_dir = Path(planted[2]['summary']).parent
    player = Player(load_recording(serve_paths(replay_dir)), port=0, speed=50.0, playing=True)
    server = ConsoleServer(replay_dir, '127.0.0.1', 0, player.port)
    try:
        with Browser(1280, 900) as b:
            b.open(f'http://127.0.0.1:{server.port}/')
            _ready(b)
            seen = []
            for _ in range(30):
                time.sleep(0.2)
                seen.append(float(b.evaluate("document.getElementById('cursor').value")))
            assert seen[-1] > seen[len(seen) // 2] > 0  # moving with the playback
            b.evaluate("document.getElementById('follow').click()")  # unticked: it stays
            time.sleep(0.6)
            held = float(b.evaluate("document.getElementById('cursor').value"))
            time.sleep(1.0)
            assert float(b.evaluate("document.getElementById('cursor').value")) == held
            assert b.console_errors() == []
    finally:
        server.close()
        player.close()
