"""``report.html`` in headless Chromium: loads offline, no console error, plots drawn, zoom works.

A control page with a deliberate script error and a remote image proves the console and
network checks can fail.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.headless_browser import Browser, chromium_path

pytestmark = pytest.mark.slow

PLOT_BLUE = (0x1F, 0x77, 0xB4)  # the first series colour of every plot

# The time interval (s from the start) each plot shows, from its viewBox and its axis.
_SHOWN = """[...document.querySelectorAll('svg.plot')].map(p => {
  const d = p.dataset, vb = p.getAttribute('viewBox').split(' ').map(Number);
  const t = x => +d.t0 + (x - d.pad) / (900 - 2 * d.pad) * (d.t1 - d.t0);
  return [t(vb[0]), t(vb[0] + vb[2])];
})"""


@pytest.fixture(scope='module')
def browser():
    chromium_path()
    with Browser(width=1280, height=900) as b:
        yield b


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


def _pixels_near(png: Path, rgb: tuple[int, int, int], tol: int = 40) -> int:
    from PIL import Image

    img = np.asarray(Image.open(png).convert('RGB')).astype(int)
    return int(np.count_nonzero(np.all(np.abs(img - np.array(rgb)) <= tol, axis=2)))


def test_report_loads_offline_without_errors_and_draws_its_plots(browser, planted, tmp_path):
    pytest.importorskip('PIL')
    report = Path(planted[2]['report'])
    browser.open(report.as_uri())
    assert browser.console_errors() == []
    assert browser.requests() == [report.as_uri()]  # the page itself, nothing else
    plots = browser.evaluate(
        "[...document.querySelectorAll('svg.plot')].map(p => {const r = p.getBoundingClientRect();"
        " return [r.width, r.height, p.querySelectorAll('polyline, rect').length]})"
    )
    assert len(plots) >= 7
    assert all(w > 500 and h > 80 and n >= 1 for w, h, n in plots), plots
    widths = browser.evaluate(
        "[...document.querySelectorAll('svg.plot polyline')].map(l => l.getBBox().width)"
    )
    assert min(widths) > 100  # every series spans the pass, none collapsed to a point
    shot = browser.screenshot(tmp_path / 'report.png')
    print(f'\nscreenshot: {shot} ({shot.stat().st_size} bytes)')
    assert _pixels_near(shot, PLOT_BLUE) > 5000  # the blue series, drawn


def test_drag_zooms_every_plot_and_an_event_link_jumps_to_it(browser, planted):
    report = Path(planted[2]['report'])
    browser.open(report.as_uri())
    x0, y0, w, h = browser.evaluate(
        "(() => {const p = document.querySelector('svg.plot'); p.scrollIntoView();"
        ' const r = p.getBoundingClientRect(); return [r.left, r.top, r.width, r.height]})()'
    )
    browser.drag(x0 + 0.25 * w, y0 + h / 2, x0 + 0.5 * w, y0 + h / 2)
    shown = browser.evaluate(_SHOWN)
    span = shown[0][1] - shown[0][0]
    assert all(abs(a - shown[0][0]) < 0.5 and abs(b - shown[0][1]) < 0.5 for a, b in shown)
    full, pad = browser.evaluate(
        "(() => {const d = document.querySelector('svg.plot').dataset; return [+d.t1 - +d.t0, +d.pad]})()"
    )
    # a quarter of the plot's width, whose axis is the width less the two margins
    assert abs(span / full - 0.25 * 900 / (900 - 2 * pad)) < 0.01
    # The first event's link narrows every plot to ±60 s around its start.
    t_event = float(browser.evaluate("document.querySelector('[data-jump]').dataset.jump"))
    browser.evaluate("document.querySelector('[data-jump]').click()")
    for a, b in browser.evaluate(_SHOWN):
        assert abs((a + b) / 2 - t_event) < 0.5 and abs(b - a - 120) < 0.5
    assert browser.console_errors() == []
