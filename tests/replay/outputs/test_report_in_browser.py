"""``report.html`` in headless Chromium: offline, no console error, readable plots that move together.

A control page with a deliberate script error and a remote image proves the console and
network checks can fail.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from tests.headless_browser import Browser, chromium_path

pytestmark = pytest.mark.slow

# Per plot: id, kind, title, axis titles, tick label counts, legend entries, traces shown.
_PLOTS = """[...document.querySelectorAll('div.plot')].map(p => ({
  id: p.dataset.id, kind: p.dataset.kind,
  title: (p.querySelector('.gtitle') || {}).textContent || '',
  xtitle: (p.querySelector('.xtitle') || {}).textContent || '',
  ytitle: (p.querySelector('.ytitle') || {}).textContent || '',
  xticks: p.querySelectorAll('.xtick text').length, yticks: p.querySelectorAll('.ytick text').length,
  legend: p.querySelectorAll('.legendtext').length,
  traces: p._fullData.filter(t => t.showlegend !== false && t.visible === true).length,
}))"""

_SHOWN = 'MarmottePlots.plots.map(p => MarmottePlots.shown(p))'


@pytest.fixture(scope='module')
def browser():
    chromium_path()
    with Browser(width=1280, height=900) as b:
        yield b


def _open(browser: Browser, page: Path, timeout: float = 60.0) -> None:
    browser.open(page.as_uri())
    end = time.monotonic() + timeout
    while browser.evaluate('document.body.dataset.ready') != '1':
        assert time.monotonic() < end, browser.console_errors()
        time.sleep(0.1)


def test_control_page_errors_and_requests_are_caught(browser, tmp_path):
    page = tmp_path / 'control.html'
    page.write_text(
        '<!DOCTYPE html><html><body><img src="http://example.invalid/x.png">'
        '<script>console.error("control"); undefinedFunction();</script></body></html>'
    )
    browser.open(page.as_uri())
    errors = browser.console_errors()
    assert any('control' in e for e in errors)
    assert any('undefinedFunction' in e for e in errors)
    assert any(u.startswith('http://example.invalid') for u in browser.requests())


def test_report_loads_offline_and_every_plot_is_readable(browser, planted):
    report = Path(planted[2]['report'])
    _open(browser, report)
    assert browser.console_errors() == []
    assert browser.requests() == [report.as_uri()]  # the page itself, nothing else
    plots = browser.evaluate(_PLOTS)
    assert len(plots) >= 9
    for p in plots:
        assert p['title'] and p['xtitle'] == 'time (UTC)', p
        assert p['ytitle'], p
        if p['kind'] == 'series':
            assert '(' in p['ytitle'], p  # a unit
            assert p['xticks'] >= 4 and p['yticks'] >= 4, p
            if p['traces'] > 1:
                assert p['legend'] >= p['traces'], p
    width, inner = browser.evaluate('[document.documentElement.scrollWidth, window.innerWidth]')
    assert width <= inner  # no horizontal scrollbar


def test_gaps_are_breaks_in_the_plotted_data(browser, planted):
    """The sun sensor's eclipse and the tracker's exclusion cone: a NaN inside, no bridge."""
    res = planted[0]
    _open(browser, Path(planted[2]['report']))
    for o in res.expected_outages:
        a, b = o['start_ns'] * 1e-6, o['end_ns'] * 1e-6
        pid = f'innovation-{o["channel"]}'
        xs, ys = browser.evaluate(
            f'(() => {{const p = document.querySelector(\'div.plot[data-id="{pid}"]\');'
            " const t = p._fullData.find(t => t.name === 'accepted');"
            ' return [Array.from(t.x), Array.from(t.y, v => Number.isNaN(v) ? null : v)]})()'
        )
        inside = [y for x, y in zip(xs, ys, strict=True) if a + 1e3 < x < b - 1e3]
        assert None in inside, o  # the break
        assert all(y is None for y in inside), o  # and no reading drawn inside the outage
        # no line segment spans the outage: the points either side are separated by the break
        before = max(i for i, x in enumerate(xs) if x <= a + 1e3)
        assert any(y is None for y in ys[before : before + 3]), o


def test_a_drag_zooms_every_plot_and_an_event_row_moves_them_to_it(browser, planted):
    res = planted[0]
    _open(browser, Path(planted[2]['report']))
    x0, y0, w, h = browser.evaluate(
        "(() => {const r = document.querySelector('div.plot .nsewdrag'); r.scrollIntoView();"
        ' const b = r.getBoundingClientRect(); return [b.left, b.top, b.width, b.height]})()'
    )
    browser.drag(x0 + 0.25 * w, y0 + h / 2, x0 + 0.5 * w, y0 + h / 2)
    time.sleep(0.5)
    shown = browser.evaluate(_SHOWN)
    full = (res.fi.t_ns[-1] - res.fi.t_ns[0]) * 1e-6
    a0, b0 = shown[0]
    assert 0.15 * full < b0 - a0 < 0.35 * full  # about a quarter of the pass
    assert all(abs(a - a0) < 1 and abs(b - b0) < 1 for a, b in shown), shown
    target = next(i for i, e in enumerate(res.events) if e.kind == 'bias_step')
    t_event = res.events[target].start_ns * 1e-6
    browser.evaluate(f"document.querySelectorAll('tr.event')[{target}].click()")
    time.sleep(0.5)
    for a, b in browser.evaluate(_SHOWN):
        assert abs(a - (t_event - 60e3)) < 1 and abs(b - (t_event + 60e3)) < 1
    assert browser.console_errors() == []
